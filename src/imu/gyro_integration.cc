#include "vikd/imu/gyro_integration.h"

#include <algorithm>

#include "vikd/core/so3.h"

namespace vikd {

bool GyroRotation(const std::vector<ImuSample>& imu, Timestamp t0_ns, Timestamp t1_ns,
                  Timestamp max_gap_ns, Eigen::Matrix3d* R, size_t* cursor) {
  if (imu.empty() || t1_ns <= t0_ns || imu.front().t_ns > t0_ns || imu.back().t_ns < t1_ns) {
    return false;
  }
  size_t k = cursor != nullptr ? std::min(*cursor, imu.size() - 1) : 0;
  if (imu[k].t_ns > t0_ns) k = 0;
  while (k + 1 < imu.size() && imu[k + 1].t_ns <= t0_ns) ++k;
  if (cursor != nullptr) *cursor = k;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Timestamp t = t0_ns;
  for (; k < imu.size() && t < t1_ns; ++k) {
    const Timestamp next = k + 1 < imu.size() ? imu[k + 1].t_ns : t1_ns;
    if (next - imu[k].t_ns > max_gap_ns) return false;
    const Timestamp end = std::min(next, t1_ns);
    const double dt = 1e-9 * static_cast<double>(end - t);
    const Eigen::Vector3d phi = imu[k].gyro * dt;
    rotation = rotation * so3::Exp(phi);
    t = end;
  }
  *R = rotation;
  return true;
}

}  // namespace vikd
