# vikd calibration (docs/formats.md), written by vikd::WriteCalibration
robot:
  urdf: "../../robots/anymal_c_class.urdf"
  base_frame: "base"
  feet: ["LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"]
imu:
  frame: "imu_link"
  rate_hz: 400
  gyroscope_noise_density: 2e-04
  gyroscope_random_walk: 4e-06
  accelerometer_noise_density: 0.0012
  accelerometer_random_walk: 1e-04
joints:
  position_noise: 0.001
  velocity_noise: 0.02
contacts:
  type: probability
  threshold: 0.5
cameras:
  - id: 0
    model: "pinhole-radtan"
    resolution: [720, 540]
    intrinsics: [430, 430, 359.5, 269.5]
    distortion: [-0.12, 0.02, 2e-04, -1e-04]
    frame: "depth_camera_front_color_optical_frame"
    pixel_noise: 0.8
groundtruth:
  frame: "base"
