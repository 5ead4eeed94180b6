#include "vikd/filter/error_state_ekf.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "vikd/core/chi_square.h"
#include "vikd/core/so3.h"
#include "vikd/estimation/stationary_init.h"

namespace vikd {
namespace {

bool Fail(std::string* why, const std::string& what) {
  if (why) *why = what;
  return false;
}

}  // namespace

bool EkfOptions::IsValid(std::string* why) const {
  if (!init.IsValid(why)) return false;
  if (!(leg_velocity_sigma_floor >= 0)) return Fail(why, "leg_velocity_sigma_floor must be >= 0");
  if (!(leg_bias_random_walk > 0)) return Fail(why, "leg_bias_random_walk must be > 0");
  if (!(leg_floor_correlation_s >= 0 && std::isfinite(leg_floor_correlation_s))) {
    return Fail(why, "leg_floor_correlation_s must be finite and >= 0");
  }
  if (!(leg_scale_random_walk > 0 && std::isfinite(leg_scale_random_walk))) {
    return Fail(why, "leg_scale_random_walk must be finite and > 0");
  }
  if (!(gate_probability > 0 && gate_probability < 1)) {
    return Fail(why, "gate_probability must be in (0, 1)");
  }
  if (!(output_rate_hz > 0)) return Fail(why, "output_rate_hz must be > 0");
  if (!(gate_recovery_s >= 0)) return Fail(why, "gate_recovery_s must be >= 0");
  return true;
}

ErrorStateEkf::ErrorStateEkf(const EkfOptions& options, const ImuNoiseParams& imu_params)
    : options_(options), imu_params_(imu_params) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  CHECK(imu_params_.IsValid(&why)) << why;
  const bool leg_bias = options_.use_leg_odometry && options_.estimate_leg_bias;
  core_dim_ = kEkfDim + (leg_bias ? 3 : 0);
  if (options_.use_leg_odometry && options_.estimate_leg_scale) scale_index_ = core_dim_++;
  P_.setIdentity(core_dim_, core_dim_);
  output_period_ns_ = FromSeconds(1.0 / options_.output_rate_hz);
}

void ErrorStateEkf::InitializeFromState(const NavState& state) {
  Start(state, Eigen::Vector3d::Constant(options_.init.gyro_bias_sigma));
}

void ErrorStateEkf::Start(const NavState& state, const Eigen::Vector3d& gyro_bias_sigma) {
  CHECK(!initialized_) << "InitializeFromState on a running filter";
  const InitOptions& io = options_.init;
  x_ = state;
  last_leg_pass_ns_ = state.t_ns;
  last_leg_t_ns_ = state.t_ns;
  P_.setZero(core_dim_, core_dim_);
  clones_.clear();
  // The rotation error is in the body frame; the sigmas are for world tilt and yaw.
  const Eigen::Matrix3d R = state.q_W_I.normalized().toRotationMatrix();
  const Eigen::Vector3d w_var(io.tilt_sigma_rad * io.tilt_sigma_rad,
                              io.tilt_sigma_rad * io.tilt_sigma_rad,
                              io.yaw_sigma_rad * io.yaw_sigma_rad);
  P_.block<3, 3>(kEkfTheta, kEkfTheta) = R.transpose() * w_var.asDiagonal() * R;
  P_.block<3, 3>(kEkfP, kEkfP).diagonal().setConstant(io.position_sigma_m * io.position_sigma_m);
  P_.block<3, 3>(kEkfV, kEkfV)
      .diagonal()
      .setConstant(io.velocity_sigma_mps * io.velocity_sigma_mps);
  P_.block<3, 3>(kEkfBa, kEkfBa).diagonal().setConstant(io.accel_bias_sigma * io.accel_bias_sigma);
  P_.block<3, 3>(kEkfBg, kEkfBg).diagonal() = gyro_bias_sigma.cwiseAbs2();
  if (HasLegBias()) {
    P_.block<3, 3>(kEkfBv, kEkfBv).diagonal().setConstant(io.leg_bias_sigma * io.leg_bias_sigma);
  }
  if (scale_index_ >= 0) P_(scale_index_, scale_index_) = io.leg_scale_sigma * io.leg_scale_sigma;
  initialized_ = true;
  next_output_t_ = state.t_ns;
  // Keep only the sample at (or just before) the start: the left end of the next step.
  while (imu_.size() > 1) imu_.pop_front();
}

void ErrorStateEkf::AddImu(const ImuSample& sample) {
  if (!ImuSampleUsable(sample, !imu_.empty(), imu_.empty() ? 0 : imu_.back().t_ns)) {
    ++imu_rejected_;
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (!initialized_) {
    imu_.push_back(sample);
    StationaryStart start;
    if (options_.init.mode == InitOptions::Mode::kStationary &&
        TryStationaryStart(imu_, options_.init, &start)) {
      if (!start.warning.empty()) {
        events_.push_back(start.warning);
        LOG(WARNING) << start.warning;
      }
      Start(start.state, start.gyro_bias_sigma);
    }
    return;
  }
  Propagate(sample);
  const auto t1 = std::chrono::steady_clock::now();
  ApplyLegUpdates(sample.t_ns);
  leg_update_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  for (auto& updater : updaters_) updater->OnImu(sample, *this);
  if (x_.t_ns >= next_output_t_) {
    Output();
    next_output_t_ += output_period_ns_ * ((x_.t_ns - next_output_t_) / output_period_ns_ + 1);
  }
  if (high_rate_callback_) high_rate_callback_(x_);
  update_ms_.push_back(
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  update_t_ns_.push_back(sample.t_ns);
}

void ErrorStateEkf::Propagate(const ImuSample& sample) {
  if (imu_.empty()) {  // a start without a sample before it: hold this one
    imu_.push_back(sample);
    x_.t_ns = std::max(x_.t_ns, sample.t_ns);
    return;
  }
  const ImuSample& prev = imu_.back();
  const Timestamp t_from = std::max(prev.t_ns, x_.t_ns);
  const double dt = DeltaSeconds(t_from, sample.t_ns);
  if (dt > 0) {
    const Eigen::Vector3d w = 0.5 * (prev.gyro + sample.gyro) - x_.b_g;
    const Eigen::Vector3d f = 0.5 * (prev.accel + sample.accel) - x_.b_a;
    const auto t0 = std::chrono::steady_clock::now();
    EkfMatrix Phi, Q;
    EkfImuStep(w, f, dt, imu_params_, &x_, &Phi, &Q);
    EkfMatrix P_ii = P_.topLeftCorner<kEkfDim, kEkfDim>();
    P_ii = Phi * P_ii * Phi.transpose() + Q;
    P_.topLeftCorner<kEkfDim, kEkfDim>() = 0.5 * (P_ii + P_ii.transpose());
    const int rest = dim() - kEkfDim;
    if (rest > 0) {  // b_v, s_v and the clones stay where they are: only their cross terms move
      P_.topRightCorner(kEkfDim, rest) = Phi * P_.topRightCorner(kEkfDim, rest);
      P_.bottomLeftCorner(rest, kEkfDim) = P_.topRightCorner(kEkfDim, rest).transpose();
    }
    if (HasLegBias()) {
      const double q = options_.leg_bias_random_walk * options_.leg_bias_random_walk * dt;
      P_.block<3, 3>(kEkfBv, kEkfBv).diagonal().array() += q;
    }
    if (scale_index_ >= 0) {
      P_(scale_index_, scale_index_) +=
          options_.leg_scale_random_walk * options_.leg_scale_random_walk * dt;
    }
    ++propagations_;
    propagate_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  x_.t_ns = sample.t_ns;
  imu_.push_back(sample);
  while (imu_.size() > 1) imu_.pop_front();
}

void ErrorStateEkf::AddLegVelocity(const LegVelocityMeasurement& measurement) {
  if (!options_.use_leg_odometry || !initialized_) return;
  if (!measurement.v_I.allFinite() || !measurement.cov.allFinite()) return;
  legs_.push_back(measurement);
}

void ErrorStateEkf::ApplyLegUpdates(Timestamp t_ns) {
  const double floor2 = options_.leg_velocity_sigma_floor * options_.leg_velocity_sigma_floor;
  while (!legs_.empty() && legs_.front().t_ns <= t_ns) {
    const LegVelocityMeasurement m = legs_.front();
    legs_.pop_front();
    // Measurements are applied at the IMU sample that follows them; older ones are stale.
    if (DeltaSeconds(m.t_ns, t_ns) > 0.05) {
      ++leg_late_;
      continue;
    }
    Eigen::Matrix<double, 3, kEkfDim> H_imu;
    Eigen::Vector3d r = m.v_I - PredictImuFrameVelocity(x_, &H_imu);
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, dim());  // clones: no direct effect
    H.leftCols<kEkfDim>() = H_imu;
    if (HasLegBias()) {  // h = R_W_Iᵀ v_W_I + b_v
      r -= x_.b_v;
      H.block<3, 3>(0, kEkfBv).setIdentity();
    }
    if (scale_index_ >= 0) {  // h −= s_v P ṽ (the scale corrects the horizontal speed)
      const Eigen::Vector3d Pv(m.v_I.x(), m.v_I.y(), 0.0);
      r += x_.s_v * Pv;
      H.col(scale_index_) = -Pv;
    }
    double floor_scale = 1.0;
    if (options_.leg_floor_correlation_s > 0 && m.t_ns > last_leg_t_ns_) {
      floor_scale =
          std::max(1.0, options_.leg_floor_correlation_s / DeltaSeconds(last_leg_t_ns_, m.t_ns));
    }
    last_leg_t_ns_ = m.t_ns;
    const Eigen::Matrix3d R_n = m.cov + floor_scale * floor2 * Eigen::Matrix3d::Identity();
    double chi2 = std::numeric_limits<double>::quiet_NaN();
    bool applied = Update(r, H, R_n, &chi2);
    if (!applied && std::isfinite(chi2) && options_.gate_recovery_s > 0 &&
        DeltaSeconds(last_leg_pass_ns_, t_ns) > options_.gate_recovery_s) {
      // Locked out: the velocity covariance was too small for the legs. Inflate it isotropically
      // by q = 2|r|²/gate, so that rᵀ(S + q I)⁻¹r ≤ gate/2 and the legs get through.
      const double q = 2.0 * r.squaredNorm() / gate_thresholds_.at(3);
      P_.block<3, 3>(kEkfV, kEkfV) += q * Eigen::Matrix3d::Identity();
      applied = Update(r, H, R_n, &chi2);
      if (applied) ++leg_gate_recoveries_;
    }
    if (applied) {
      ++leg_accepted_;
      last_leg_pass_ns_ = t_ns;
    } else {
      ++leg_rejected_;
    }
  }
}

bool ErrorStateEkf::Update(const Eigen::VectorXd& r, const Eigen::MatrixXd& H,
                           const Eigen::MatrixXd& R_n, double* chi2_out) {
  const int n = dim();
  CHECK_EQ(H.cols(), n);
  CHECK_EQ(H.rows(), r.size());
  // Measurements touch a few error coordinates (legs: δθ, δv; a displacement: one clone and
  // δp), so P Hᵀ is built from those columns of P only.
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n, H.rows());  // P Hᵀ
  for (int j = 0; j < n; ++j) {
    if (!H.col(j).isZero(0.0)) C.noalias() += P_.col(j) * H.col(j).transpose();
  }
  const Eigen::MatrixXd S = H * C + R_n;
  const Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (S + S.transpose()));
  if (llt.info() != Eigen::Success || !r.allFinite()) {
    ++rejected_numerical_;
    return false;
  }
  const double chi2 = r.dot(llt.solve(r));
  if (chi2_out != nullptr) *chi2_out = chi2;
  const int dof = static_cast<int>(r.size());
  auto gate = gate_thresholds_.find(dof);
  if (gate == gate_thresholds_.end()) {
    gate = gate_thresholds_.emplace(dof, ChiSquareQuantile(options_.gate_probability, dof)).first;
  }
  if (!(chi2 <= gate->second)) {
    return false;
  }
  const Eigen::MatrixXd K = llt.solve(C.transpose()).transpose();
  // Joseph form, (I − KH) P (I − KH)ᵀ + K R Kᵀ, expanded: P + (K S − C) Kᵀ − K Cᵀ. It is the
  // same matrix for any gain, at O(n² m) instead of O(n³); only the lower triangle is computed
  // and then mirrored, so the result is exactly symmetric.
  const Eigen::MatrixXd KS_minus_C = K * S - C;
  P_.triangularView<Eigen::Lower>() += KS_minus_C * K.transpose();
  P_.triangularView<Eigen::Lower>() -= K * C.transpose();
  P_.triangularView<Eigen::StrictlyUpper>() = P_.transpose();
  DCHECK(Eigen::LLT<Eigen::MatrixXd>(P_).info() == Eigen::Success)
      << "P lost positive definiteness";
  ApplyCorrection(K * r);
  return true;
}

void ErrorStateEkf::ApplyCorrection(const Eigen::VectorXd& dx) {
  x_ = EkfBoxPlus(x_, dx.head<kEkfDim>());
  if (HasLegBias()) x_.b_v += dx.segment<3>(kEkfBv);
  if (scale_index_ >= 0) x_.s_v += dx[scale_index_];
  for (size_t k = 0; k < clones_.size(); ++k) {
    const int o = CloneOffset(static_cast<int>(k));
    EkfClone& c = clones_[k];
    c.q_W_I = (c.q_W_I * so3::ExpQuat(Eigen::Vector3d(dx.segment<3>(o)))).normalized();
    c.p_W_I += dx.segment<3>(o + 3);
  }
}

void ErrorStateEkf::AddClone() {
  const int n = dim();
  EkfClone c;
  c.t_ns = x_.t_ns;
  c.q_W_I = x_.q_W_I;
  c.p_W_I = x_.p_W_I;
  clones_.push_back(c);
  // The clone's error is [δθ, δp] of the core: its rows are those rows of P.
  Eigen::MatrixXd rows(kEkfCloneDim, n);
  rows.topRows<3>() = P_.middleRows<3>(kEkfTheta);
  rows.bottomRows<3>() = P_.middleRows<3>(kEkfP);
  P_.conservativeResize(n + kEkfCloneDim, n + kEkfCloneDim);
  P_.bottomLeftCorner(kEkfCloneDim, n) = rows;
  P_.topRightCorner(n, kEkfCloneDim) = rows.transpose();
  Eigen::Matrix<double, kEkfCloneDim, kEkfCloneDim> corner;
  corner.leftCols<3>() = rows.middleCols<3>(kEkfTheta);
  corner.rightCols<3>() = rows.middleCols<3>(kEkfP);
  P_.bottomRightCorner<kEkfCloneDim, kEkfCloneDim>() = corner;
  max_clones_ = std::max<int64_t>(max_clones_, static_cast<int64_t>(clones_.size()));
}

void ErrorStateEkf::RetireClonesBefore(Timestamp t_ns) {
  int retire = 0;
  while (retire < static_cast<int>(clones_.size()) && clones_[retire].t_ns < t_ns) ++retire;
  if (retire == 0) return;
  // Marginalizing a Gaussian's variables is dropping their rows and columns.
  std::vector<int> keep;
  for (int i = 0; i < core_dim_; ++i) keep.push_back(i);
  for (int i = CloneOffset(retire); i < dim(); ++i) keep.push_back(i);
  P_ = P_(keep, keep).eval();
  clones_.erase(clones_.begin(), clones_.begin() + retire);
}

int ErrorStateEkf::FindClone(Timestamp t_ns, Timestamp tolerance_ns) const {
  int best = -1;
  Timestamp best_d = tolerance_ns;
  for (size_t k = 0; k < clones_.size(); ++k) {
    const Timestamp d = std::llabs(clones_[k].t_ns - t_ns);
    if (d <= best_d) {
      best = static_cast<int>(k);
      best_d = d;
    }
  }
  return best;
}

void ErrorStateEkf::AddUpdater(std::unique_ptr<EkfUpdater> updater) {
  CHECK(updater != nullptr);
  updaters_.push_back(std::move(updater));
}

bool ErrorStateEkf::AddMeasurement(const Measurement& /*measurement*/) {
  ++unused_measurements_;
  return false;
}

void ErrorStateEkf::Output() {
  trajectory_.push_back(x_);
  EkfOutputCovariance c;
  c.t_ns = x_.t_ns;
  c.P_pp = P_.block<3, 3>(kEkfP, kEkfP);
  // The body-frame rotation error δθ is R δθ in W; yaw is its z component.
  const Eigen::Vector3d r_z = x_.q_W_I.normalized().toRotationMatrix().row(2).transpose();
  c.var_yaw = r_z.dot(P_.block<3, 3>(kEkfTheta, kEkfTheta) * r_z);
  output_cov_.push_back(c);
}

void ErrorStateEkf::Finish() {
  if (initialized_ && (trajectory_.empty() || trajectory_.back().t_ns < x_.t_ns)) Output();
}

EstimatorStatistics ErrorStateEkf::Statistics() const {
  EstimatorStatistics out;
  out.update_ms = update_ms_;
  out.update_t_ns = update_t_ns_;
  out.events = events_;
  out.Add("nodes", static_cast<double>(trajectory_.size()));
  out.Add("propagations", static_cast<double>(propagations_));
  out.Add("reinitializations", 0);
  out.Add("leg_updates", static_cast<double>(leg_accepted_));
  out.Add("leg_updates_rejected", static_cast<double>(leg_rejected_));  // gate or numerics
  out.Add("leg_updates_late", static_cast<double>(leg_late_));
  out.Add("leg_gate_recoveries", static_cast<double>(leg_gate_recoveries_));
  out.Add("updates_numerically_rejected", static_cast<double>(rejected_numerical_));
  out.Add("unused_measurements", static_cast<double>(unused_measurements_));
  out.Add("max_clones", static_cast<double>(max_clones_));
  out.Add("imu_samples_rejected", static_cast<double>(imu_rejected_));
  const double per = propagations_ > 0 ? 1e6 / static_cast<double>(propagations_) : 0.0;
  out.Add("timing/propagate_us_mean", propagate_s_ * per);
  out.Add("timing/leg_update_us_per_imu_sample", leg_update_s_ * per);
  for (const auto& u : updaters_) {
    for (const auto& [key, value] : u->Counters())
      out.Add("updaters/" + u->name() + "." + key, value);
  }
  return out;
}

}  // namespace vikd
