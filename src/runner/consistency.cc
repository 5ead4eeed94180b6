#include "vikd/runner/consistency.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "vikd/core/so3.h"

namespace vikd {
namespace {

double YawOf(const Eigen::Quaterniond& q) {
  return so3::Yaw(Eigen::Matrix3d(q.normalized().toRotationMatrix()));
}

}  // namespace

ConsistencyResult FilterConsistency(const std::vector<NavState>& outputs,
                                    const std::vector<EkfOutputCovariance>& covariances,
                                    const GroundTruthPoseFn& truth) {
  CHECK_EQ(outputs.size(), covariances.size());
  ConsistencyResult out;
  bool aligned = false;
  double yaw_offset = 0.0;
  Eigen::Matrix3d Rz = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_est0 = Eigen::Vector3d::Zero(), p_true0 = Eigen::Vector3d::Zero();
  double sum_p = 0.0, sum_yaw = 0.0;
  for (size_t k = 0; k < outputs.size(); ++k) {
    const NavState& s = outputs[k];
    Eigen::Vector3d p_true;
    Eigen::Quaterniond q_true;
    if (!truth || !truth(s.t_ns, &p_true, &q_true)) continue;
    if (!aligned) {  // the first covered output fixes the alignment; its error is zero
      yaw_offset = YawOf(q_true) - YawOf(s.q_W_I);
      Rz = so3::Rz(yaw_offset);
      p_est0 = s.p_W_I;
      p_true0 = p_true;
      aligned = true;
      continue;
    }
    const Eigen::Vector3d e_p = p_true - (p_true0 + Rz * (s.p_W_I - p_est0));
    const Eigen::Matrix3d P = Rz * covariances[k].P_pp * Rz.transpose();
    const Eigen::LLT<Eigen::Matrix3d> llt(P);
    if (llt.info() != Eigen::Success || !(covariances[k].var_yaw > 0)) continue;
    const double e_yaw = std::remainder(YawOf(q_true) - (YawOf(s.q_W_I) + yaw_offset), 2 * M_PI);
    sum_p += e_p.dot(llt.solve(e_p));
    sum_yaw += e_yaw * e_yaw / covariances[k].var_yaw;
    ++out.samples;
  }
  if (out.samples > 0) {
    out.nees_position_mean = sum_p / out.samples;
    out.nees_yaw_mean = sum_yaw / out.samples;
  }
  return out;
}

}  // namespace vikd
