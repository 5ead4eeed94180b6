#include "vikd/filter/error_state_ekf.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>

#include "vikd/core/chi_square.h"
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
  if (!(gate_probability > 0 && gate_probability < 1)) {
    return Fail(why, "gate_probability must be in (0, 1)");
  }
  if (!(output_rate_hz > 0)) return Fail(why, "output_rate_hz must be > 0");
  return true;
}

ErrorStateEkf::ErrorStateEkf(const EkfOptions& options, const ImuNoiseParams& imu_params)
    : options_(options), imu_params_(imu_params) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  CHECK(imu_params_.IsValid(&why)) << why;
  output_period_ns_ = FromSeconds(1.0 / options_.output_rate_hz);
}

void ErrorStateEkf::InitializeFromState(const NavState& state) {
  Start(state, Eigen::Vector3d::Constant(options_.init.gyro_bias_sigma));
}

void ErrorStateEkf::Start(const NavState& state, const Eigen::Vector3d& gyro_bias_sigma) {
  CHECK(!initialized_) << "InitializeFromState on a running filter";
  const InitOptions& io = options_.init;
  x_ = state;
  P_.setZero();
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
  initialized_ = true;
  next_output_t_ = state.t_ns;
  // Keep only the sample at (or just before) the start: the left end of the next step.
  while (imu_.size() > 1) imu_.pop_front();
}

void ErrorStateEkf::AddImu(const ImuSample& sample) {
  CHECK(imu_.empty() || sample.t_ns > imu_.back().t_ns) << "IMU samples must increase in time";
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
  ApplyLegUpdates(sample.t_ns);
  if (x_.t_ns >= next_output_t_) {
    trajectory_.push_back(x_);
    next_output_t_ += output_period_ns_ * ((x_.t_ns - next_output_t_) / output_period_ns_ + 1);
  }
  if (high_rate_callback_) high_rate_callback_(x_);
  update_ms_.push_back(
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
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
    EkfMatrix Phi, Q;
    EkfImuStep(w, f, dt, imu_params_, &x_, &Phi, &Q);
    P_ = Phi * P_ * Phi.transpose() + Q;
    P_ = 0.5 * (P_ + P_.transpose()).eval();
    ++propagations_;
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
    Eigen::Matrix<double, 3, kEkfDim> H;
    const Eigen::Vector3d r = m.v_I - PredictImuFrameVelocity(x_, &H);
    const Eigen::Matrix3d R_n = m.cov + floor2 * Eigen::Matrix3d::Identity();
    if (Update(r, H, R_n)) {
      ++leg_accepted_;
    } else {
      ++leg_rejected_;
    }
  }
}

bool ErrorStateEkf::Update(const Eigen::VectorXd& r, const Eigen::MatrixXd& H,
                           const Eigen::MatrixXd& R_n) {
  CHECK_EQ(H.cols(), kEkfDim);
  CHECK_EQ(H.rows(), r.size());
  const Eigen::MatrixXd PHt = P_ * H.transpose();
  const Eigen::MatrixXd S = H * PHt + R_n;
  const Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (S + S.transpose()));
  if (llt.info() != Eigen::Success || !r.allFinite()) {
    ++rejected_numerical_;
    return false;
  }
  const double chi2 = r.dot(llt.solve(r));
  const int dof = static_cast<int>(r.size());
  auto gate = gate_thresholds_.find(dof);
  if (gate == gate_thresholds_.end()) {
    gate = gate_thresholds_.emplace(dof, ChiSquareQuantile(options_.gate_probability, dof)).first;
  }
  if (!(chi2 <= gate->second)) {
    return false;
  }
  const Eigen::MatrixXd K = llt.solve(PHt.transpose()).transpose();
  const EkfVector dx = K * r;
  // Joseph form: stays symmetric positive semi-definite with any gain.
  const EkfMatrix I_KH = EkfMatrix::Identity() - K * H;
  P_ = I_KH * P_ * I_KH.transpose() + K * R_n * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose()).eval();
  DCHECK(Eigen::LLT<EkfMatrix>(P_).info() == Eigen::Success) << "P lost positive definiteness";
  x_ = EkfBoxPlus(x_, dx);
  return true;
}

bool ErrorStateEkf::AddMeasurement(const Measurement& /*measurement*/) {
  ++unused_measurements_;
  return false;
}

void ErrorStateEkf::Finish() {
  if (initialized_ && (trajectory_.empty() || trajectory_.back().t_ns < x_.t_ns)) {
    trajectory_.push_back(x_);
  }
}

EstimatorStatistics ErrorStateEkf::Statistics() const {
  EstimatorStatistics out;
  out.update_ms = update_ms_;
  out.events = events_;
  out.Add("nodes", static_cast<double>(trajectory_.size()));
  out.Add("propagations", static_cast<double>(propagations_));
  out.Add("reinitializations", 0);
  out.Add("leg_updates", static_cast<double>(leg_accepted_));
  out.Add("leg_updates_rejected", static_cast<double>(leg_rejected_));  // gate or numerics
  out.Add("leg_updates_late", static_cast<double>(leg_late_));
  out.Add("updates_numerically_rejected", static_cast<double>(rejected_numerical_));
  out.Add("unused_measurements", static_cast<double>(unused_measurements_));
  return out;
}

}  // namespace vikd
