#include "vikd/estimation/displacement_plugin.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "vikd/core/chi_square.h"
#include "vikd/core/so3.h"
#include "vikd/factors/displacement_factor.h"

namespace vikd {
namespace {

double YawOf(const Eigen::Quaterniond& q) {
  return so3::Yaw(Eigen::Matrix3d(q.normalized().toRotationMatrix()));
}

Eigen::Vector3d InHeadingFrame(double yaw, const Eigen::Vector3d& v) {
  return so3::Rz(yaw).transpose() * v;
}

}  // namespace

bool DisplacementPluginOptions::IsValid(std::string* why) const {
  if (!(rate_hz > 0)) {
    if (why) *why = "displacement rate_hz must be > 0";
    return false;
  }
  if (!(overlap_inflation >= 0)) {
    if (why) *why = "displacement overlap_inflation must be >= 0";
    return false;
  }
  if (!overlap_inflation_xyz.allFinite() || (overlap_inflation_xyz.array() < 0).any()) {
    if (why) *why = "displacement overlap_inflation_xyz must be finite and >= 0";
    return false;
  }
  if (!(correlation_inflation_factor > 0 && std::isfinite(correlation_inflation_factor))) {
    if (why) *why = "displacement correlation_inflation_factor must be finite and > 0";
    return false;
  }
  if (!(huber_threshold >= 0)) {
    if (why) *why = "displacement huber_threshold must be >= 0";
    return false;
  }
  if (!((axis_weight.array() == 0.0) || (axis_weight.array() == 1.0)).all() ||
      axis_weight.sum() == 0.0) {
    if (why) *why = "displacement axis weights must be 0 or 1, at least one 1";
    return false;
  }
  if (!(gate_probability >= 0 && gate_probability < 1)) {
    if (why) *why = "displacement gate_probability must be in [0, 1)";
    return false;
  }
  if (!(gate_prediction_sigma_m >= 0 && std::isfinite(gate_prediction_sigma_m))) {
    if (why) *why = "displacement gate_prediction_sigma_m must be finite and >= 0";
    return false;
  }
  return oracle.IsValid(why);
}

DisplacementPlugin::DisplacementPlugin(std::unique_ptr<DisplacementNetwork> network,
                                       const DisplacementPluginOptions& options)
    : network_(std::move(network)),
      options_(options),
      buffer_(network_->WindowOptions()),
      oracle_(options.oracle, options.rate_hz) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  inflation_ = OverlapInflation(options_, network_->info(), buffer_.options().window_s);
  if (options_.gate_probability > 0) {
    gate_threshold_ =
        ChiSquareQuantile(options_.gate_probability, static_cast<int>(options_.axis_weight.sum()));
  }
}

Eigen::Vector3d OverlapInflation(const DisplacementPluginOptions& o,
                                 const DisplacementModelInfo& model, double window_s) {
  if ((o.overlap_inflation_xyz.array() > 0).all()) return o.overlap_inflation_xyz;
  if (o.overlap_inflation > 0) return Eigen::Vector3d::Constant(o.overlap_inflation);
  if ((model.error_correlation_s.array() > 0).all()) {
    return (model.error_correlation_s * (o.rate_hz * o.correlation_inflation_factor)).cwiseMax(1.0);
  }
  return Eigen::Vector3d::Constant(std::max(1.0, window_s * o.rate_hz));
}

void DisplacementPlugin::OnImu(const ImuSample& sample) {
  // Orientations are filled in from the estimate when a window is built.
  buffer_.AddSample(sample, Eigen::Quaterniond::Identity());
}

void DisplacementPlugin::OnReset() { have_last_ = false; }

// The start node: the one nearest t_j − window, within 20 ms of it.
Node* DisplacementPlugin::FindStartNode(const Node& node, SmootherContext& context) const {
  const Timestamp t_target = node.t_ns - FromSeconds(buffer_.options().window_s);
  NodeWindow& nodes = context.nodes();
  Node* start = nullptr;
  Timestamp best = std::numeric_limits<Timestamp>::max();
  for (int i = 0; i < nodes.size(); ++i) {
    const Timestamp d = std::llabs(nodes.at(i).t_ns - t_target);
    if (d < best) {
      best = d;
      start = &nodes.at(i);
    }
  }
  if (start == nullptr || start == &node || best > FromSeconds(0.02)) return nullptr;
  return start;
}

// The network input aligned with the current estimate, and the network's output.
bool DisplacementPlugin::Measure(const Node& start, Timestamp t_j, SmootherContext& context,
                                 DisplacementMeasurement* m) {
  const Timestamp t_from = start.t_ns - FromSeconds(0.01);
  const std::vector<Timestamp> times = buffer_.SampleTimesFrom(t_from);
  std::vector<Eigen::Quaterniond> q(times.size(), Eigen::Quaterniond::Identity());
  context.OrientationsAt(times, &q);
  buffer_.SetOrientationsFrom(t_from, q);
  const NavState s_i = start.State();
  ImuWindow w;
  std::string why;
  // The model's window is [t_j − window, t_j]; the start node sits at (nearly) its beginning.
  if (!buffer_.BuildWindow(t_j, s_i.b_g, s_i.b_a, &w, &why)) {
    ++skipped_window_;
    return false;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const bool ok = network_->Infer(w, m, &why);
  inference_ms_total_ +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!ok) ++skipped_inference_;
  return ok;
}

void FillDisplacementTruth(const GroundTruthPoseFn& ground_truth, DisplacementRecord* r) {
  if (!ground_truth) return;
  Eigen::Vector3d p_i, p_j;
  Eigen::Quaterniond q_i, q_j;
  if (!ground_truth(r->t_start_ns, &p_i, &q_i) || !ground_truth(r->t_end_ns, &p_j, &q_j)) {
    return;
  }
  r->has_truth = true;
  r->yaw_true = YawOf(q_i);
  r->d_true = InHeadingFrame(r->yaw_true, p_j - p_i);
  const double dt = DeltaSeconds(r->t_start_ns, r->t_end_ns);
  r->yaw_rate_true = std::remainder(YawOf(q_j) - r->yaw_true, 2 * M_PI) / std::max(dt, 1e-9);
}

// The window's own prediction of the displacement (node is then the IMU prediction).
Eigen::Vector3d DisplacementPlugin::Predicted(const Node& start, const Node& node,
                                              double measured_yaw) const {
  const Eigen::Vector3d e(node.pose[0] - start.pose[0], node.pose[1] - start.pose[1],
                          node.pose[2] - start.pose[2]);
  double yaw = measured_yaw;  // kept when the live heading is undefined (pitch guard)
  if (!options_.fixed_heading) HeadingOfQuaternion(start.pose + 3, &yaw);
  return InHeadingFrame(yaw, e);
}

// The chi-square test of the measurement against the window's prediction.
void DisplacementPlugin::Gate(const Eigen::Vector3d& predicted, DisplacementRecord* r) const {
  r->predicted = predicted;
  const double s2 = options_.gate_prediction_sigma_m * options_.gate_prediction_sigma_m;
  r->chi2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double err = r->predicted[k] - r->d[k];
    r->chi2 += options_.axis_weight[k] * err * err / (r->sigma[k] * r->sigma[k] + s2);
  }
  r->accepted = r->chi2 <= gate_threshold_;
}

void DisplacementPlugin::OnNodeAdded(Node& node, SmootherContext& context) {
  const Timestamp t_j = node.t_ns;
  const Timestamp period = FromSeconds(1.0 / options_.rate_hz);
  if (have_last_ && t_j - last_factor_t_ < period - period / 10) return;
  Node* start = FindStartNode(node, context);
  if (start == nullptr) {
    ++skipped_no_start_node_;
    return;
  }
  DisplacementMeasurement m;
  if (!Measure(*start, t_j, context, &m)) return;
  const Eigen::Vector3d predicted = Predicted(*start, node, m.yaw);
  // A mixture model's hypotheses (e.g. walking forwards or backwards) are told apart by the
  // window's prediction, which the legs make unambiguous (docs/learning.md §3 "Modes").
  if (UseModeSupportedBy(&m, predicted, options_.gate_prediction_sigma_m)) ++modes_overridden_;
  DisplacementRecord r;
  r.t_start_ns = start->t_ns;
  r.t_end_ns = t_j;
  r.d_network = m.d;
  r.yaw = m.yaw;
  FillDisplacementTruth(ground_truth_, &r);
  if (options_.oracle.enabled) {
    if (!r.has_truth) {
      ++skipped_no_truth_;
      return;
    }
    oracle_.Apply(r.d_true, &m);
  }
  r.d = m.d;
  r.sigma = m.Sigma();
  Gate(predicted, &r);
  records_.push_back(r);
  // Consecutive measurements keep their spacing whether or not the gate lets them in.
  last_factor_t_ = t_j;
  have_last_ = true;
  if (!r.accepted) {
    ++gated_;
    return;
  }
  m.log_sigma.array() += 0.5 * inflation_.array().log();
  DisplacementResidualModel model;
  model.fixed_heading = options_.fixed_heading;
  model.fixed_yaw = m.yaw;
  model.axis_weight = options_.axis_weight;
  ceres::LossFunction* loss =
      options_.huber_threshold > 0 ? new ceres::HuberLoss(options_.huber_threshold) : nullptr;
  context.problem().AddFactor(std::make_unique<DisplacementFactor>(m, model), loss,
                              {start->pose, node.pose}, "displacement");
  ++added_;
}

std::vector<std::pair<std::string, double>> DisplacementPlugin::Counters() const {
  const int64_t inferred = added_ + gated_ + skipped_inference_;
  return {{"factors_added", static_cast<double>(added_)},
          {"gated", static_cast<double>(gated_)},
          {"skipped_no_start_node", static_cast<double>(skipped_no_start_node_)},
          {"skipped_imu_window", static_cast<double>(skipped_window_)},
          {"skipped_inference", static_cast<double>(skipped_inference_)},
          {"skipped_no_truth", static_cast<double>(skipped_no_truth_)},
          {"modes_overridden", static_cast<double>(modes_overridden_)},
          {"inference_ms_mean", inferred > 0 ? inference_ms_total_ / inferred : 0.0},
          {"inflation_x", inflation_.x()},
          {"inflation_y", inflation_.y()},
          {"inflation_z", inflation_.z()}};
}

}  // namespace vikd
