<?xml version="1.0"?>
<!-- vikd's own ANYmal-C-class quadruped (BSD-3-Clause, part of vikd).
     Dimensions follow the published ANYmal C class (hip offsets, thigh 0.285 m, shank 0.349 m),
     simplified: every leg is HAA (about +x) -> HFE (about +y) -> KFE (about +y) -> point foot, so
     the same joint angles give mirrored postures on the left/right and front/hind sides except
     for the knee direction, which the stance posture chooses (front knees back, hind knees
     forward: "X" configuration, e.g. HFE = +0.6/-0.6, KFE = -1.2/+1.2 for front/hind).
     Base frame `base`: x forward, y left, z up, at the trunk centre between the four HAA axes.
     Foot frames *_FOOT: the contact point of the (point) foot, axes parallel to the shank.
     imu_link: a small translation from the base origin, no rotation.
     depth_camera_front_color_optical_frame: front camera, pitched 30 deg down, optical axes
     (z forward, x right, y down). Masses are rough (about 50 kg in all). -->
<robot name="anymal_c_class">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="30.0"/>
      <inertia ixx="0.35" ixy="0" ixz="0" iyy="1.2" iyz="0" izz="1.3"/>
    </inertial>
  </link>
  <link name="imu_link"/>
  <joint name="imu_joint" type="fixed">
    <parent link="base"/>
    <child link="imu_link"/>
    <origin xyz="0.05 -0.02 0.08" rpy="0 0 0"/>
  </joint>
  <link name="face_front"/>
  <joint name="base_to_face_front" type="fixed">
    <parent link="base"/>
    <child link="face_front"/>
    <origin xyz="0.4145 0 0" rpy="0 0 0"/>
  </joint>
  <link name="depth_camera_front_camera"/>
  <joint name="face_front_to_depth_camera_front_camera" type="fixed">
    <parent link="face_front"/>
    <child link="depth_camera_front_camera"/>
    <!-- pitched down by 30 deg (positive rotation about y tilts x towards -z) -->
    <origin xyz="0.047 0 -0.03" rpy="0 0.523598775598 0"/>
  </joint>
  <link name="depth_camera_front_color_optical_frame"/>
  <joint name="depth_camera_front_camera_to_color_optical_frame" type="fixed">
    <parent link="depth_camera_front_camera"/>
    <child link="depth_camera_front_color_optical_frame"/>
    <!-- body axes (x fwd, y left, z up) to optical axes (z fwd, x right, y down) -->
    <origin xyz="0.025 0.03 0" rpy="-1.570796326795 0 -1.570796326795"/>
  </joint>
  <!-- LF leg -->
  <link name="LF_HIP">
    <inertial>
      <origin xyz="0.050 0.030 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="LF_HAA" type="revolute">
    <parent link="base"/>
    <child link="LF_HIP"/>
    <origin xyz="0.2999 0.1040 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.72" upper="0.49" effort="80" velocity="7.5"/>
  </joint>
  <link name="LF_THIGH">
    <inertial>
      <origin xyz="0 0.050 -0.14" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="LF_HFE" type="revolute">
    <parent link="LF_HIP"/>
    <child link="LF_THIGH"/>
    <origin xyz="0.0599 0.08381 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="7.5"/>
  </joint>
  <link name="LF_SHANK">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="LF_KFE" type="revolute">
    <parent link="LF_THIGH"/>
    <child link="LF_SHANK"/>
    <origin xyz="0 0.1003 -0.285" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="7.5"/>
  </joint>
  <link name="LF_FOOT"/>
  <joint name="LF_SHANK_to_FOOT" type="fixed">
    <parent link="LF_SHANK"/>
    <child link="LF_FOOT"/>
    <origin xyz="0 -0.013 -0.349" rpy="0 0 0"/>
  </joint>
  <!-- RF leg -->
  <link name="RF_HIP">
    <inertial>
      <origin xyz="0.050 -0.030 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="RF_HAA" type="revolute">
    <parent link="base"/>
    <child link="RF_HIP"/>
    <origin xyz="0.2999 -0.1040 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.49" upper="0.72" effort="80" velocity="7.5"/>
  </joint>
  <link name="RF_THIGH">
    <inertial>
      <origin xyz="0 -0.050 -0.14" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="RF_HFE" type="revolute">
    <parent link="RF_HIP"/>
    <child link="RF_THIGH"/>
    <origin xyz="0.0599 -0.08381 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="7.5"/>
  </joint>
  <link name="RF_SHANK">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="RF_KFE" type="revolute">
    <parent link="RF_THIGH"/>
    <child link="RF_SHANK"/>
    <origin xyz="0 -0.1003 -0.285" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="7.5"/>
  </joint>
  <link name="RF_FOOT"/>
  <joint name="RF_SHANK_to_FOOT" type="fixed">
    <parent link="RF_SHANK"/>
    <child link="RF_FOOT"/>
    <origin xyz="0 0.013 -0.349" rpy="0 0 0"/>
  </joint>
  <!-- LH leg -->
  <link name="LH_HIP">
    <inertial>
      <origin xyz="-0.050 0.030 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="LH_HAA" type="revolute">
    <parent link="base"/>
    <child link="LH_HIP"/>
    <origin xyz="-0.2999 0.1040 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.72" upper="0.49" effort="80" velocity="7.5"/>
  </joint>
  <link name="LH_THIGH">
    <inertial>
      <origin xyz="0 0.050 -0.14" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="LH_HFE" type="revolute">
    <parent link="LH_HIP"/>
    <child link="LH_THIGH"/>
    <origin xyz="-0.0599 0.08381 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="7.5"/>
  </joint>
  <link name="LH_SHANK">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="LH_KFE" type="revolute">
    <parent link="LH_THIGH"/>
    <child link="LH_SHANK"/>
    <origin xyz="0 0.1003 -0.285" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="7.5"/>
  </joint>
  <link name="LH_FOOT"/>
  <joint name="LH_SHANK_to_FOOT" type="fixed">
    <parent link="LH_SHANK"/>
    <child link="LH_FOOT"/>
    <origin xyz="0 -0.013 -0.349" rpy="0 0 0"/>
  </joint>
  <!-- RH leg -->
  <link name="RH_HIP">
    <inertial>
      <origin xyz="-0.050 -0.030 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="RH_HAA" type="revolute">
    <parent link="base"/>
    <child link="RH_HIP"/>
    <origin xyz="-0.2999 -0.1040 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.49" upper="0.72" effort="80" velocity="7.5"/>
  </joint>
  <link name="RH_THIGH">
    <inertial>
      <origin xyz="0 -0.050 -0.14" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="RH_HFE" type="revolute">
    <parent link="RH_HIP"/>
    <child link="RH_THIGH"/>
    <origin xyz="-0.0599 -0.08381 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="7.5"/>
  </joint>
  <link name="RH_SHANK">
    <inertial>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="RH_KFE" type="revolute">
    <parent link="RH_THIGH"/>
    <child link="RH_SHANK"/>
    <origin xyz="0 -0.1003 -0.285" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" effort="80" velocity="7.5"/>
  </joint>
  <link name="RH_FOOT"/>
  <joint name="RH_SHANK_to_FOOT" type="fixed">
    <parent link="RH_SHANK"/>
    <child link="RH_FOOT"/>
    <origin xyz="0 0.013 -0.349" rpy="0 0 0"/>
  </joint>
</robot>
