#include "vikd/imu/preintegration.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <string>

#include "imu_math.h"
#include "vikd/core/error.h"
#include "vikd/core/so3.h"

namespace vikd {

using imu_internal::CheckFiniteSample;
using imu_internal::ExpAndRightJacobian;

ImuSample InterpolateImu(const ImuSample& a, const ImuSample& b, Timestamp t) {
  CHECK_LT(a.t_ns, b.t_ns);
  CHECK_LE(a.t_ns, t);
  CHECK_LE(t, b.t_ns);
  if (t == a.t_ns) return a;
  if (t == b.t_ns) return b;
  const double alpha = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  ImuSample s;
  s.t_ns = t;
  s.gyro = (1.0 - alpha) * a.gyro + alpha * b.gyro;
  s.accel = (1.0 - alpha) * a.accel + alpha * b.accel;
  return s;
}

std::vector<ImuSample> ImuKnotsInSpan(const std::vector<ImuSample>& samples, Timestamp t_i,
                                      Timestamp t_j) {
  if (t_j <= t_i) {
    throw InputError("imu", 0, "t_ns",
                     "integration span must have t_j > t_i, got t_i=" + std::to_string(t_i) +
                         " t_j=" + std::to_string(t_j));
  }
  if (samples.empty() || samples.front().t_ns > t_i || samples.back().t_ns < t_j) {
    throw InputError(
        "imu", 0, "t_ns",
        "samples do not cover the span [" + std::to_string(t_i) + ", " + std::to_string(t_j) + "]" +
            (samples.empty() ? std::string(" (no samples)")
                             : " (samples span [" + std::to_string(samples.front().t_ns) + ", " +
                                   std::to_string(samples.back().t_ns) + "])"));
  }
  const auto by_time = [](const ImuSample& s, Timestamp t) { return s.t_ns < t; };
  // lo: first sample with t ≥ t_i; hi: last sample with t ≤ t_j.
  const size_t lo = static_cast<size_t>(
      std::lower_bound(samples.begin(), samples.end(), t_i, by_time) - samples.begin());
  const size_t hi = static_cast<size_t>(std::upper_bound(samples.begin(), samples.end(), t_j,
                                                         [](Timestamp t, const ImuSample& s) {
                                                           return t < s.t_ns;
                                                         }) -
                                        samples.begin()) -
                    1;
  const size_t first = samples[lo].t_ns == t_i ? lo : lo - 1;
  const size_t last = samples[hi].t_ns == t_j ? hi : hi + 1;
  for (size_t k = first; k <= last; ++k) {
    CheckFiniteSample(samples[k]);
    if (k > first && samples[k].t_ns <= samples[k - 1].t_ns) {
      throw InputError("imu", 0, "t_ns",
                       "timestamps must be strictly increasing, got " +
                           std::to_string(samples[k - 1].t_ns) + " then " +
                           std::to_string(samples[k].t_ns) + " (dt <= 0)");
    }
  }
  std::vector<ImuSample> knots;
  knots.reserve(hi + 3 - std::min(lo, hi + 1));
  knots.push_back(samples[lo].t_ns == t_i ? samples[lo]
                                          : InterpolateImu(samples[lo - 1], samples[lo], t_i));
  for (size_t k = lo; k <= hi && k < samples.size(); ++k) {
    if (samples[k].t_ns > t_i && samples[k].t_ns < t_j) knots.push_back(samples[k]);
  }
  knots.push_back(samples[hi].t_ns == t_j ? samples[hi]
                                          : InterpolateImu(samples[hi], samples[hi + 1], t_j));
  return knots;
}

ImuPreintegrator::ImuPreintegrator(const ImuNoiseParams& params, const Eigen::Vector3d& b_a_lin,
                                   const Eigen::Vector3d& b_g_lin)
    : params_(params), b_a_lin_(b_a_lin), b_g_lin_(b_g_lin) {
  std::string why;
  CHECK(params_.IsValid(&why)) << "invalid ImuNoiseParams: " << why;
  CHECK(b_a_lin_.allFinite() && b_g_lin_.allFinite()) << "non-finite linearization bias";
  gyro_var_c_ = params_.gyroscope_noise_density * params_.gyroscope_noise_density;
  accel_var_c_ = params_.accelerometer_noise_density * params_.accelerometer_noise_density;
  Reset();
}

void ImuPreintegrator::ResetDeltas() {
  delta_t_ = 0.0;
  delta_R_.setIdentity();
  delta_v_.setZero();
  delta_p_.setZero();
  covariance_.setZero();
  d_delta_d_bias_.setZero();
  sqrt_information_.setZero();
  finalized_ = false;
  t_end_ = t_start_;
}

void ImuPreintegrator::Reset() {
  knots_.clear();
  t_start_ = 0;
  ResetDeltas();
}

void ImuPreintegrator::Append(const ImuSample& sample) {
  CheckFiniteSample(sample);
  if (knots_.empty()) {
    knots_.push_back(sample);
    t_start_ = t_end_ = sample.t_ns;
    finalized_ = false;
    return;
  }
  if (sample.t_ns <= t_end_) {
    throw InputError("imu", 0, "t_ns",
                     "sample time must increase (dt > 0), got " + std::to_string(t_end_) +
                         " then " + std::to_string(sample.t_ns));
  }
  IntegrateStep(knots_.back(), sample);
  knots_.push_back(sample);
  t_end_ = sample.t_ns;
  delta_t_ = DeltaSeconds(t_start_, t_end_);
  finalized_ = false;
}

void ImuPreintegrator::Integrate(const std::vector<ImuSample>& samples, Timestamp t_i,
                                 Timestamp t_j) {
  std::vector<ImuSample> knots = ImuKnotsInSpan(samples, t_i, t_j);  // throws before mutating
  Reset();
  knots_.reserve(knots.size());
  for (const ImuSample& k : knots) Append(k);
  Finalize();
}

namespace {

using Matrix9d = ImuPreintegrator::Matrix9d;
using Matrix96d = ImuPreintegrator::Matrix96d;

// The helpers below are the sections of IntegrateStep; being in this file, VIKD_IMU_FLATTEN
// inlines them into it.

// Bias Jacobian J' = A J − [B_a B_g], rows (φ, v, p), columns (b_a, b_g). Uses the old J.
void PropagateBiasJacobian(double dt, const Eigen::Matrix3d& Phi, const Eigen::Matrix3d& Fd,
                           const Eigen::Matrix3d& Fd2, const Eigen::Matrix3d& Bg_f,
                           const Eigen::Matrix3d& Bg_v, const Eigen::Matrix3d& Bg_p,
                           const Eigen::Matrix3d& Ba_v, const Eigen::Matrix3d& Ba_p,
                           Matrix96d* bias_jacobian) {
  Matrix96d& J = *bias_jacobian;
  const Eigen::Matrix<double, 3, 6> Jf = J.topRows<3>();
  const Eigen::Matrix<double, 3, 6> Jv = J.middleRows<3>(3);
  J.middleRows<3>(6) += dt * Jv + Fd2 * Jf;
  J.middleRows<3>(3) += Fd * Jf;
  J.topRows<3>() = Phi * Jf;
  J.block<3, 3>(0, 3) -= Bg_f;
  J.block<3, 3>(3, 0) -= Ba_v;
  J.block<3, 3>(3, 3) -= Bg_v;
  J.block<3, 3>(6, 0) -= Ba_p;
  J.block<3, 3>(6, 3) -= Bg_p;
}

// Σ ← A Σ Aᵀ, by 3x3 blocks using A's structure and Σ's symmetry: X = A Σ, then the upper
// blocks of X Aᵀ (10 3x3 products instead of dense 9x9).
void PropagateCovariance(double dt, const Eigen::Matrix3d& E, const Eigen::Matrix3d& Phi,
                         const Eigen::Matrix3d& Fd, Matrix9d* covariance) {
  Matrix9d& S = *covariance;
  const Eigen::Matrix3d Sff = S.block<3, 3>(0, 0), Sfv = S.block<3, 3>(0, 3);
  const Eigen::Matrix3d Sfp = S.block<3, 3>(0, 6), Svv = S.block<3, 3>(3, 3);
  const Eigen::Matrix3d Svp = S.block<3, 3>(3, 6), Spp = S.block<3, 3>(6, 6);
  Eigen::Matrix3d FdSff, FdSfv, FdSfp;
  FdSff.noalias() = Fd * Sff;
  FdSfv.noalias() = Fd * Sfv;
  FdSfp.noalias() = Fd * Sfp;
  const double hdt = 0.5 * dt;
  // X = A Σ (rows φ, v, p).
  Eigen::Matrix3d X_ff, X_fv, X_fp;
  X_ff.noalias() = Phi * Sff;
  X_fv.noalias() = Phi * Sfv;
  X_fp.noalias() = Phi * Sfp;
  const Eigen::Matrix3d X_vf = Sfv.transpose() + FdSff;
  const Eigen::Matrix3d X_vv = Svv + FdSfv;
  const Eigen::Matrix3d X_vp = Svp + FdSfp;
  const Eigen::Matrix3d X_pf = Sfp.transpose() + dt * Sfv.transpose() + hdt * FdSff;
  const Eigen::Matrix3d X_pv = Svp.transpose() + dt * Svv + hdt * FdSfv;
  const Eigen::Matrix3d X_pp = Spp + dt * Svp + hdt * FdSfp;
  // Σ' = X Aᵀ, (Aᵀ) columns: φ → [E; 0; 0], v → [Fdᵀ; I; 0], p → [½dt Fdᵀ; dt I; I].
  Eigen::Matrix3d Y_f, Y_v, Y_p, N_ff;
  Y_f.noalias() = X_ff * Fd.transpose();
  Y_v.noalias() = X_vf * Fd.transpose();
  Y_p.noalias() = X_pf * Fd.transpose();
  N_ff.noalias() = X_ff * E;
  S.block<3, 3>(0, 0) = N_ff;
  S.block<3, 3>(0, 3) = X_fv + Y_f;
  S.block<3, 3>(0, 6) = X_fp + dt * X_fv + hdt * Y_f;
  S.block<3, 3>(3, 3) = X_vv + Y_v;
  S.block<3, 3>(3, 6) = X_vp + dt * X_vv + hdt * Y_v;
  S.block<3, 3>(6, 6) = X_pp + dt * X_pv + hdt * Y_p;
  S.block<3, 3>(3, 0) = S.block<3, 3>(0, 3).transpose();
  S.block<3, 3>(6, 0) = S.block<3, 3>(0, 6).transpose();
  S.block<3, 3>(6, 3) = S.block<3, 3>(3, 6).transpose();
}

// Accelerometer white noise (isotropic, so invariant to the rotation into frame i),
// integrated exactly over the step: cov(δv, δp) = σ_a² [dt, dt²/2; dt²/2, dt³/3] ⊗ I.
void AddAccelNoise(double accel_var_c, double dt, double dt2, Matrix9d* covariance) {
  Matrix9d& S = *covariance;
  const double qa_vv = accel_var_c * dt;
  const double qa_vp = 0.5 * accel_var_c * dt2;
  const double qa_pp = accel_var_c * dt2 * dt / 3.0;
  for (int k = 0; k < 3; ++k) {
    S(3 + k, 3 + k) += qa_vv;
    S(3 + k, 6 + k) += qa_vp;
    S(6 + k, 3 + k) += qa_vp;
    S(6 + k, 6 + k) += qa_pp;
  }
}

}  // namespace

// One step from knot `a` to knot `b` (docs/imu.md, "Integration step"). With ε_g, ε_a
// perturbations of the (bias-removed) gyro and accel inputs, the error state e = [δφ, δv, δp]
// evolves as e' = A e + B_g ε_g + B_a ε_a with
//   A = [Φ 0 0; F dt I 0; ½F dt² dt·I I],  B_g = [Jr dt; G dt; ½G dt²],  B_a = [0; H dt; ½H dt²]
// where Φ = Exp(ω̄dt)ᵀ, F = ∂ā/∂δφ, G = ∂ā/∂ε_g, H = ∂ā/∂ε_a. The bias enters as ε = −δb, so
// the bias Jacobian evolves as J' = A J − [B_a B_g]. These are the exact derivatives of the
// discrete recursion, so the first-order correction is exact in b_a (Δv, Δp are linear in b_a).
VIKD_IMU_FLATTEN void ImuPreintegrator::IntegrateStep(const ImuSample& a, const ImuSample& b) {
  const double dt = DeltaSeconds(a.t_ns, b.t_ns);
  const double dt2 = dt * dt;
  const bool midpoint = params_.scheme == ImuIntegrationScheme::kMidpoint;
  const Eigen::Vector3d f0 = a.accel - b_a_lin_;
  const Eigen::Vector3d w = midpoint ? Eigen::Vector3d(0.5 * (a.gyro + b.gyro) - b_g_lin_)
                                     : Eigen::Vector3d(a.gyro - b_g_lin_);
  Eigen::Matrix3d E, Jr;
  ExpAndRightJacobian(w * dt, &E, &Jr);
  const Eigen::Matrix3d R0 = delta_R_;
  const Eigen::Matrix3d R1 = R0 * E;
  const Eigen::Matrix3d Phi = E.transpose();

  Eigen::Vector3d acc;  // ā, in frame i
  Eigen::Matrix3d F;    // ∂ā/∂δφ
  Eigen::Matrix3d G;    // ∂ā/∂ε_g (zero for Euler)
  Eigen::Matrix3d H;    // ∂ā/∂ε_a
  if (midpoint) {
    const Eigen::Vector3d f1 = b.accel - b_a_lin_;
    const Eigen::Matrix3d R1_f1x = R1 * so3::Skew(f1);
    acc = 0.5 * (R0 * f0 + R1 * f1);
    F = -0.5 * (R0 * so3::Skew(f0) + R1_f1x * Phi);
    G = (-0.5 * dt) * R1_f1x * Jr;
    H = 0.5 * (R0 + R1);
  } else {
    acc = R0 * f0;
    F = -R0 * so3::Skew(f0);
    G.setZero();
    H = R0;
  }

  // Nominal.
  delta_p_ += delta_v_ * dt + 0.5 * dt2 * acc;
  delta_v_ += acc * dt;
  delta_R_ = R1;

  const Eigen::Matrix3d Fd = F * dt;
  const Eigen::Matrix3d Fd2 = 0.5 * dt * Fd;
  const Eigen::Matrix3d Bg_f = Jr * dt;
  const Eigen::Matrix3d Bg_v = G * dt;
  const Eigen::Matrix3d Bg_p = 0.5 * dt * Bg_v;
  const Eigen::Matrix3d Ba_v = H * dt;
  const Eigen::Matrix3d Ba_p = 0.5 * dt * Ba_v;

  PropagateBiasJacobian(dt, Phi, Fd, Fd2, Bg_f, Bg_v, Bg_p, Ba_v, Ba_p, &d_delta_d_bias_);
  // Covariance Σ' = A Σ Aᵀ + B_g (σ_g²/dt) B_gᵀ + Q_a.
  PropagateCovariance(dt, E, Phi, Fd, &covariance_);
  // Gyro white noise: the step's mean rate has variance σ_g²/dt (docs/imu.md).
  Matrix9d& S = covariance_;
  const double q_g = gyro_var_c_ / dt;
  S.topLeftCorner<3, 3>() += (q_g * Bg_f) * Bg_f.transpose();
  if (midpoint) {
    const Eigen::Matrix3d M_fv = (q_g * Bg_f) * Bg_v.transpose();
    const Eigen::Matrix3d M_vv = (q_g * Bg_v) * Bg_v.transpose();
    S.block<3, 3>(0, 3) += M_fv;
    S.block<3, 3>(3, 0) += M_fv.transpose();
    S.block<3, 3>(0, 6) += (0.5 * dt) * M_fv;
    S.block<3, 3>(6, 0) += (0.5 * dt) * M_fv.transpose();
    S.block<3, 3>(3, 3) += M_vv;
    S.block<3, 3>(3, 6) += (0.5 * dt) * M_vv;
    S.block<3, 3>(6, 3) += (0.5 * dt) * M_vv;
    S.block<3, 3>(6, 6) += (0.25 * dt2) * M_vv;
  }
  AddAccelNoise(accel_var_c_, dt, dt2, &S);
}

bool ImuPreintegrator::Finalize() {
  if (knots_.size() < 2) {
    throw InputError("imu", 0, "t_ns", "nothing integrated: a preintegration needs two samples");
  }
  covariance_ = 0.5 * (covariance_ + covariance_.transpose()).eval();
  Eigen::LLT<Matrix9d> llt(covariance_);
  if (llt.info() != Eigen::Success) {
    finalized_ = false;
    return false;
  }
  sqrt_information_ = llt.matrixL().solve(Matrix9d::Identity());  // L⁻¹ (lower triangular)
  finalized_ = sqrt_information_.allFinite();
  return finalized_;
}

const ImuPreintegrator::Matrix9d& ImuPreintegrator::SqrtInformation() const {
  CHECK(finalized_) << "ImuPreintegrator::SqrtInformation() before a successful Finalize()";
  return sqrt_information_;
}

Eigen::Matrix3d ImuPreintegrator::CorrectedDeltaR(const Eigen::Vector3d& b_g) const {
  return delta_R_ * so3::Exp(Eigen::Vector3d(d_R_d_bg() * (b_g - b_g_lin_)));
}

Eigen::Vector3d ImuPreintegrator::CorrectedDeltaV(const Eigen::Vector3d& b_a,
                                                  const Eigen::Vector3d& b_g) const {
  return delta_v_ + d_v_d_ba() * (b_a - b_a_lin_) + d_v_d_bg() * (b_g - b_g_lin_);
}

Eigen::Vector3d ImuPreintegrator::CorrectedDeltaP(const Eigen::Vector3d& b_a,
                                                  const Eigen::Vector3d& b_g) const {
  return delta_p_ + d_p_d_ba() * (b_a - b_a_lin_) + d_p_d_bg() * (b_g - b_g_lin_);
}

bool ImuPreintegrator::NeedsRepropagation(const Eigen::Vector3d& b_a,
                                          const Eigen::Vector3d& b_g) const {
  return (b_a - b_a_lin_).norm() > params_.reintegration_threshold_ba ||
         (b_g - b_g_lin_).norm() > params_.reintegration_threshold_bg;
}

bool ImuPreintegrator::RepropagateIfNeeded(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g) {
  if (!NeedsRepropagation(b_a, b_g)) return false;
  Repropagate(b_a, b_g);
  return true;
}

void ImuPreintegrator::Repropagate(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g) {
  CHECK(b_a.allFinite() && b_g.allFinite()) << "non-finite bias";
  b_a_lin_ = b_a;
  b_g_lin_ = b_g;
  ResetDeltas();
  for (size_t k = 1; k < knots_.size(); ++k) IntegrateStep(knots_[k - 1], knots_[k]);
  if (!knots_.empty()) {
    t_end_ = knots_.back().t_ns;
    delta_t_ = DeltaSeconds(t_start_, t_end_);
  }
  if (knots_.size() >= 2) Finalize();
}

NavState ImuPreintegrator::Predict(const NavState& state_i) const {
  const Eigen::Matrix3d R_W_Ii = state_i.q_W_I.normalized().toRotationMatrix();
  const Eigen::Vector3d g_W = params_.GravityW();
  const double dt = delta_t_;
  NavState state_j = state_i;
  state_j.t_ns = t_end_;
  state_j.q_W_I = Eigen::Quaterniond(R_W_Ii * CorrectedDeltaR(state_i.b_g)).normalized();
  state_j.v_W_I = state_i.v_W_I + g_W * dt + R_W_Ii * CorrectedDeltaV(state_i.b_a, state_i.b_g);
  state_j.p_W_I = state_i.p_W_I + state_i.v_W_I * dt + 0.5 * dt * dt * g_W +
                  R_W_Ii * CorrectedDeltaP(state_i.b_a, state_i.b_g);
  return state_j;
}

}  // namespace vikd
