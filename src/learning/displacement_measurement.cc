#include "vikd/learning/displacement_measurement.h"

#include <glog/logging.h>

#include <cmath>
#include <limits>

namespace vikd {

int SelectDisplacementMode(const DisplacementMeasurement& m, const Eigen::Vector3d& prediction,
                           double prediction_sigma_m) {
  int best = 0;
  double best_score = -std::numeric_limits<double>::infinity();
  const double prior_var = prediction_sigma_m * prediction_sigma_m;
  for (size_t k = 0; k < m.modes.size(); ++k) {
    const DisplacementMode& mode = m.modes[k];
    const Eigen::Array3d var = (2.0 * mode.log_sigma).array().exp() + prior_var;
    const double score =
        mode.log_weight - 0.5 * (var.log() + (prediction - mode.d).array().square() / var).sum();
    if (score > best_score) {  // a NaN score never wins; mode 0 is the fallback
      best_score = score;
      best = static_cast<int>(k);
    }
  }
  return best;
}

void UseDisplacementMode(DisplacementMeasurement* m, int k) {
  CHECK_GE(k, 0);
  CHECK_LT(k, static_cast<int>(m->modes.size()));
  const DisplacementMode& mode = m->modes[k];
  m->d = mode.d;
  m->log_sigma = mode.log_sigma;
  m->raw_log_sigma = mode.raw_log_sigma;
  m->mode = k;
}

bool UseModeSupportedBy(DisplacementMeasurement* m, const Eigen::Vector3d& prediction,
                        double prediction_sigma_m) {
  if (m->modes.empty()) return false;
  const int before = m->mode;
  UseDisplacementMode(m, SelectDisplacementMode(*m, prediction, prediction_sigma_m));
  return m->mode != before;
}

bool HeadingOfQuaternion(const double* q, double* yaw, double* d_yaw_d_q, double min_cos_pitch) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double n2 = x * x + y * y + z * z + w * w;
  if (!std::isfinite(n2) || !(n2 > 0.0)) return false;
  const double a = w * w + x * x - y * y - z * z;  // R00 · ‖q‖²
  const double b = 2.0 * (x * y + w * z);          // R10 · ‖q‖²
  const double rho2 = a * a + b * b;
  // cos(pitch) = ρ / ‖q‖²; compare squares to avoid the square root.
  if (!(rho2 >= min_cos_pitch * min_cos_pitch * n2 * n2) || !(rho2 > 0.0)) return false;
  *yaw = std::atan2(b, a);
  if (d_yaw_d_q != nullptr) {
    const double da[4] = {2.0 * x, -2.0 * y, -2.0 * z, 2.0 * w};
    const double db[4] = {2.0 * y, 2.0 * x, 2.0 * w, 2.0 * z};
    for (int k = 0; k < 4; ++k) d_yaw_d_q[k] = (a * db[k] - b * da[k]) / rho2;
  }
  return true;
}

bool HeadingWellDefined(const double* q, double min_cos_pitch) {
  double yaw;
  return HeadingOfQuaternion(q, &yaw, nullptr, min_cos_pitch);
}

bool DisplacementResidual(const double* pose_i, const double* pose_j, const Eigen::Vector3d& d_hat,
                          const Eigen::Vector3d& log_sigma, const DisplacementResidualModel& model,
                          double* residual, double* d_res_d_pose_i, double* d_res_d_pose_j) {
  for (int k = 0; k < 7; ++k) {
    if (!std::isfinite(pose_i[k]) || !std::isfinite(pose_j[k])) return false;
  }
  if (!d_hat.allFinite() || !log_sigma.allFinite() || !model.axis_weight.allFinite()) return false;
  double yaw = model.fixed_yaw;
  double d_yaw_d_q[4] = {0.0, 0.0, 0.0, 0.0};
  if (!model.fixed_heading) {
    if (!HeadingOfQuaternion(pose_i + 3, &yaw, d_yaw_d_q, model.min_cos_pitch)) return false;
  } else if (!std::isfinite(yaw)) {
    return false;
  }
  const double c = std::cos(yaw), s = std::sin(yaw);
  const Eigen::Vector3d e(pose_j[0] - pose_i[0], pose_j[1] - pose_i[1], pose_j[2] - pose_i[2]);
  const Eigen::Vector3d u(c * e.x() + s * e.y(), -s * e.x() + c * e.y(), e.z());
  const Eigen::Vector3d S = (-log_sigma).array().exp().matrix().cwiseProduct(model.axis_weight);
  Eigen::Map<Eigen::Vector3d> r(residual);
  r = S.cwiseProduct(u - d_hat);
  if (!r.allFinite()) return false;

  Eigen::Matrix3d Ht;
  Ht << c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0;
  const Eigen::Matrix3d SHt = S.asDiagonal() * Ht;
  if (d_res_d_pose_i != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(d_res_d_pose_i);
    J.leftCols<3>() = -SHt;
    const Eigen::Vector3d du_dyaw(u.y(), -u.x(), 0.0);
    const Eigen::Vector3d dr_dyaw = S.cwiseProduct(du_dyaw);
    for (int k = 0; k < 4; ++k) J.col(3 + k) = dr_dyaw * d_yaw_d_q[k];
  }
  if (d_res_d_pose_j != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(d_res_d_pose_j);
    J.leftCols<3>() = SHt;
    J.rightCols<4>().setZero();
  }
  return true;
}

bool DisplacementResidual(const double* pose_i, const double* pose_j, const Eigen::Vector3d& d_hat,
                          const Eigen::Vector3d& log_sigma, double* residual,
                          double* d_res_d_pose_i, double* d_res_d_pose_j, double min_cos_pitch) {
  DisplacementResidualModel model;
  model.min_cos_pitch = min_cos_pitch;
  return DisplacementResidual(pose_i, pose_j, d_hat, log_sigma, model, residual, d_res_d_pose_i,
                              d_res_d_pose_j);
}

}  // namespace vikd
