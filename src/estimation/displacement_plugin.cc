#include "vikd/estimation/displacement_plugin.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "vikd/factors/displacement_factor.h"

namespace vikd {

bool DisplacementPluginOptions::IsValid(std::string* why) const {
  if (!(rate_hz > 0)) {
    if (why) *why = "displacement rate_hz must be > 0";
    return false;
  }
  if (!(overlap_inflation >= 0)) {
    if (why) *why = "displacement overlap_inflation must be >= 0";
    return false;
  }
  if (!(huber_threshold >= 0)) {
    if (why) *why = "displacement huber_threshold must be >= 0";
    return false;
  }
  return true;
}

DisplacementPlugin::DisplacementPlugin(std::unique_ptr<DisplacementNetwork> network,
                                       const DisplacementPluginOptions& options)
    : network_(std::move(network)), options_(options), buffer_(network_->WindowOptions()) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
}

void DisplacementPlugin::OnImu(const ImuSample& sample) {
  // Orientations are filled in from the estimate when a window is built.
  buffer_.AddSample(sample, Eigen::Quaterniond::Identity());
}

void DisplacementPlugin::OnReset() { have_last_ = false; }

void DisplacementPlugin::OnNodeAdded(Node& node, SmootherContext& context) {
  const Timestamp t_j = node.t_ns;
  const Timestamp period = FromSeconds(1.0 / options_.rate_hz);
  if (have_last_ && t_j - last_factor_t_ < period - period / 10) return;
  const Timestamp window = FromSeconds(buffer_.options().window_s);
  // The start node: the one nearest t_j − window, within a quarter of a node period of it.
  NodeWindow& nodes = context.nodes();
  Node* start = nullptr;
  Timestamp best = std::numeric_limits<Timestamp>::max();
  for (int i = 0; i < nodes.size(); ++i) {
    const Timestamp d = std::llabs(nodes.at(i).t_ns - (t_j - window));
    if (d < best) {
      best = d;
      start = &nodes.at(i);
    }
  }
  if (start == nullptr || start == &node || best > FromSeconds(0.02)) {
    ++skipped_no_start_node_;
    return;
  }
  const Timestamp t_i = start->t_ns;
  buffer_.UpdateOrientations(t_i - FromSeconds(0.01), [&](Timestamp t) {
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    context.OrientationAt(t, &q);
    return q;
  });
  const NavState s_i = start->State();
  ImuWindow w;
  std::string why;
  // The model's window is [t_j − window, t_j]; the start node sits at (nearly) its beginning.
  if (!buffer_.BuildWindow(t_j, s_i.b_g, s_i.b_a, &w, &why)) {
    ++skipped_window_;
    return;
  }
  DisplacementMeasurement m;
  const auto t0 = std::chrono::steady_clock::now();
  const bool ok = network_->Infer(w, &m, &why);
  inference_ms_total_ +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!ok) {
    ++skipped_inference_;
    return;
  }
  const double overlap = options_.overlap_inflation > 0
                             ? options_.overlap_inflation
                             : std::max(1.0, buffer_.options().window_s * options_.rate_hz);
  m.log_sigma.array() += 0.5 * std::log(overlap);
  ceres::LossFunction* loss =
      options_.huber_threshold > 0 ? new ceres::HuberLoss(options_.huber_threshold) : nullptr;
  context.problem().AddFactor(std::make_unique<DisplacementFactor>(m), loss,
                              {start->pose, node.pose}, "displacement");
  last_factor_t_ = t_j;
  have_last_ = true;
  ++added_;
}

std::string DisplacementPlugin::Summary() const {
  std::ostringstream os;
  os << "displacement factors " << added_ << ", skipped (no start node) " << skipped_no_start_node_
     << ", skipped (IMU window) " << skipped_window_ << ", skipped (inference) "
     << skipped_inference_ << ", mean inference "
     << (added_ + skipped_inference_ > 0 ? inference_ms_total_ / (added_ + skipped_inference_) : 0)
     << " ms";
  return os.str();
}

}  // namespace vikd
