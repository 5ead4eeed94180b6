# Legs whose feet roll (a rubber ball foot: vikd_simulate --foot_radius_m=0.03, ANYmal C's 3 cm):
# the kinematics read the horizontal speed short by a fixed fraction (4.8 % at 3 cm), a scale
# error no per-sample slip test rejects. For FG-IK, FG-IKD, EKF-IK and EKF-IKD alike.
# - estimate_leg_scale: a leg-odometry scale state s_v per node (v = ṽ + s_v P ṽ − b_v), which the
#   IMU observes whenever the speed changes (docs/estimation.md "Leg odometry scale").
# - leg_velocity_sigma_floor 0.1 m/s: without it the scale goes wrong on soft ground, where the
#   feet also shear under acceleration.
# Chosen on validation seeds 6101-6105 + 100k (k = 0 gait signature, 3 cm feet) among scale random
# walks 1e-4 ... 1e-2 and floors 0.02 ... 0.3: FG-IK APE / 5 m RPE 0.153 / 0.169 m -> 0.059 /
# 0.052 m (geometric means over 20 sequences). Not for point-like feet (simulator defaults: APE
# +28 %) or the real iCub (+6 ... +20 %). The learned displacement's inflation stays at the
# default: with the scale, no inflation from 4 to 64 makes FG-IKD lose on no terrain
# (docs/learning.md section 16). Held-out numbers: docs/RESULTS.md "Leg odometry scale".
# - filter_leg_floor_correlation_s 0.05 (EKF presets only): the floor counts once per 0.05 s
#   instead of at each 400 Hz leg update, as in the smoother's per-node leg factor. Validation,
#   EKF-IK APE / 5 m RPE against the file without it: 0.39 / 0.38 of the default EKF-IK instead
#   of 0.71 / 0.75 (0.02 s: the same; 0.2 s: 0.45 / 0.45).
# - filter_displacement_inflation 1024 (EKF-IKD, EKF-ID): with legs this good the filter's default
#   64 lets the network pull too hard (the smoother's own rule gives about 1,600 on x). Validation,
#   EKF-IKD / EKF-IK: the smallest of 64, 256, 1024 at which EKF-IKD loses APE on no terrain, for
#   the model of docs/learning.md section 17 (C24); for model A (section 14) the best of them
#   (docs/estimation.md "The filter", Inflation).
estimate_leg_scale: true
leg_scale_random_walk: 0.001
leg_velocity_sigma_floor: 0.1
filter_leg_floor_correlation_s: 0.05
filter_displacement_inflation: 1024
