#include "vikd/imu/propagator.h"

#include <glog/logging.h>

#include <string>

#include "imu_math.h"
#include "vikd/core/error.h"
#include "vikd/imu/preintegration.h"

namespace vikd {

using imu_internal::CheckFiniteSample;

ImuPropagator::ImuPropagator(const ImuNoiseParams& params) : params_(params) {
  std::string why;
  CHECK(params_.IsValid(&why)) << "invalid ImuNoiseParams: " << why;
  g_W_ = params_.GravityW();
  Reset(NavState());
}

void ImuPropagator::Reset(const NavState& state) {
  CHECK(state.q_W_I.coeffs().allFinite() && state.q_W_I.coeffs().norm() > 0.0)
      << "invalid orientation";
  t_ns_ = state.t_ns;
  R_W_I_ = state.q_W_I.normalized().toRotationMatrix();
  p_W_I_ = state.p_W_I;
  v_W_I_ = state.v_W_I;
  b_a_ = state.b_a;
  b_g_ = state.b_g;
  b_v_ = state.b_v;
  has_prev_ = false;
}

VIKD_IMU_FLATTEN void ImuPropagator::Step(const ImuSample& from, const ImuSample& to, double dt,
                                          Eigen::Matrix3d* R, Eigen::Vector3d* p,
                                          Eigen::Vector3d* v) const {
  const bool midpoint = params_.scheme == ImuIntegrationScheme::kMidpoint;
  const Eigen::Vector3d w = midpoint ? Eigen::Vector3d(0.5 * (from.gyro + to.gyro) - b_g_)
                                     : Eigen::Vector3d(from.gyro - b_g_);
  Eigen::Matrix3d E;
  imu_internal::ExpAndRightJacobian(w * dt, &E, nullptr);
  const Eigen::Matrix3d R1 = *R * E;
  Eigen::Vector3d a_W = *R * (from.accel - b_a_);
  if (midpoint) a_W = 0.5 * (a_W + R1 * (to.accel - b_a_));
  a_W += g_W_;
  *p += *v * dt + (0.5 * dt * dt) * a_W;
  *v += a_W * dt;
  *R = R1;
}

void ImuPropagator::Propagate(const ImuSample& sample) {
  CheckFiniteSample(sample);
  if (has_prev_ && sample.t_ns <= prev_.t_ns) {
    throw InputError("imu", 0, "t_ns",
                     "sample time must increase (dt > 0), got " + std::to_string(prev_.t_ns) +
                         " then " + std::to_string(sample.t_ns));
  }
  if (sample.t_ns > t_ns_) {
    const ImuSample from =
        !has_prev_ ? sample : (prev_.t_ns == t_ns_ ? prev_ : InterpolateImu(prev_, sample, t_ns_));
    Step(from, sample, DeltaSeconds(t_ns_, sample.t_ns), &R_W_I_, &p_W_I_, &v_W_I_);
    // Re-orthonormalize occasionally is unnecessary: the product of exact rotations drifts by
    // ~1e-16 per step, far below the integration error.
    t_ns_ = sample.t_ns;
  }
  prev_ = sample;
  has_prev_ = true;
}

void ImuPropagator::Propagate(const std::vector<ImuSample>& samples) {
  for (const ImuSample& s : samples) Propagate(s);
}

NavState ImuPropagator::state() const {
  NavState s;
  s.t_ns = t_ns_;
  s.p_W_I = p_W_I_;
  s.q_W_I = Eigen::Quaterniond(R_W_I_).normalized();
  s.v_W_I = v_W_I_;
  s.b_a = b_a_;
  s.b_g = b_g_;
  s.b_v = b_v_;
  return s;
}

NavState ImuPropagator::StateAt(Timestamp t) const {
  if (t < t_ns_) {
    throw InputError("imu", 0, "t_ns",
                     "cannot propagate backwards: asked for " + std::to_string(t) +
                         ", state is at " + std::to_string(t_ns_));
  }
  if (t == t_ns_) return state();
  if (!has_prev_) {
    throw InputError("imu", 0, "t_ns", "no IMU sample fed yet: cannot extrapolate the state");
  }
  Eigen::Matrix3d R = R_W_I_;
  Eigen::Vector3d p = p_W_I_, v = v_W_I_;
  Step(prev_, prev_, DeltaSeconds(t_ns_, t), &R, &p, &v);
  NavState s = state();
  s.t_ns = t;
  s.p_W_I = p;
  s.q_W_I = Eigen::Quaterniond(R).normalized();
  s.v_W_I = v;
  return s;
}

NavState PropagateImu(const NavState& state, const std::vector<ImuSample>& samples, Timestamp t,
                      const ImuNoiseParams& params) {
  if (t < state.t_ns) {
    throw InputError("imu", 0, "t_ns",
                     "cannot propagate backwards: asked for " + std::to_string(t) +
                         ", state is at " + std::to_string(state.t_ns));
  }
  if (t == state.t_ns) return state;
  ImuPropagator propagator(params);
  propagator.Reset(state);
  propagator.Propagate(ImuKnotsInSpan(samples, state.t_ns, t));
  return propagator.state();
}

}  // namespace vikd
