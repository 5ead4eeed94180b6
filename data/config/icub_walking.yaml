# FG-IK / FG-IKD settings for the real iCub walking recordings (../shared/data/icub_walking*).
# How each value was chosen (measurements in docs/RESULTS.md "Real iCub walking"): on one
# recording, then reported on the other, both ways.
# - Leg velocity from foothold displacement (forward kinematics of q at consecutive samples)
#   instead of the recorded dq. FG-IK APE with dq / with this: short walk 0.055 / 0.032 m, long
#   walk 0.039 / 0.034 m, so choosing on either recording picks it for the other. Why: the hip
#   pitch drives low-pass their dq (integral of dq = 0.93-0.95 x the change of q over 0.2 s
#   windows; vikd_run warns about it without this file, docs/legs.md "Joint velocity check").
#   On the simulated sequences this source is 3-6x worse than dq (its 400 Hz differences
#   amplify the encoder noise), so it is not the default.
leg_velocity_source: kinematic_difference
# - The IMU noise scales are the presets' defaults (accelerometer x10, gyro x2). Chosen per
#   recording from 1, 3, 10, 30, 100 they do not transfer: the short walk picks 1, which gives
#   0.044 m on the long one; the long walk picks 30, which gives 0.061 m on the short one; the
#   default 10 gives 0.032 / 0.034 m. So the file does not change them.
