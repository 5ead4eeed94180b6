// The topic config of the ROS 1 bag importer (docs/formats.md "ROS bag import"): which topic
// feeds which stream of a vikd sequence, which time stamps to use, the frames, and the
// calibration values a bag cannot know.
//
// Read strictly, like calibration.yaml: unknown keys, wrong types and bad values throw InputError
// naming the file, the line and the dotted key. With a `robot` section the named frames (IMU,
// ground truth, cameras), the joint names and the feet are checked against the URDF.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vikd/core/calibration.h"

namespace vikd {

/// Which time a sample gets: the message's header.stamp, or the time the bag recorded it.
enum class BagStamp { kHeader, kReceive };

/// sensor_msgs/Imu. Rate and noise densities are optional: absent ones are written to
/// calibration.yaml as placeholders marked "FILL IN" (the rate is then measured in the bag).
struct ImuTopicConfig {
  std::string topic;
  std::optional<BagStamp> time;  // overrides RosbagTopicConfig::time
  std::string frame;             // URDF link of I; empty when T_B_I is given
  Eigen::Isometry3d T_B_I = Eigen::Isometry3d::Identity();
  std::optional<double> rate_hz;
  std::optional<double> gyroscope_noise_density;
  std::optional<double> gyroscope_random_walk;
  std::optional<double> accelerometer_noise_density;
  std::optional<double> accelerometer_random_walk;
};

/// sensor_msgs/JointState (position, velocity, effort). Bag joint names map onto URDF joints
/// through `names` (bag -> URDF; unlisted names are kept as they are); `ignore` drops joints.
struct JointsTopicConfig {
  std::string topic;  // empty: no joints.csv
  std::optional<BagStamp> time;
  std::vector<std::pair<std::string, std::string>> names;  // bag name -> URDF joint
  std::vector<std::string> ignore;                         // bag names
  bool effort = true;  // write tau_ columns when the messages carry efforts
  std::optional<double> position_noise;
  std::optional<double> velocity_noise;
};

/// Contacts: a probability array (std_msgs/Float64MultiArray, one value per foot of `order`;
/// booleans as 0/1) or one geometry_msgs/WrenchStamped topic per foot, whose `normal_axis`
/// component is the normal force; stance/swing is decided later, by the estimators, with
/// threshold_n and hysteresis_n (docs/formats.md "contacts.csv").
struct ContactsTopicConfig {
  enum class Kind { kNone, kProbability, kForce };
  Kind kind = Kind::kNone;
  std::optional<BagStamp> time;
  // kProbability
  std::string topic;
  std::vector<std::string> order;  // foot frame of each array element (default: robot.feet)
  double threshold = 0.5;
  // kForce: foot frame -> topic, in robot.feet order
  std::vector<std::pair<std::string, std::string>> force_topics;
  int normal_axis = 2;       // 0, 1, 2: x, y, z of the wrench's force
  double normal_sign = 1.0;  // -1 for "-x", "-y", "-z"
  double threshold_n = 50.0;
  double hysteresis_n = 20.0;
};

/// Ground truth: geometry_msgs/PoseStamped, PoseWithCovarianceStamped, TransformStamped,
/// nav_msgs/Odometry or tf2_msgs/TFMessage (the transforms parent_frame -> child_frame).
struct GroundTruthTopicConfig {
  std::string topic;  // empty: no groundtruth.csv
  std::optional<BagStamp> time;
  std::string frame = "base";  // vikd groundtruth.frame: base, imu or a URDF link
  /// TFMessage: required, they select the transform. Other types: when set, every message must
  /// name these frames (header.frame_id, child_frame_id).
  std::string parent_frame;
  std::string child_frame;
  bool velocity =
      false;  // Odometry: write v_W = R_W_G · twist.linear (twist is in the child frame)
};

/// sensor_msgs/Image (mono8, bgr8, rgb8: written as PNG) or sensor_msgs/CompressedImage (the
/// bytes as they are, .png or .jpg). Intrinsics absent: placeholders marked "FILL IN".
struct CameraTopicConfig {
  int id = 0;
  std::string topic;
  std::optional<BagStamp> time;
  std::string frame;  // URDF link of C; empty when T_B_C is given
  Eigen::Isometry3d T_B_C = Eigen::Isometry3d::Identity();
  std::optional<Eigen::Vector4d> intrinsics;  // fx, fy, cx, cy [px]
  std::optional<Eigen::Vector4d> distortion;  // k1, k2, p1, p2
  double pixel_noise = 1.0;
};

struct RosbagTopicConfig {
  std::string path;  // the file it was read from (absolute); empty if built in code
  std::string name;  // sequence name; empty: the output folder's name
  std::string description;
  std::vector<std::string> tags;
  BagStamp time = BagStamp::kHeader;
  bool has_robot = false;
  RobotCalibration robot;  // urdf absolute
  ImuTopicConfig imu;
  JointsTopicConfig joints;
  ContactsTopicConfig contacts;
  GroundTruthTopicConfig groundtruth;
  std::vector<CameraTopicConfig> cameras;

  /// The stamp source of a stream with its own override.
  BagStamp TimeOf(const std::optional<BagStamp>& stream_time) const {
    return stream_time ? *stream_time : time;
  }
  bool IsValid(std::string* why) const;
};

struct TopicConfigLoadOptions {
  /// Replaces robot.urdf of the file (a shipped config used with a URDF stored elsewhere).
  std::string urdf_override;
  /// Load the URDF and check frames, joints and feet against it. Off: keys and values only.
  bool check_urdf = true;
  bool IsValid(std::string* why) const;
};

/// Reads and validates a topic config. Relative paths are relative to the file's folder.
/// Throws InputError (file, line, dotted key, what was expected).
RosbagTopicConfig LoadRosbagTopicConfig(const std::string& path,
                                        const TopicConfigLoadOptions& options = {});

}  // namespace vikd
