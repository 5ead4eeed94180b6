#include "vikd/filter/ekf_displacement.h"

#include <glog/logging.h>

#include <chrono>
#include <cmath>
#include <utility>

#include "vikd/filter/ekf_models.h"

namespace vikd {
namespace {

// A clone counts as the window's start when it is this close to t_j − window.
constexpr Timestamp kCloneToleranceNs = 20000000;

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

bool EkfDisplacementOptions::IsValid(std::string* why) const {
  if (!(rate_hz > 0 && std::isfinite(rate_hz))) {
    if (why) *why = "filter displacement rate_hz must be finite and > 0";
    return false;
  }
  if (!inflation.allFinite() || (inflation.array() <= 0).any()) {
    if (why) *why = "filter displacement inflation must be finite and > 0 on every axis";
    return false;
  }
  if (!(mode_prediction_sigma_m >= 0 && std::isfinite(mode_prediction_sigma_m))) {
    if (why) *why = "filter displacement mode_prediction_sigma_m must be finite and >= 0";
    return false;
  }
  return oracle.IsValid(why);
}

EkfDisplacementUpdater::EkfDisplacementUpdater(std::unique_ptr<DisplacementNetwork> network,
                                               const EkfDisplacementOptions& options)
    : network_(std::move(network)),
      options_(options),
      buffer_(network_->WindowOptions()),
      oracle_(options.oracle, options.rate_hz) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  period_ns_ = FromSeconds(1.0 / options_.rate_hz);
}

void EkfDisplacementUpdater::OnImu(const ImuSample& sample, ErrorStateEkf& filter) {
  // The orientation stored with each sample is the filter's at that sample, as it ran.
  buffer_.AddSample(sample, filter.state().q_W_I);
  const Timestamp t_j = filter.state().t_ns;
  if (!started_) {
    next_tick_ns_ = t_j;
    started_ = true;
  }
  if (t_j < next_tick_ns_) return;
  next_tick_ns_ += period_ns_ * ((t_j - next_tick_ns_) / period_ns_ + 1);

  const Timestamp window_ns = buffer_.window_ns();
  const int clone = filter.FindClone(t_j - window_ns, kCloneToleranceNs);
  if (clone < 0) {
    ++no_clone_;  // the first window after the start, or after a gap
  } else {
    DisplacementMeasurement m;
    if (Measure(filter, t_j, &m)) UpdateFromClone(clone, std::move(m), filter);
  }
  filter.AddClone();
  filter.RetireClonesBefore(t_j + period_ns_ - window_ns - period_ns_ / 2);
}

bool EkfDisplacementUpdater::Measure(const ErrorStateEkf& filter, Timestamp t_j,
                                     DisplacementMeasurement* m) {
  ImuWindow w;
  if (!buffer_.BuildWindow(t_j, filter.state().b_g, filter.state().b_a, &w)) {
    ++skipped_window_;
    return false;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const bool ok = network_->Infer(w, m);
  inference_s_ += SecondsSince(t0);
  if (!ok) ++skipped_inference_;
  return ok;
}

void EkfDisplacementUpdater::UpdateFromClone(int k, DisplacementMeasurement m,
                                             ErrorStateEkf& filter) {
  const auto t0 = std::chrono::steady_clock::now();
  const EkfClone& c = filter.clones()[k];
  Eigen::Vector3d h;
  Eigen::Matrix<double, 3, 6> H_clone;
  Eigen::Matrix3d H_pj;
  if (!PredictCloneDisplacement(c.q_W_I, c.p_W_I, filter.state().p_W_I, &h, &H_clone, &H_pj)) {
    ++heading_undefined_;
    return;
  }
  // A mixture model: the hypothesis the filter's prediction supports.
  if (UseModeSupportedBy(&m, h, options_.mode_prediction_sigma_m)) ++modes_overridden_;
  DisplacementRecord r;
  r.t_start_ns = c.t_ns;
  r.t_end_ns = filter.state().t_ns;
  r.d_network = m.d;
  FillDisplacementTruth(ground_truth_, &r);
  if (oracle_.enabled()) {
    if (!r.has_truth) {
      ++skipped_no_truth_;
      return;
    }
    oracle_.Apply(r.d_true, &m);
  }
  r.d = m.d;
  r.sigma = m.Sigma();
  r.predicted = h;
  r.yaw = m.yaw;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, filter.dim());
  H.block<3, 6>(0, filter.CloneOffset(k)) = H_clone;
  H.block<3, 3>(0, kEkfP) = H_pj;
  const Eigen::Matrix3d R_n = r.sigma.cwiseAbs2().cwiseProduct(options_.inflation).asDiagonal();
  r.accepted = filter.Update(m.d - h, H, R_n, &r.chi2);
  ++(r.accepted ? accepted_ : rejected_);
  records_.push_back(r);
  update_s_ += SecondsSince(t0);
}

std::vector<std::pair<std::string, double>> EkfDisplacementUpdater::Counters() const {
  const int64_t inferred = accepted_ + rejected_ + heading_undefined_ + skipped_inference_;
  const int64_t updates = accepted_ + rejected_ + heading_undefined_;
  return {{"updates", static_cast<double>(accepted_)},
          {"updates_rejected", static_cast<double>(rejected_)},  // gate or numerics
          {"no_clone", static_cast<double>(no_clone_)},
          {"skipped_imu_window", static_cast<double>(skipped_window_)},
          {"skipped_inference", static_cast<double>(skipped_inference_)},
          {"heading_undefined", static_cast<double>(heading_undefined_)},
          {"skipped_no_truth", static_cast<double>(skipped_no_truth_)},
          {"modes_overridden", static_cast<double>(modes_overridden_)},
          {"inference_ms_mean", inferred > 0 ? 1e3 * inference_s_ / inferred : 0.0},
          {"update_ms_mean", updates > 0 ? 1e3 * update_s_ / updates : 0.0},
          {"inflation_x", options_.inflation.x()},
          {"inflation_y", options_.inflation.y()},
          {"inflation_z", options_.inflation.z()}};
}

}  // namespace vikd
