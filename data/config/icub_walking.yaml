# FG-IK / FG-IKD settings for the real iCub walking recordings (../shared/data/icub_walking*).
# Why each value (measurements in docs/RESULTS.md, "Real iCub walking"):
# - iCub's recorded dq is the robot's own filtered velocity estimate and under-reports the
#   displacement of a walking bout (0.83-0.92 of it); foothold displacement from q is closer.
leg_velocity_source: kinematic_difference
# - The calibration's accelerometer density is measured standing; while walking the pelvis IMU
#   disagrees with the kinematics by more than that white-noise model allows (impacts, the
#   balance controller). 10x the density was the best of 1, 3, 10, 100 on both recordings.
imu_accel_noise_scale: 10
