// Helpers shared by the evaluation tests: files and synthetic trajectories.
#pragma once

#include <sys/wait.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "vikd/evaluation/trajectory.h"

namespace vikd::evaluation::testing {

inline void WriteTextFile(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::out | std::ios::trunc | std::ios::binary);
  out << content;
}

inline std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs a shell command; returns its exit status (-1 if it did not exit normally).
inline int RunCommand(const std::string& command) {
  const int status = std::system(command.c_str());
  if (status == -1 || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

inline Eigen::Quaterniond Rz(double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
}

/// A legged-robot-like 3D path: a slow spiral with vertical bobbing, heading along the motion,
/// some roll and pitch. Non-collinear and non-planar, so every alignment is well determined.
inline Trajectory MakeSpiral(size_t n, Timestamp dt_ns, Timestamp t0_ns = 1600000000000000000) {
  Trajectory trajectory;
  trajectory.name = "spiral";
  for (size_t k = 0; k < n; ++k) {
    const double s = 0.01 * static_cast<double>(k);
    StampedPose pose;
    pose.t_ns = t0_ns + static_cast<Timestamp>(k) * dt_ns;
    pose.p = Eigen::Vector3d((3.0 + s) * std::cos(s), (3.0 + s) * std::sin(s),
                             0.5 + 0.3 * std::sin(5.0 * s) + 0.05 * s);
    pose.q =
        Rz(s + 1.5707963267948966) *
        Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * std::sin(3.0 * s), Eigen::Vector3d::UnitY())) *
        Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * std::cos(2.0 * s), Eigen::Vector3d::UnitX()));
    trajectory.poses.push_back(pose);
  }
  return trajectory;
}

}  // namespace vikd::evaluation::testing
