#include "vikd/core/calibration.h"

#include <cmath>
#include <set>

namespace vikd {
namespace {

bool Fail(std::string* why, const std::string& what) {
  if (why) *why = what;
  return false;
}

bool PositiveFinite(double v) { return std::isfinite(v) && v > 0.0; }

bool IsRotation(const Eigen::Matrix3d& R, double tolerance = 1e-6) {
  return R.allFinite() &&
         (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= tolerance &&
         R.determinant() > 0.0;
}

bool IsRigid(const Eigen::Isometry3d& T) {
  return IsRotation(T.linear()) && T.translation().allFinite() &&
         T.matrix().row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-12);
}

}  // namespace

bool RobotCalibration::IsValid(std::string* why) const {
  if (urdf.empty()) return Fail(why, "robot.urdf is empty");
  if (base_frame.empty()) return Fail(why, "robot.base_frame is empty");
  if (feet.empty()) return Fail(why, "robot.feet is empty: expected at least one foot frame");
  std::set<std::string> seen;
  for (const std::string& foot : feet) {
    if (foot.empty()) return Fail(why, "robot.feet has an empty name");
    if (!seen.insert(foot).second) return Fail(why, "robot.feet lists '" + foot + "' twice");
  }
  return true;
}

bool ImuCalibration::IsValid(std::string* why) const {
  if (!IsRigid(T_B_I)) return Fail(why, "imu.T_B_I is not a rigid transform");
  if (!PositiveFinite(rate_hz)) return Fail(why, "imu.rate_hz must be positive");
  if (!PositiveFinite(gyroscope_noise_density) || !PositiveFinite(gyroscope_random_walk) ||
      !PositiveFinite(accelerometer_noise_density) || !PositiveFinite(accelerometer_random_walk)) {
    return Fail(why, "imu noise densities and random walks must be positive and finite");
  }
  return true;
}

bool JointNoiseCalibration::IsValid(std::string* why) const {
  if (!PositiveFinite(position_noise)) return Fail(why, "joints.position_noise must be positive");
  if (!PositiveFinite(velocity_noise)) return Fail(why, "joints.velocity_noise must be positive");
  return true;
}

bool ContactCalibration::IsValid(std::string* why) const {
  if (type == Type::kProbability) {
    if (!(threshold > 0.0 && threshold < 1.0)) {
      return Fail(why, "contacts.threshold must be in (0, 1)");
    }
  } else {
    if (!PositiveFinite(threshold_n)) return Fail(why, "contacts.threshold_n must be positive");
    if (!(std::isfinite(hysteresis_n) && hysteresis_n >= 0.0)) {
      return Fail(why, "contacts.hysteresis_n must be >= 0");
    }
  }
  return true;
}

bool CameraCalibration::IsValid(std::string* why) const {
  const std::string name = "camera " + std::to_string(id);
  if (id < 0) return Fail(why, name + ": id must be >= 0");
  if (model != "pinhole-radtan") return Fail(why, name + ": model must be pinhole-radtan");
  if (width <= 0 || height <= 0) return Fail(why, name + ": resolution must be positive");
  if (!PositiveFinite(fx) || !PositiveFinite(fy)) return Fail(why, name + ": fx, fy must be > 0");
  if (!std::isfinite(cx) || !std::isfinite(cy)) return Fail(why, name + ": cx, cy not finite");
  if (!distortion.allFinite()) return Fail(why, name + ": distortion not finite");
  if (!PositiveFinite(pixel_noise)) return Fail(why, name + ": pixel_noise must be positive");
  if (!IsRigid(T_B_C)) return Fail(why, name + ": T_B_C is not a rigid transform");
  return true;
}

bool GroundTruthCalibration::IsValid(std::string* why) const {
  if (frame.empty()) return Fail(why, "groundtruth.frame is empty");
  return true;
}

bool Calibration::IsValid(std::string* why) const {
  if (has_robot && !robot.IsValid(why)) return false;
  if (!imu.IsValid(why) || !joints.IsValid(why) || !contacts.IsValid(why)) return false;
  std::set<int> ids;
  for (const CameraCalibration& camera : cameras) {
    if (!camera.IsValid(why)) return false;
    if (!ids.insert(camera.id).second) {
      return Fail(why, "camera id " + std::to_string(camera.id) + " appears twice");
    }
  }
  if (has_groundtruth && !groundtruth.IsValid(why)) return false;
  if (!IsRigid(T_B_G)) return Fail(why, "T_B_G is not a rigid transform");
  return true;
}

}  // namespace vikd
