#include "vikd/legs/leg_odometry.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "vikd/core/error.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

using Jacobian = Eigen::Matrix<double, 3, Eigen::Dynamic>;

// ∂(J(q) q̇)/∂q by central differences of the analytic Jacobian (3 x n). The step is small
// against joint ranges; the result only feeds covariances.
Jacobian FootVelocityDerivative(const RobotModel& robot, int leg, const Eigen::VectorXd& q,
                                const Eigen::VectorXd& dq) {
  const double h = 1e-6;
  Jacobian D(3, q.size());
  Jacobian Jp, Jm;
  for (int k = 0; k < q.size(); ++k) {
    Eigen::VectorXd qp = q, qm = q;
    qp[k] += h;
    qm[k] -= h;
    robot.FootPosition(leg, qp, &Jp);
    robot.FootPosition(leg, qm, &Jm);
    D.col(k) = (Jp - Jm) * dq / (2.0 * h);
  }
  return D;
}

// Mahalanobis distance² of e under covariance S; +inf when S is not positive definite.
double Mahalanobis2(const Eigen::Vector3d& e, const Eigen::Matrix3d& S) {
  const Eigen::LLT<Eigen::Matrix3d> llt(S);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return e.dot(llt.solve(e));
}

// Information-weighted mean of the contributions selected by `use` (skipping index `skip`).
bool WeightedMean(const std::vector<LegVelocityContribution>& legs, const std::vector<bool>& use,
                  int skip, Eigen::Vector3d* mean, Eigen::Matrix3d* cov) {
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
  Eigen::Vector3d eta = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t k = 0; k < legs.size(); ++k) {
    if (!use[k] || static_cast<int>(k) == skip) continue;
    const Eigen::Matrix3d inv = legs[k].cov.inverse();
    info += inv;
    eta += inv * legs[k].v_I;
    ++n;
  }
  if (n == 0) return false;
  *cov = info.inverse();
  *mean = *cov * eta;
  return mean->allFinite() && cov->allFinite();
}

}  // namespace

Eigen::Vector3d StanceVelocityInImu(const RobotModel& robot, int leg,
                                    const Eigen::Isometry3d& T_B_I, const Eigen::VectorXd& q_leg,
                                    const Eigen::VectorXd& dq_leg, const Eigen::Vector3d& omega_I,
                                    const LegNoise* noise, Eigen::Matrix3d* cov) {
  CHECK_EQ(q_leg.size(), dq_leg.size());
  Jacobian J;
  const Eigen::Vector3d p_B_foot = robot.FootPosition(leg, q_leg, &J);
  const Eigen::Matrix3d R_I_B = T_B_I.linear().transpose();
  const Eigen::Vector3d r_I = R_I_B * (p_B_foot - T_B_I.translation());
  // The foot is fixed in W: 0 = v_W_I + R_W_I (ω_I × r_I + ṙ_I), ṙ_I = R_I_B J q̇.
  const Eigen::Vector3d v_I = -R_I_B * (J * dq_leg) - omega_I.cross(r_I);
  if (cov) {
    CHECK(noise != nullptr) << "a covariance needs the noise model";
    const Jacobian d_v_d_q =
        -R_I_B * FootVelocityDerivative(robot, leg, q_leg, dq_leg) - so3::Skew(omega_I) * R_I_B * J;
    const Jacobian d_v_d_dq = -R_I_B * J;
    const Eigen::Matrix3d d_v_d_omega = so3::Skew(r_I);
    *cov = noise->joint_position * noise->joint_position * d_v_d_q * d_v_d_q.transpose() +
           noise->joint_velocity * noise->joint_velocity * d_v_d_dq * d_v_d_dq.transpose() +
           d_v_d_omega * noise->omega_cov * d_v_d_omega.transpose();
  }
  return v_I;
}

Eigen::Vector3d StanceDisplacementInImu(const RobotModel& robot, int leg,
                                        const Eigen::Isometry3d& T_B_I,
                                        const Eigen::VectorXd& q0_leg,
                                        const Eigen::VectorXd& q1_leg,
                                        const Eigen::Matrix3d& R_I0_I1, double dt_s,
                                        const LegNoise* noise, Eigen::Matrix3d* cov) {
  Jacobian J0, J1;
  const Eigen::Matrix3d R_I_B = T_B_I.linear().transpose();
  const Eigen::Vector3d r0_I = R_I_B * (robot.FootPosition(leg, q0_leg, &J0) - T_B_I.translation());
  const Eigen::Vector3d r1_I = R_I_B * (robot.FootPosition(leg, q1_leg, &J1) - T_B_I.translation());
  // p_W_I0 + R_W_I0 r0 = p_W_I1 + R_W_I1 r1  ⇒  R_W_I0ᵀ (p_W_I1 − p_W_I0) = r0 − ΔR r1.
  const Eigen::Vector3d d = r0_I - R_I0_I1 * r1_I;
  if (cov) {
    CHECK(noise != nullptr) << "a covariance needs the noise model";
    const Jacobian A0 = R_I_B * J0;
    const Jacobian A1 = -R_I0_I1 * R_I_B * J1;
    const Eigen::Matrix3d A_phi = R_I0_I1 * so3::Skew(r1_I);  // right perturbation of ΔR
    const double s2 = noise->joint_position * noise->joint_position;
    *cov = s2 * (A0 * A0.transpose() + A1 * A1.transpose()) +
           dt_s * dt_s * A_phi * noise->omega_cov * A_phi.transpose();
  }
  return d;
}

double ChiSquare3Quantile(double p) {
  CHECK(p > 0.0 && p < 1.0) << "probability " << p;
  // CDF of χ²₃: erf(√(x/2)) − √(2x/π) e^(−x/2); monotone, so bisection is exact enough.
  auto cdf = [](double x) {
    return std::erf(std::sqrt(0.5 * x)) - std::sqrt(2.0 * x / M_PI) * std::exp(-0.5 * x);
  };
  double lo = 0.0, hi = 1.0;
  while (cdf(hi) < p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

bool LegOdometryOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(noise.joint_position >= 0.0) || !(noise.joint_velocity >= 0.0) ||
      !std::isfinite(noise.joint_position) || !std::isfinite(noise.joint_velocity)) {
    return fail("noise.joint_position, noise.joint_velocity: expected finite values >= 0");
  }
  if (!noise.omega_cov.allFinite() || (noise.omega_cov - noise.omega_cov.transpose()).norm() >
                                          1e-12 * (1.0 + noise.omega_cov.norm())) {
    return fail("noise.omega_cov: expected a finite symmetric matrix");
  }
  if (!(model_noise_mps > 0.0) || !std::isfinite(model_noise_mps)) {
    return fail("model_noise_mps: expected a finite value > 0 (keeps covariances invertible)");
  }
  if (!(impact_noise_mps >= 0.0) || !std::isfinite(impact_noise_mps)) {
    return fail("impact_noise_mps: expected a finite value >= 0");
  }
  if (!(slip_gate_probability > 0.0 && slip_gate_probability < 1.0)) {
    return fail("slip_gate_probability: expected a value in (0, 1)");
  }
  if (!(max_difference_dt_s > 0.0)) return fail("max_difference_dt_s: expected a value > 0");
  return true;
}

LegOdometry::LegOdometry(const RobotModel& robot, const Eigen::Isometry3d& T_B_I,
                         const std::vector<std::string>& joint_names,
                         const LegOdometryOptions& options)
    : robot_(robot), T_B_I_(T_B_I), map_(robot.MapJoints(joint_names)), options_(options) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  gate_ = ChiSquare3Quantile(options_.slip_gate_probability);
  Reset();
}

void LegOdometry::Reset() {
  stats_ = LegOdometryStats{};
  stats_.evaluated_per_leg.assign(robot_.NumLegs(), 0);
  stats_.rejected_per_leg.assign(robot_.NumLegs(), 0);
  has_previous_ = false;
}

bool LegOdometry::Fuse(std::vector<LegVelocityContribution>* legs, const VelocityPrior* prior,
                       Eigen::Vector3d* v_I, Eigen::Matrix3d* cov, double* inflation) {
  CHECK(legs != nullptr && v_I != nullptr && cov != nullptr && inflation != nullptr);
  const int n = static_cast<int>(legs->size());
  std::vector<bool> use(n, true);
  for (LegVelocityContribution& c : *legs) {
    c.rejected = false;
    c.slip_chi2 = 0.0;
    ++stats_.leg_samples_evaluated;
    if (c.leg >= 0 && c.leg < robot_.NumLegs()) ++stats_.evaluated_per_leg[c.leg];
  }
  // 1) Against the IMU prediction, leg by leg.
  if (prior) {
    for (int k = 0; k < n; ++k) {
      LegVelocityContribution& c = (*legs)[k];
      const double d2 = Mahalanobis2(c.v_I - prior->v_I, c.cov + prior->cov);
      c.slip_chi2 = std::max(c.slip_chi2, d2);
      if (d2 > gate_) use[k] = false;
    }
  }
  // 2) Leave-one-out against the other legs: drop the worst offender while one exceeds the
  // gate and at least 3 legs remain (with 2 it is ambiguous which one slipped).
  if (options_.leave_one_out) {
    while (true) {
      const int remaining = static_cast<int>(std::count(use.begin(), use.end(), true));
      if (remaining < 2) break;
      int worst = -1;
      double worst_d2 = -1.0;
      for (int k = 0; k < n; ++k) {
        if (!use[k]) continue;
        Eigen::Vector3d v_o;
        Eigen::Matrix3d cov_o;
        if (!WeightedMean(*legs, use, k, &v_o, &cov_o)) continue;
        const double d2 = Mahalanobis2((*legs)[k].v_I - v_o, (*legs)[k].cov + cov_o);
        (*legs)[k].slip_chi2 = std::max((*legs)[k].slip_chi2, d2);
        if (d2 > worst_d2) {
          worst_d2 = d2;
          worst = k;
        }
      }
      if (remaining < 3 || worst < 0 || worst_d2 <= gate_) break;
      use[worst] = false;
    }
  }
  for (int k = 0; k < n; ++k) {
    LegVelocityContribution& c = (*legs)[k];
    c.rejected = !use[k];
    if (c.rejected) {
      ++stats_.leg_samples_rejected;
      if (c.leg >= 0 && c.leg < robot_.NumLegs()) ++stats_.rejected_per_leg[c.leg];
    }
  }
  if (!WeightedMean(*legs, use, -1, v_I, cov)) return false;
  *inflation = 1.0;
  const int used = static_cast<int>(std::count(use.begin(), use.end(), true));
  if (options_.inflate_on_disagreement && used >= 2) {
    double chi2 = 0.0;
    for (int k = 0; k < n; ++k) {
      if (!use[k]) continue;
      const Eigen::Vector3d e = (*legs)[k].v_I - *v_I;
      chi2 += e.dot((*legs)[k].cov.inverse() * e);
    }
    const double dof = 3.0 * (used - 1);
    if (chi2 > dof) {
      *inflation = chi2 / dof;
      *cov *= *inflation;
    }
  }
  return true;
}

bool LegOdometry::Process(const JointState& sample, const std::vector<LegContact>& contacts,
                          const Eigen::Vector3d& omega_I, LegVelocityMeasurement* out,
                          const VelocityPrior* prior) {
  CHECK(out != nullptr);
  CHECK_EQ(static_cast<int>(contacts.size()), robot_.NumLegs());
  if (has_previous_ && sample.t_ns <= previous_.t_ns) {
    throw InputError("joints", 0, "t_ns",
                     "expected strictly increasing timestamps, got " + std::to_string(sample.t_ns) +
                         " after " + std::to_string(previous_.t_ns));
  }
  ++stats_.samples;
  const bool by_velocity = options_.source == LegOdometryOptions::VelocitySource::kJointVelocity;
  if (by_velocity && sample.dq.size() != sample.q.size()) {
    throw InputError("joints", 0, "dq_",
                     "velocity source kJointVelocity needs joint velocities (dq_ columns)");
  }
  const double model2 = options_.model_noise_mps * options_.model_noise_mps;
  const double impact2 = options_.impact_noise_mps * options_.impact_noise_mps;
  std::vector<LegVelocityContribution> legs;
  bool have_interval = true;
  double dt = 0.0;
  Eigen::Matrix3d R_I0_I1 = Eigen::Matrix3d::Identity();
  if (!by_velocity) {
    have_interval = has_previous_;
    if (have_interval) {
      dt = DeltaSeconds(previous_.t_ns, sample.t_ns);
      if (dt > options_.max_difference_dt_s) {
        have_interval = false;
        ++stats_.samples_skipped_gap;
      }
      // Mean rate over the interval (trapezoid), as the gyro gives it at both ends.
      R_I0_I1 = so3::Exp(Eigen::Vector3d(0.5 * (previous_omega_I_ + omega_I) * dt));
    }
  }
  if (have_interval) {
    for (int leg = 0; leg < robot_.NumLegs(); ++leg) {
      const bool stance = contacts[leg].stance && (by_velocity || previous_contacts_[leg].stance);
      if (!stance) continue;
      LegVelocityContribution c;
      c.leg = leg;
      c.impact = contacts[leg].impact || (!by_velocity && previous_contacts_[leg].impact);
      const Eigen::VectorXd q = RobotModel::LegVector(map_, leg, sample.q);
      if (by_velocity) {
        const Eigen::VectorXd dq = RobotModel::LegVector(map_, leg, sample.dq);
        c.v_I = StanceVelocityInImu(robot_, leg, T_B_I_, q, dq, omega_I, &options_.noise, &c.cov);
      } else {
        const Eigen::VectorXd q0 = RobotModel::LegVector(map_, leg, previous_.q);
        const Eigen::Vector3d d = StanceDisplacementInImu(robot_, leg, T_B_I_, q0, q, R_I0_I1, dt,
                                                          &options_.noise, &c.cov);
        c.v_I = d / dt;
        c.cov /= dt * dt;
      }
      c.cov += model2 * Eigen::Matrix3d::Identity();
      if (c.impact) {
        c.cov += impact2 * Eigen::Matrix3d::Identity();
        ++stats_.leg_samples_impact;
      }
      if (c.v_I.allFinite() && c.cov.allFinite()) legs.push_back(c);
    }
  }
  bool produced = false;
  if (have_interval) {
    if (legs.empty()) {
      ++stats_.samples_without_stance;
    } else {
      LegVelocityMeasurement m;
      m.t_ns = by_velocity ? sample.t_ns : previous_.t_ns;
      m.dt_s = by_velocity ? 0.0 : dt;
      if (Fuse(&legs, prior, &m.v_I, &m.cov, &m.inflation)) {
        m.num_legs_used = static_cast<int>(
            std::count_if(legs.begin(), legs.end(), [](const auto& c) { return !c.rejected; }));
        m.legs = std::move(legs);
        if (m.inflation > 1.0) ++stats_.inflated_measurements;
        ++stats_.measurements;
        *out = std::move(m);
        produced = true;
      } else {
        ++stats_.samples_all_rejected;
      }
    }
  }
  has_previous_ = true;
  previous_ = sample;
  previous_contacts_ = contacts;
  previous_omega_I_ = omega_I;
  return produced;
}

}  // namespace vikd
