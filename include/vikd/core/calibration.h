// Calibration of a robot and its sensors (docs/formats.md "calibration.yaml") as plain option
// structs, shared by every module that needs extrinsics, noise densities or thresholds.
//
// Every struct has documented defaults and IsValid(). Reading and writing the file is io's job
// (vikd/io/calibration.h).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace vikd {

struct RobotCalibration {
  std::string urdf;        // absolute path after loading
  std::string base_frame;  // URDF link of B
  std::vector<std::string> feet;
  bool IsValid(std::string* why) const;
};

struct ImuCalibration {
  std::string frame;  // URDF link, empty when T_B_I was given directly
  Eigen::Isometry3d T_B_I = Eigen::Isometry3d::Identity();
  double rate_hz = 400.0;
  double gyroscope_noise_density = 2.0e-4;      // rad/s/√Hz
  double gyroscope_random_walk = 4.0e-6;        // rad/s²/√Hz
  double accelerometer_noise_density = 1.2e-3;  // m/s²/√Hz
  double accelerometer_random_walk = 1.0e-4;    // m/s³/√Hz
  bool IsValid(std::string* why) const;
};

struct JointNoiseCalibration {
  double position_noise = 1.0e-3;  // rad
  double velocity_noise = 2.0e-2;  // rad/s
  bool IsValid(std::string* why) const;
};

struct ContactCalibration {
  enum class Type { kProbability, kForce };
  Type type = Type::kProbability;
  double threshold = 0.5;      // probability type: stance when p >= threshold
  double threshold_n = 50.0;   // force type [N]
  double hysteresis_n = 20.0;  // force type: stance above thr + h/2, swing below thr − h/2
  bool IsValid(std::string* why) const;
};

struct CameraCalibration {
  int id = 0;
  std::string model = "pinhole-radtan";
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Vector4d distortion = Eigen::Vector4d::Zero();  // k1, k2, p1, p2
  std::string frame;                                     // URDF link, or empty with T_B_C
  Eigen::Isometry3d T_B_C = Eigen::Isometry3d::Identity();
  double pixel_noise = 1.0;  // px
  bool IsValid(std::string* why) const;
};

struct GroundTruthCalibration {
  std::string frame = "base";  // "base", "imu", or a URDF link
  bool IsValid(std::string* why) const;
};

struct Calibration {
  std::string path;  // the file it was read from (absolute), empty if built in code
  bool has_robot = false;
  RobotCalibration robot;
  ImuCalibration imu;
  JointNoiseCalibration joints;
  ContactCalibration contacts;
  std::vector<CameraCalibration> cameras;
  bool has_groundtruth = false;
  GroundTruthCalibration groundtruth;
  /// T_B_G of the ground-truth frame (identity for "base", T_B_I for "imu").
  Eigen::Isometry3d T_B_G = Eigen::Isometry3d::Identity();
  bool IsValid(std::string* why) const;
};

}  // namespace vikd
