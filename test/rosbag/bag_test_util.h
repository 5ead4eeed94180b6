// Helpers of the ROS bag tests: vikd samples as ROS messages (written with rosbag's own API),
// topic configs as files, and whole-file comparison.
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Float64MultiArray.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_paths.h"
#include "vikd/core/types.h"

namespace vikd::testing {

inline ros::Time RosTime(Timestamp t_ns) {
  return ros::Time(static_cast<uint32_t>(t_ns / 1000000000LL),
                   static_cast<uint32_t>(t_ns % 1000000000LL));
}

inline std_msgs::Header Header(Timestamp t_ns, const std::string& frame) {
  std_msgs::Header h;
  h.stamp = RosTime(t_ns);
  h.frame_id = frame;
  return h;
}

inline sensor_msgs::Imu ImuMessage(const ImuSample& s, const std::string& frame) {
  sensor_msgs::Imu m;
  m.header = Header(s.t_ns, frame);
  m.orientation.w = 1.0;
  m.angular_velocity.x = s.gyro.x();
  m.angular_velocity.y = s.gyro.y();
  m.angular_velocity.z = s.gyro.z();
  m.linear_acceleration.x = s.accel.x();
  m.linear_acceleration.y = s.accel.y();
  m.linear_acceleration.z = s.accel.z();
  return m;
}

inline geometry_msgs::Pose PoseOf(const GroundTruthState& s) {
  geometry_msgs::Pose p;
  p.position.x = s.p_W.x();
  p.position.y = s.p_W.y();
  p.position.z = s.p_W.z();
  p.orientation.w = s.q_W.w();
  p.orientation.x = s.q_W.x();
  p.orientation.y = s.q_W.y();
  p.orientation.z = s.q_W.z();
  return p;
}

inline geometry_msgs::WrenchStamped Wrench(Timestamp t_ns, double fz, const std::string& frame) {
  geometry_msgs::WrenchStamped w;
  w.header = Header(t_ns, frame);
  w.wrench.force.x = 0.25 * fz;  // not the normal axis: must not leak into contacts.csv
  w.wrench.force.z = fz;
  return w;
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

inline std::string WriteConfig(const std::string& dir, const std::string& name,
                               const std::string& yaml) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << yaml;
  return path;
}

inline std::string AnymalUrdf() { return SourcePath("data/robots/anymal_c_class.urdf"); }

/// The robot and IMU part of a topic config for the shipped quadruped URDF.
inline std::string RobotAndImuYaml(const std::string& imu_topic,
                                   const std::string& extra_imu = "") {
  return "robot: {urdf: " + AnymalUrdf() +
         ", base_frame: base, feet: [LF_FOOT, RF_FOOT, LH_FOOT, RH_FOOT]}\n"
         "imu:\n  topic: " +
         imu_topic + "\n  frame: imu_link\n" + extra_imu;
}

/// `n` IMU samples at 100 Hz from `t0_ns`, with distinct values.
inline std::vector<ImuSample> SomeImu(Timestamp t0_ns, int n) {
  std::vector<ImuSample> imu(n);
  for (int k = 0; k < n; ++k) {
    imu[k].t_ns = t0_ns + k * 10000000LL;
    imu[k].gyro = Eigen::Vector3d(0.01 * k, -0.02, 1.0 / (k + 3));
    imu[k].accel = Eigen::Vector3d(0.1, 0.2 * k, 9.81 + 1.0 / (k + 7));
  }
  return imu;
}

}  // namespace vikd::testing
