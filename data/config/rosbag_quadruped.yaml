# vikd_import_rosbag topic config for an ANYmal-style quadruped (docs/formats.md "ROS bag import").
#   vikd_import_rosbag --bag=walk_0.bag,walk_1.bag --config=data/config/rosbag_quadruped.yaml \
#                      --out=/tmp/anymal_walk
# Topic names follow ANYbotics' conventions; check yours with `rosbag info`. The custom
# anymal_msgs/AnymalState (/state_estimator/anymal_state) cannot be decoded without its package:
# use the sensor_msgs/JointState topic instead.
name: anymal_walk
description: ANYmal C, walk recorded with rosbag.
tags: [real, quadruped, rosbag]
time: header                          # header.stamp (default) or receive (the bag's record time)

robot:                                # relative paths: relative to this file
  urdf: ../robots/anymal_c_class.urdf
  base_frame: base
  feet: [LF_FOOT, RF_FOOT, LH_FOOT, RH_FOOT]

imu:                                  # sensor_msgs/Imu
  topic: /sensors/imu
  frame: imu_link                     # URDF link (checked), or T_B_I: [16 numbers, row-major]
  rate_hz: 400                        # optional: measured in the bag when absent
  gyroscope_noise_density: 2.0e-4     # optional: absent ones are marked FILL IN
  gyroscope_random_walk: 4.0e-6
  accelerometer_noise_density: 1.2e-3
  accelerometer_random_walk: 1.0e-4

joints:                               # sensor_msgs/JointState: position, velocity, effort
  topic: /state_estimator/joint_states
  names: {}                           # bag name -> URDF joint, e.g. {lf_haa: LF_HAA}; others as named
  ignore: []                          # bag joints to drop (arms, grippers)
  effort: true                        # write tau_ columns
  position_noise: 1.0e-3              # optional (default 1e-3 rad)
  velocity_noise: 2.0e-2              # optional (default 2e-2 rad/s)

contacts:                             # one geometry_msgs/WrenchStamped per foot
  type: force
  topics:
    LF_FOOT: /state_estimator/contact_force_lf_foot
    RF_FOOT: /state_estimator/contact_force_rf_foot
    LH_FOOT: /state_estimator/contact_force_lh_foot
    RH_FOOT: /state_estimator/contact_force_rh_foot
  normal_axis: z                      # the force component along the contact normal: x y z -x -y -z
  threshold_n: 80                     # stance above 80 + 30/2 N, swing below 80 - 30/2 N
  hysteresis_n: 30
  # Alternative: probabilities (or 0/1) in one std_msgs/Float64MultiArray (no header):
  # type: probability
  # topic: /state_estimator/contact_probabilities
  # order: [LF_FOOT, RF_FOOT, LH_FOOT, RH_FOOT]
  # threshold: 0.5
  # time: receive

groundtruth:                          # a tf2_msgs/TFMessage pair (or PoseStamped, Odometry, ...)
  topic: /tf
  parent_frame: world                 # motion capture world
  child_frame: base
  frame: base                         # vikd groundtruth.frame: base, imu or a URDF link

cameras:                              # sensor_msgs/Image (mono8, bgr8, rgb8) or CompressedImage
  - id: 0
    topic: /depth_camera_front/color/image_raw
    frame: depth_camera_front_color_optical_frame
    intrinsics: [430, 430, 359.5, 269.5]   # optional: placeholders marked FILL IN when absent
    distortion: [-0.12, 0.02, 2.0e-4, -1.0e-4]
    pixel_noise: 1.0
