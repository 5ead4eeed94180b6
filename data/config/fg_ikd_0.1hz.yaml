# FG-IKD with one learned-displacement factor every 10 s (each over the model's 1 s window, no
# overlap, so no inflation: displacement_overlap_inflation's automatic value is 1). This is 1/10
# of the information of 1 Hz (or of the default 20 Hz with the sqrt(20) overlap inflation).
# Chosen on the model's 8 validation sequences among 0.1 / 0.25 / 1 Hz
# (with the session-1 smoother; current comparison in docs/RESULTS.md): the network's errors are correlated over many seconds
# (scale biases of ~10 % on some sequences), which the per-window sigma does not describe; at
# full weight the factors override the leg kinematics' scale.
displacement_rate_hz: 0.1
