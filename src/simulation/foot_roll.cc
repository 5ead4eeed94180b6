#include "vikd/simulation/foot_roll.h"

#include <glog/logging.h>

#include <Eigen/Geometry>

#include "vikd/simulation/gait.h"

namespace vikd {
namespace sim {

FootRoll::FootRoll(double radius_m) : radius_m_(radius_m) { CHECK_GE(radius_m, 0.0); }

Eigen::Vector3d FootRoll::Offset(bool stance, double t, double t_lo, double t_td,
                                 Eigen::Vector3d* rate) const {
  if (stance) {
    // A new stance starts where the swing blend ended: on the planned point.
    const bool rolling = has_prev_ && prev_stance_;
    *rate = rolling ? rate_ : Eigen::Vector3d::Zero();
    return rolling ? offset_ : Eigen::Vector3d::Zero();
  }
  const Eigen::Vector3d& start = prev_stance_ ? offset_ : offset_lo_;
  const double span = t_td - t_lo;
  if (!(span > 0.0)) {
    rate->setZero();
    return Eigen::Vector3d::Zero();
  }
  const double x = (t - t_lo) / span;
  *rate = -start * MinJerkDerivative(x) / span;
  return start * (1.0 - MinJerk(x));
}

void FootRoll::Advance(bool stance, double t, const Eigen::Matrix3d& R_W_F) {
  if (stance && has_prev_ && prev_stance_) {
    const Eigen::AngleAxisd turn(R_W_F * R_W_F_prev_.transpose());
    const Eigen::Vector3d step =
        radius_m_ * (turn.angle() * turn.axis()).cross(Eigen::Vector3d::UnitZ());
    offset_ += step;
    rate_ = t > t_prev_ ? Eigen::Vector3d(step / (t - t_prev_)) : Eigen::Vector3d::Zero();
  } else if (stance) {
    offset_.setZero();
    rate_.setZero();
  } else if (prev_stance_) {
    offset_lo_ = offset_;
    rate_.setZero();
  }
  has_prev_ = true;
  prev_stance_ = stance;
  t_prev_ = t;
  R_W_F_prev_ = R_W_F;
}

}  // namespace sim
}  // namespace vikd
