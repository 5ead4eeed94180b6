# vikd_import_rosbag topic config for a biped (docs/formats.md "ROS bag import"): the iCub model
# of ../shared (robots/icub/iCubGenova04.urdf) with ROS-bridge topic names. With the URDF stored
# elsewhere: vikd_import_rosbag --urdf=PATH/iCubGenova04.urdf ...
name: icub_walk
description: iCub walking, recorded through the YARP-ROS bridge.
tags: [real, biped, rosbag]
time: header

robot:
  urdf: ../../../shared/robots/icub/iCubGenova04.urdf
  base_frame: root_link
  feet: [l_sole, r_sole]

imu:
  topic: /icub/waist/imu              # sensor_msgs/Imu
  frame: root_link_imu_frame
  # rate and noise absent: the rate is measured in the bag, the noise marked FILL IN

joints:
  topic: /icub/joint_states           # the 26 joints of the URDF, named as in the URDF
  ignore: [l_wrist_prosup, l_wrist_pitch, l_wrist_yaw, r_wrist_prosup, r_wrist_pitch, r_wrist_yaw]

contacts:                             # sole wrenches (whole-body dynamics estimate)
  type: force
  topics:
    l_sole: /icub/left_foot/wrench
    r_sole: /icub/right_foot/wrench
  normal_axis: z
  threshold_n: 50                     # about 15 % of the robot's weight (34 kg)
  hysteresis_n: 20

groundtruth:                          # vicon_bridge: geometry_msgs/TransformStamped
  topic: /vicon/icub/root_link
  parent_frame: world
  child_frame: icub/root_link         # vicon_bridge names the child <subject>/<segment>
  frame: base
