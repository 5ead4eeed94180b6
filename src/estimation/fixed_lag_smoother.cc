#include "vikd/estimation/fixed_lag_smoother.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include "vikd/core/quantiles.h"
#include "vikd/core/so3.h"
#include "vikd/estimation/stationary_init.h"
#include "vikd/factors/imu_bias_random_walk_factor.h"
#include "vikd/factors/imu_factor.h"
#include "vikd/factors/leg_bias_random_walk_factor.h"
#include "vikd/factors/leg_odometry_factor.h"
#include "vikd/factors/marginalization_prior_factor.h"
#include "vikd/legs/leg_preintegration.h"

namespace vikd {
namespace {

bool Fail(std::string* why, const std::string& msg) {
  if (why != nullptr) *why = msg;
  return false;
}

bool AllFinite(const double* x, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(x[i])) return false;
  }
  return true;
}

}  // namespace

bool SolverOptions::IsValid(std::string* why) const {
  if (max_iterations < 1) return Fail(why, "solver.max_iterations must be >= 1");
  if (!(initial_trust_region_radius > 0)) {
    return Fail(why, "solver.initial_trust_region_radius must be > 0");
  }
  if (!(max_time_s >= 0)) return Fail(why, "solver.max_time_s must be >= 0");
  if (num_threads < 1) return Fail(why, "solver.num_threads must be >= 1");
  if (!ceres::IsSparseLinearAlgebraLibraryTypeAvailable(sparse_library)) {
    return Fail(why, std::string("solver.sparse_library ") +
                         ceres::SparseLinearAlgebraLibraryTypeToString(sparse_library) +
                         " is not available in this Ceres build");
  }
  if (!(function_tolerance >= 0)) return Fail(why, "solver.function_tolerance must be >= 0");
  if (!(incremental_tail_s > 0)) return Fail(why, "solver.incremental_tail_s must be > 0");
  return ToIncremental().IsValid(why);
}

namespace {
MarginalizationOptions IncrementalMarginalization(MarginalizationOptions o) {
  o.cholesky_fast_path = true;
  o.cholesky_without_rank_check = true;
  return o;
}
}  // namespace

IncrementalSolverOptions SolverOptions::ToIncremental() const {
  IncrementalSolverOptions o;
  o.gauss_newton = ToGaussNewton();
  o.relinearize_threshold = relinearize_threshold;
  o.relinearize_threshold_euclidean = relinearize_threshold_euclidean;
  return o;
}

GaussNewtonOptions SolverOptions::ToGaussNewton() const {
  GaussNewtonOptions o;
  o.max_iterations = max_iterations;
  o.min_relative_decrease = min_relative_decrease;
  o.function_tolerance = function_tolerance;
  o.max_time_s = max_time_s;
  o.fill_reducing_ordering = fill_reducing_ordering;
  o.factorization = factorization;
  return o;
}

Eigen::Vector3d InitOptions::LegBiasSigma() const {
  return {leg_bias_sigma, leg_bias_sigma, leg_bias_sigma_z < 0 ? leg_bias_sigma : leg_bias_sigma_z};
}

Eigen::Vector3d SmootherOptions::LegBiasRandomWalk() const {
  return {leg_bias_random_walk, leg_bias_random_walk,
          leg_bias_random_walk_z < 0 ? leg_bias_random_walk : leg_bias_random_walk_z};
}

bool InitOptions::IsValid(std::string* why) const {
  if (!(stationary_window_s > 0)) return Fail(why, "init.stationary_window_s must be > 0");
  for (double s : {position_sigma_m, yaw_sigma_rad, tilt_sigma_rad, velocity_sigma_mps,
                   accel_bias_sigma, gyro_bias_sigma, leg_bias_sigma, leg_scale_sigma}) {
    if (!(s > 0) || !std::isfinite(s)) return Fail(why, "init sigmas must be finite and > 0");
  }
  if (!(leg_bias_sigma_z < 0 || (leg_bias_sigma_z > 0 && std::isfinite(leg_bias_sigma_z)))) {
    return Fail(why, "init.leg_bias_sigma_z must be finite and > 0 (or < 0: leg_bias_sigma)");
  }
  if (!(stationary_gyro_bias_sigma_factor >= 0) ||
      !std::isfinite(stationary_gyro_bias_sigma_factor)) {
    return Fail(why, "init.stationary_gyro_bias_sigma_factor must be finite and >= 0");
  }
  if (!(stationary_gyro_bias_sigma_min > 0) || !std::isfinite(stationary_gyro_bias_sigma_min)) {
    return Fail(why, "init.stationary_gyro_bias_sigma_min must be finite and > 0");
  }
  return true;
}

bool SmootherOptions::IsValid(std::string* why) const {
  if (!(lag_s > 0)) return Fail(why, "lag_s must be > 0");
  if (!(marginalize_batch_s >= 0)) return Fail(why, "marginalize_batch_s must be >= 0");
  if (!(node_rate_hz > 0 && node_rate_hz <= 1000)) {
    return Fail(why, "node_rate_hz must be in (0, 1000]");
  }
  if (lag_s * node_rate_hz < 2) return Fail(why, "lag_s * node_rate_hz must be >= 2 nodes");
  if (batch_max_iterations < 1) return Fail(why, "batch_max_iterations must be >= 1");
  if (!(leg_bias_random_walk > 0)) return Fail(why, "leg_bias_random_walk must be > 0");
  if (!(leg_scale_random_walk > 0 && std::isfinite(leg_scale_random_walk))) {
    return Fail(why, "leg_scale_random_walk must be finite and > 0");
  }
  if (!(leg_bias_random_walk_z < 0 ||
        (leg_bias_random_walk_z > 0 && std::isfinite(leg_bias_random_walk_z)))) {
    return Fail(why,
                "leg_bias_random_walk_z must be finite and > 0 (or < 0: leg_bias_random_walk)");
  }
  if (!(leg_velocity_sigma_floor >= 0)) return Fail(why, "leg_velocity_sigma_floor must be >= 0");
  if (!(leg_huber_threshold >= 0)) return Fail(why, "leg_huber_threshold must be >= 0");
  if (!(max_leg_hold_s > 0)) return Fail(why, "max_leg_hold_s must be > 0");
  if (!(min_leg_coverage >= 0 && min_leg_coverage <= 1)) {
    return Fail(why, "min_leg_coverage must be in [0, 1]");
  }
  if (!(max_speed_mps > 0 && max_accel_bias > 0 && max_gyro_bias > 0)) {
    return Fail(why, "divergence bounds must be > 0");
  }
  return init.IsValid(why) && solver.IsValid(why) && marginalization.IsValid(why) &&
         window.IsValid(why);
}

FixedLagSmoother::FixedLagSmoother(const SmootherOptions& options, const ImuNoiseParams& imu_params)
    : options_(options),
      imu_params_(imu_params),
      problem_(std::make_unique<WindowProblem>(options.window)),
      marginalizer_(options.marginalization),
      incremental_marginalizer_(IncrementalMarginalization(options.marginalization)),
      gauss_newton_(options.solver.ToGaussNewton()),
      incremental_(options.solver.ToIncremental()),
      propagator_(imu_params) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  CHECK(imu_params_.IsValid(&why)) << why;
  node_period_ns_ = FromSeconds(1.0 / options_.node_rate_hz);
}

FixedLagSmoother::~FixedLagSmoother() = default;

void FixedLagSmoother::AddPlugin(std::unique_ptr<FactorPlugin> plugin) {
  plugins_.push_back(std::move(plugin));
}

void FixedLagSmoother::AddNodeBlocks(Node& node) {
  node.has_leg_bias = options_.use_leg_odometry;
  node.has_leg_scale = options_.use_leg_odometry && options_.estimate_leg_scale;
  for (const NodeBlock& b : node.Blocks()) problem_->AddBlock(b.data, b.spec);
}

void FixedLagSmoother::AddFirstNodePrior(Node& node, const Eigen::Vector3d& gyro_bias_sigma) {
  const InitOptions& io = options_.init;
  std::vector<PriorBlock> blocks;
  std::vector<double*> ptrs;
  int n = 0;
  for (const NodeBlock& b : node.Blocks()) {
    blocks.push_back({b.spec, Eigen::Map<const Eigen::VectorXd>(b.data, b.spec.ambient_size)});
    ptrs.push_back(b.data);
    n += b.spec.tangent_size;
  }
  Eigen::MatrixXd J0 = Eigen::MatrixXd::Zero(n, n);
  J0.block<3, 3>(0, 0) = Eigen::Matrix3d::Identity() / io.position_sigma_m;
  // The rotation tangent is in the body frame; the sigmas are for world tilt and yaw:
  // Σ_body = Rᵀ Σ_world R, so Σ_body^-½ = Rᵀ Σ_world^-½ R.
  const Eigen::Matrix3d R = node.State().q_W_I.toRotationMatrix();
  const Eigen::Vector3d w_info(1.0 / io.tilt_sigma_rad, 1.0 / io.tilt_sigma_rad,
                               1.0 / io.yaw_sigma_rad);
  J0.block<3, 3>(3, 3) = R.transpose() * w_info.asDiagonal() * R;
  J0.block<3, 3>(6, 6) = Eigen::Matrix3d::Identity() / io.velocity_sigma_mps;
  J0.block<3, 3>(9, 9) = Eigen::Matrix3d::Identity() / io.accel_bias_sigma;
  J0.block<3, 3>(12, 12) = gyro_bias_sigma.cwiseInverse().asDiagonal();
  if (node.has_leg_bias) J0.block<3, 3>(15, 15) = io.LegBiasSigma().cwiseInverse().asDiagonal();
  if (node.has_leg_scale) J0(18, 18) = 1.0 / io.leg_scale_sigma;
  problem_->AddFactor(
      std::make_unique<MarginalizationPriorFactor>(std::move(blocks), J0, Eigen::VectorXd::Zero(n)),
      nullptr, ptrs, "init_prior");
}

void FixedLagSmoother::InitializeFromState(const NavState& state) {
  StartAt(state, Eigen::Vector3d::Constant(options_.init.gyro_bias_sigma));
}

void FixedLagSmoother::StartAt(const NavState& state, const Eigen::Vector3d& gyro_bias_sigma) {
  CHECK(nodes_.empty()) << "InitializeFromState on a running smoother";
  Node& node = nodes_.Add(state.t_ns);
  node.SetState(state);
  AddNodeBlocks(node);
  AddFirstNodePrior(node, gyro_bias_sigma);
  initialized_ = true;
  last_good_ = node.State();
  next_node_t_ = state.t_ns + node_period_ns_;
  propagator_.Reset(last_good_);
  ++stats_.nodes;
}

void FixedLagSmoother::TryStationaryInit(const ImuSample& sample) {
  if (options_.init.mode != InitOptions::Mode::kStationary) return;
  StationaryStart start;
  if (!TryStationaryStart(imu_, options_.init, &start)) return;
  if (!start.warning.empty()) {
    stats_.events.push_back(start.warning);
    LOG(WARNING) << start.warning;
  }
  CHECK_EQ(start.state.t_ns, sample.t_ns);
  StartAt(start.state, start.gyro_bias_sigma);
}

void FixedLagSmoother::AddImu(const ImuSample& sample) {
  if (!ImuSampleUsable(sample, !imu_.empty(), imu_.empty() ? 0 : imu_.back().t_ns)) {
    ++stats_.imu_samples_rejected;
    return;
  }
  imu_.push_back(sample);
  for (auto& p : plugins_) p->OnImu(sample);
  if (!initialized_) {
    TryStationaryInit(sample);
    return;
  }
  if (options_.external_node_trigger) {
    std::sort(requested_nodes_.begin(), requested_nodes_.end());
    while (!requested_nodes_.empty() && requested_nodes_.front() <= sample.t_ns) {
      const Timestamp t = requested_nodes_.front();
      requested_nodes_.erase(requested_nodes_.begin());
      if (t > nodes_.back().t_ns) {
        CreateNode(t);
        Update();
      }
    }
  } else {
    while (sample.t_ns >= next_node_t_) {
      CreateNode(next_node_t_);
      next_node_t_ += node_period_ns_;
      Update();
    }
  }
  if (options_.high_rate_output && sample.t_ns > propagator_.t_ns()) {
    propagator_.Propagate(sample);
    if (high_rate_callback_) high_rate_callback_(propagator_.state());
  }
  TrimBuffers();
}

bool FixedLagSmoother::AddMeasurement(const Measurement& measurement) {
  bool consumed = false;
  for (auto& p : plugins_) consumed = p->OnMeasurement(measurement, *this) || consumed;
  if (!consumed) ++stats_.unused_measurements;
  return consumed;
}

void FixedLagSmoother::AddLegVelocity(const LegVelocityMeasurement& measurement) {
  if (!options_.use_leg_odometry) return;
  if (!legs_.empty() && measurement.t_ns <= legs_.back().t_ns) return;  // duplicates ignored
  if (!measurement.v_I.allFinite() || !measurement.cov.allFinite()) return;
  legs_.push_back(measurement);
}

void FixedLagSmoother::RequestNode(Timestamp t_ns) { requested_nodes_.push_back(t_ns); }

void FixedLagSmoother::CreateNode(Timestamp t_ns) {
  Node& prev = nodes_.back();
  const NavState s_prev = prev.State();
  // The preintegrator needs samples bracketing [prev.t, t].
  std::vector<ImuSample> span;
  for (const ImuSample& s : imu_) {
    if (s.t_ns < prev.t_ns && !span.empty()) span.clear();
    span.push_back(s);
    if (s.t_ns >= t_ns) break;
  }
  auto pre = std::make_shared<ImuPreintegrator>(imu_params_, s_prev.b_a, s_prev.b_g);
  pre->Integrate(span, prev.t_ns, t_ns);
  Node& node = nodes_.Add(t_ns);
  NavState predicted = pre->Predict(s_prev);
  predicted.b_v = s_prev.b_v;
  predicted.s_v = s_prev.s_v;
  NavState guess;
  if (initial_guess_ && initial_guess_(t_ns, &guess)) {
    guess.t_ns = t_ns;
    predicted = guess;
  }
  node.SetState(predicted);
  AddNodeBlocks(node);
  Node& from = nodes_.at(nodes_.size() - 2);
  problem_->AddFactor(std::make_unique<ImuFactor>(pre), nullptr,
                      {from.pose, from.velocity, from.imu_bias, node.pose, node.velocity}, "imu");
  problem_->AddFactor(std::make_unique<ImuBiasRandomWalkFactor>(imu_params_, pre->delta_t()),
                      nullptr, {from.imu_bias, node.imu_bias}, "imu_bias");
  imu_links_.push_back({&from, pre});
  ++stats_.imu_factors;
  if (options_.use_leg_odometry) AddLegFactors(from, node);
  ++stats_.nodes;
  for (auto& p : plugins_) p->OnNodeAdded(node, *this);
}

// Point measurements (kJointVelocity) sample a continuous velocity: over [start, end] inside
// [t_k, t_{k+1}] the mean of the straight line between measurement k and the next, i.e. the
// trapezoid rule when the segment spans the whole sample interval. Zero-order hold of v_k leaves
// an error of Δt/2 times each velocity change, which adds up at every touchdown and liftoff
// (docs/estimation.md "Leg velocity integration"). Interval measurements (kKinematicDifference)
// are already means, and without a next measurement within max_leg_hold_s v_k is held.
Eigen::Vector3d FixedLagSmoother::SegmentVelocity(size_t k, Timestamp start, Timestamp end) const {
  const LegVelocityMeasurement& m = legs_[k];
  if (options_.leg_velocity_integration != LegVelocityIntegration::kLinear || m.dt_s != 0.0 ||
      k + 1 >= legs_.size()) {
    return m.v_I;
  }
  const LegVelocityMeasurement& next = legs_[k + 1];
  const double span = DeltaSeconds(m.t_ns, next.t_ns);
  if (!(span > 0.0) || span > options_.max_leg_hold_s || next.dt_s != 0.0) return m.v_I;
  const double mid = 0.5 * (DeltaSeconds(m.t_ns, start) + DeltaSeconds(m.t_ns, end));
  return m.v_I + (next.v_I - m.v_I) * (mid / span);
}

void FixedLagSmoother::AddLegFactors(Node& from, Node& to) {
  const double dt_total = DeltaSeconds(from.t_ns, to.t_ns);
  problem_->AddFactor(
      std::make_unique<LegBiasRandomWalkFactor>(options_.LegBiasRandomWalk(), dt_total), nullptr,
      {from.leg_bias, to.leg_bias}, "leg_bias");
  if (from.has_leg_scale) {
    problem_->AddFactor(
        std::make_unique<LegScaleRandomWalkFactor>(options_.leg_scale_random_walk, dt_total),
        nullptr, {from.leg_scale, to.leg_scale}, "leg_scale");
  }
  const NavState s_from = from.State();
  LegOdometryPreintegration pre(s_from.b_v, imu_params_.gyroscope_noise_density);
  const Timestamp max_hold = FromSeconds(options_.max_leg_hold_s);
  // Segments of [from, to] over which one leg velocity is held.
  struct Segment {
    size_t k;  // legs_[k]
    Timestamp start, end;
  };
  std::vector<Segment> segments;
  for (size_t k = 0; k < legs_.size(); ++k) {
    const LegVelocityMeasurement& m = legs_[k];
    if (m.t_ns >= to.t_ns) break;
    const Timestamp next = k + 1 < legs_.size() ? legs_[k + 1].t_ns : m.t_ns + max_hold;
    const Timestamp seg_start = std::max(m.t_ns, from.t_ns);
    const Timestamp seg_end = std::min({next, m.t_ns + max_hold, to.t_ns});
    if (seg_end > seg_start) segments.push_back({k, seg_start, seg_end});
  }
  // The floor models errors that are correlated over an interval (foot compliance, timing), so
  // it must not average out over the samples: per sample it is scaled by √n, which makes its
  // contribution to the displacement covariance floor² · T² (T the covered time).
  const double n_seg = static_cast<double>(std::max<size_t>(segments.size(), 1));
  const Eigen::Matrix3d floor_cov =
      n_seg * std::pow(options_.leg_velocity_sigma_floor, 2) * Eigen::Matrix3d::Identity();
  double covered = 0.0;
  auto imu_it = imu_.begin();
  for (const Segment& seg : segments) {
    while (std::next(imu_it) != imu_.end() && std::next(imu_it)->t_ns <= seg.start) ++imu_it;
    const Eigen::Vector3d omega = imu_it->gyro - s_from.b_g;
    const double dt = DeltaSeconds(seg.start, seg.end);
    const Eigen::Vector3d v = SegmentVelocity(seg.k, seg.start, seg.end);
    pre.Add(v, legs_[seg.k].cov + floor_cov, omega, dt);
    covered += dt;
  }
  if (pre.num_samples() == 0 || covered < options_.min_leg_coverage * dt_total) {
    ++stats_.leg_intervals_without_legs;
    return;
  }
  ceres::LossFunction* loss = options_.leg_huber_threshold > 0
                                  ? new ceres::HuberLoss(options_.leg_huber_threshold)
                                  : nullptr;
  if (from.has_leg_scale) {
    problem_->AddFactor(std::make_unique<LegOdometryScaleFactor>(pre), loss,
                        {from.pose, to.pose, from.leg_bias, from.leg_scale}, "leg_odometry");
  } else {
    problem_->AddFactor(std::make_unique<LegOdometryFactor>(pre), loss,
                        {from.pose, to.pose, from.leg_bias}, "leg_odometry");
  }
  ++stats_.leg_factors;
}

bool FixedLagSmoother::Diverged(std::string* why) const {
  for (int i = 0; i < nodes_.size(); ++i) {
    const Node& n = nodes_.at(i);
    for (const NodeBlock& b : n.Blocks()) {
      if (!AllFinite(b.data, b.spec.ambient_size)) return !Fail(why, "non-finite state");
    }
    const NavState s = n.State();
    if (s.v_W_I.norm() > options_.max_speed_mps) {
      return !Fail(why, "speed " + std::to_string(s.v_W_I.norm()) + " m/s out of bounds");
    }
    if (s.b_a.norm() > options_.max_accel_bias) {
      return !Fail(why, "accelerometer bias " + std::to_string(s.b_a.norm()) + " out of bounds");
    }
    if (s.b_g.norm() > options_.max_gyro_bias) {
      return !Fail(why, "gyroscope bias " + std::to_string(s.b_g.norm()) + " out of bounds");
    }
  }
  return false;
}

void FixedLagSmoother::Update() {
  if (options_.batch) {
    last_good_ = nodes_.back().State();
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  bool solved = false;
  if (options_.solver.backend == SolverBackend::kGaussNewton) {
    solved = SolveWithGaussNewton(&why);
    if (!solved) {
      ++stats_.gauss_newton_fallbacks;
      const std::string msg = "Gauss-Newton solve failed (" + why + "); solving with Ceres";
      stats_.events.push_back(msg);
      LOG(WARNING) << msg;
    }
  }
  if (!solved) {
    incremental_.Invalidate("Ceres fallback");  // Ceres moves every block
    solved = SolveWithCeres(&why);
  }
  const auto t_solved = std::chrono::steady_clock::now();
  stats_.solve_ms.push_back(std::chrono::duration<double, std::milli>(t_solved - t0).count());
  ++stats_.updates;
  bool bad = false;
  if (!solved) {
    ++stats_.failed_solves;
    why = "solver failure: " + why;
    bad = true;
  } else {
    bad = Diverged(&why);
  }
  if (bad) {
    Reset(last_good_, why);
  } else {
    last_good_ = nodes_.back().State();
    online_trajectory_.push_back(last_good_);
    RepropagateImu();
    const auto t_marg = std::chrono::steady_clock::now();
    MarginalizeOld();
    stats_.marginalize_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_marg)
            .count());
  }
  // Restart the high-rate propagation from the new estimate with the samples after it.
  // The last sample at or before the node is the left end for interpolating at the node time.
  propagator_.Reset(nodes_.back().State());
  const ImuSample* left = nullptr;
  for (const ImuSample& s : imu_) {
    if (s.t_ns <= nodes_.back().t_ns) {
      left = &s;
      continue;
    }
    if (left != nullptr) {
      propagator_.Propagate(*left);
      left = nullptr;
    }
    propagator_.Propagate(s);
  }
  stats_.update_ms.push_back(
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  stats_.update_t_ns.push_back(nodes_.back().t_ns);
}

bool FixedLagSmoother::SolveWithGaussNewton(std::string* why) {
  GaussNewtonSummary summary;
  bool ok = false;
  // Blocks outside the nodes (landmarks) have factors that reach back to any node, so nothing
  // could stay frozen: those windows take the full re-solve.
  std::vector<std::vector<double*>>& groups = node_groups_;
  int freezable = 0;
  const bool incremental =
      options_.solver.incremental && NodeGroups(&groups, &freezable) == problem_->NumBlocks();
  if (incremental) {
    IncrementalSummary inc;
    ok = SolveIncremental(groups, freezable, &inc);
    summary = inc.gauss_newton;
  } else {
    incremental_.Invalidate("full re-solve");
    ok = gauss_newton_.Solve(*problem_, NodeBlockOrder(), &summary);
    stats_.gn_analyses = gauss_newton_.analyses();
  }
  stats_.gn_layout_s += summary.layout_s;
  stats_.gn_linearize_s += summary.linearize_s;
  stats_.gn_analyze_s += summary.analyze_s;
  stats_.gn_factorize_s += summary.factorize_s;
  stats_.gn_step_s += summary.step_s;
  stats_.gn_iterations += summary.iterations;
  stats_.gn_rejected_steps += summary.iterations - summary.accepted_steps;
  if (!ok) *why = summary.message;
  return ok;
}

// The blocks of each node that are in the window, oldest first, and how many nodes are older
// than the incremental tail; returns the number of blocks grouped. Runs every update, so it
// reuses the groups' storage.
int FixedLagSmoother::NodeGroups(std::vector<std::vector<double*>>* groups, int* freezable) const {
  groups->resize(static_cast<size_t>(nodes_.size()));
  *freezable = 0;
  int grouped = 0;
  const Timestamp tail_ns = FromSeconds(options_.solver.incremental_tail_s);
  for (int i = 0; i < nodes_.size(); ++i) {
    const Node& n = nodes_.at(i);
    std::vector<double*>& g = (*groups)[static_cast<size_t>(i)];
    g.clear();
    double* data[Node::kMaxBlocks];
    const int count = n.BlockData(data);
    for (int k = 0; k < count; ++k) {
      if (problem_->HasBlock(data[k])) g.push_back(data[k]);
    }
    grouped += static_cast<int>(g.size());
    if (n.t_ns < nodes_.back().t_ns - tail_ns) *freezable = i + 1;
  }
  return grouped;
}

bool FixedLagSmoother::SolveIncremental(const std::vector<std::vector<double*>>& groups,
                                        int freezable, IncrementalSummary* summary) {
  // Node policy: the nodes older than the tail may be frozen (NodeGroups).
  const bool ok = incremental_.Solve(*problem_, groups, freezable, summary);
  stats_.incremental_rebuilds = incremental_.rebuilds();
  stats_.gn_analyses = incremental_.analyses();
  stats_.incremental_freeze_s += summary->freeze_s;
  stats_.incremental_frozen_nodes += summary->frozen_nodes;
  // Rebuilds are routine (a frozen node moved past the threshold), so they are counted in the
  // timing statistics and logged at verbosity 1, not reported as events.
  if (summary->rebuilt) {
    VLOG(1) << "incremental solve: cache rebuilt at t = " << ToSeconds(nodes_.back().t_ns) << " s ("
            << summary->rebuild_reason << ")";
  }
  return ok;
}

bool FixedLagSmoother::SolveWithCeres(std::string* why) {
  ceres::Solver::Options so;
  so.linear_solver_type = options_.solver.linear_solver;
  so.trust_region_strategy_type = options_.solver.trust_region;
  so.max_num_iterations = options_.solver.max_iterations;
  so.initial_trust_region_radius = options_.solver.initial_trust_region_radius;
  so.num_threads = options_.solver.num_threads;
  if (options_.solver.max_time_s > 0) so.max_solver_time_in_seconds = options_.solver.max_time_s;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.sparse_linear_algebra_library_type = options_.solver.sparse_library;
  so.jacobi_scaling = options_.solver.jacobi_scaling;
  so.function_tolerance = options_.solver.function_tolerance;
  if (options_.solver.time_ordering) so.linear_solver_ordering = TimeOrdering();
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem_->problem(), &summary);
  stats_.ceres_preprocessor_s += summary.preprocessor_time_in_seconds;
  stats_.ceres_linear_solver_s += summary.linear_solver_time_in_seconds;
  stats_.ceres_jacobian_s += summary.jacobian_evaluation_time_in_seconds;
  stats_.ceres_residual_s += summary.residual_evaluation_time_in_seconds;
  stats_.ceres_minimizer_s += summary.minimizer_time_in_seconds;
  stats_.ceres_iterations += static_cast<int64_t>(summary.iterations.size());
  if (summary.termination_type == ceres::FAILURE) {
    *why = summary.message;
    return false;
  }
  return true;
}

std::vector<double*> FixedLagSmoother::NodeBlockOrder() const {
  std::vector<double*> order;
  order.reserve(static_cast<size_t>(nodes_.size()) * 4);
  for (int i = 0; i < nodes_.size(); ++i) {
    const Node& n = nodes_.at(i);
    for (const NodeBlock& b : n.Blocks()) {
      if (problem_->HasBlock(b.data)) order.push_back(b.data);
    }
  }
  return order;
}

std::shared_ptr<ceres::ParameterBlockOrdering> FixedLagSmoother::TimeOrdering() const {
  // Blocks that belong to no node (plugin blocks such as landmarks) go first: they are
  // eliminated before the banded node chain.
  auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
  std::unordered_map<const double*, int> node_of;
  for (int i = 0; i < nodes_.size(); ++i) {
    const Node& n = nodes_.at(i);
    for (const NodeBlock& b : n.Blocks()) node_of[b.data] = i + 1;
  }
  for (double* b : problem_->Blocks()) {
    const auto it = node_of.find(b);
    ordering->AddElementToGroup(b, it == node_of.end() ? 0 : it->second);
  }
  return ordering;
}

void FixedLagSmoother::RepropagateImu() {
  for (ImuLink& link : imu_links_) {
    const NavState s = link.from->State();
    if (link.preintegration->RepropagateIfNeeded(s.b_a, s.b_g)) ++stats_.imu_repropagations;
  }
}

bool FixedLagSmoother::Marginalize(const std::vector<double*>& leaving, bool* cholesky) {
  std::string why;
  const int absorbed = options_.solver.incremental
                           ? incremental_.CanAbsorbMarginalization(*problem_, leaving, &why)
                           : 0;
  if (absorbed > 0) {
    // The prior from the linearizations the cached elimination holds, so that the cache stays
    // the factorization of the window (incremental_window_solver.h).
    const LinearizationSource source = [this](FactorId id, const WindowFactor& f,
                                              DenseLinearization* lin) {
      return incremental_.FrozenLinearization(id, f, lin);
    };
    std::vector<FactorId> removed;
    FactorId prior = -1;
    if (incremental_marginalizer_.MarginalizeAndReplace(*problem_, leaving, nullptr, cholesky,
                                                        &source, &removed, &prior)) {
      incremental_.AbsorbMarginalization(*problem_, absorbed, removed, prior);
      ++stats_.incremental_absorbed_marginalizations;
      return true;
    }
  }
  incremental_.Invalidate("marginalization outside the cache: " + why);
  return marginalizer_.MarginalizeAndReplace(*problem_, leaving, nullptr, cholesky);
}

void FixedLagSmoother::MarginalizeOld() {
  const Timestamp lag_ns = FromSeconds(options_.lag_s);
  const Timestamp batch_ns = FromSeconds(options_.marginalize_batch_s);
  if (nodes_.size() <= 2 || nodes_.front().t_ns >= nodes_.back().t_ns - lag_ns - batch_ns) return;
  while (nodes_.size() > 2 && nodes_.front().t_ns < nodes_.back().t_ns - lag_ns) {
    // The nodes of this batch (one without batching), oldest first.
    int count = 0;
    std::vector<double*> leaving;
    while (count < nodes_.size() - 2 && nodes_.at(count).t_ns < nodes_.back().t_ns - lag_ns &&
           (count == 0 || batch_ns > 0)) {
      Node& old = nodes_.at(count);
      final_trajectory_.push_back(old.State());
      for (const NodeBlock& b : old.Blocks()) leaving.push_back(b.data);
      for (auto& p : plugins_) p->OnNodeLeaving(old, *this, &leaving);
      ++count;
    }
    // Plugins may name a shared block (a landmark) for several nodes of a batch.
    std::vector<double*> unique;
    for (double* b : leaving) {
      if (std::find(unique.begin(), unique.end(), b) == unique.end()) unique.push_back(b);
    }
    leaving.swap(unique);
    bool cholesky = false;
    if (!Marginalize(leaving, &cholesky)) {
      // Numerical failure: drop the node without a prior rather than corrupt the window.
      const std::string msg = "marginalization failed; node dropped without a prior";
      stats_.events.push_back(msg);
      LOG(WARNING) << msg;
      for (double* b : leaving) {
        if (problem_->HasBlock(b)) problem_->RemoveBlock(b);
      }
    }
    for (int i = 0; i < count; ++i) {
      const Node* old = &nodes_.front();
      imu_links_.erase(std::remove_if(imu_links_.begin(), imu_links_.end(),
                                      [&](const ImuLink& l) { return l.from == old; }),
                       imu_links_.end());
      nodes_.PopFront();
      ++stats_.marginalized_nodes;
    }
    ++stats_.marginalizations;
    if (cholesky) ++stats_.marginalization_cholesky;
  }
}

void FixedLagSmoother::Reset(const NavState& state, const std::string& why) {
  std::ostringstream os;
  os << "divergence at t = " << ToSeconds(nodes_.back().t_ns) << " s (" << why
     << "): re-initializing from the last good state";
  stats_.events.push_back(os.str());
  LOG(WARNING) << os.str();
  ++stats_.reinitializations;
  // Nodes leave without a prior: keep their last good estimates in the final trajectory.
  const Timestamp t_restart = nodes_.back().t_ns;
  for (int i = 0; i < nodes_.size() - 1; ++i) {
    const NavState s = nodes_.at(i).State();
    if (s.p_W_I.allFinite() && s.v_W_I.allFinite() && s.t_ns <= state.t_ns) {
      final_trajectory_.push_back(s);
    }
  }
  imu_links_.clear();
  nodes_.Clear();
  incremental_.Invalidate("reset");
  problem_ = std::make_unique<WindowProblem>(options_.window);
  for (auto& p : plugins_) p->OnReset();
  NavState restart = state;
  restart.t_ns = t_restart;
  InitializeFromState(restart);
  --stats_.nodes;
}

void FixedLagSmoother::TrimBuffers() {
  if (nodes_.empty()) return;
  // Keep the IMU for the window plus one second (learned displacement input, OrientationAt).
  const Timestamp keep_from = nodes_.front().t_ns - FromSeconds(1.5);
  while (imu_.size() > 2 && imu_[1].t_ns < keep_from) imu_.pop_front();
  const Timestamp legs_from = nodes_.back().t_ns;
  while (legs_.size() > 1 && legs_[1].t_ns <= legs_from) legs_.pop_front();
}

void FixedLagSmoother::Finish() {
  if (options_.batch && nodes_.size() > 1) {
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.sparse_linear_algebra_library_type = options_.solver.sparse_library;
    so.initial_trust_region_radius = options_.solver.initial_trust_region_radius;
    so.max_num_iterations = options_.batch_max_iterations;
    so.num_threads = options_.solver.num_threads;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem_->problem(), &summary);
    if (summary.termination_type == ceres::FAILURE) {
      stats_.events.push_back("batch solve failed: " + summary.message);
    }
    stats_.batch_converged = summary.termination_type == ceres::CONVERGENCE;
    stats_.batch_iterations = static_cast<int64_t>(summary.iterations.size());
    stats_.batch_initial_cost = summary.initial_cost;
    stats_.batch_final_cost = summary.final_cost;
    ++stats_.updates;
  }
  for (int i = 0; i < nodes_.size(); ++i) final_trajectory_.push_back(nodes_.at(i).State());
  // Later nodes may repeat: keep the time order strictly increasing.
  std::vector<NavState> out;
  for (const NavState& s : final_trajectory_) {
    if (out.empty() || s.t_ns > out.back().t_ns) out.push_back(s);
  }
  final_trajectory_ = std::move(out);
}

std::vector<NavState> FixedLagSmoother::WindowStates() const {
  std::vector<NavState> out;
  for (int i = 0; i < nodes_.size(); ++i) out.push_back(nodes_.at(i).State());
  return out;
}

bool FixedLagSmoother::OrientationAt(Timestamp t, Eigen::Quaterniond* q_W_I) const {
  if (nodes_.empty() || t < nodes_.at(0).t_ns) return false;
  int i = nodes_.size() - 1;
  while (i > 0 && nodes_.at(i).t_ns > t) --i;
  const NavState s = nodes_.at(i).State();
  Eigen::Quaterniond q = s.q_W_I;
  Timestamp t_prev = s.t_ns;
  // Integrate the bias-corrected gyro (held per sample) from the node to t.
  auto it = std::upper_bound(imu_.begin(), imu_.end(), t_prev,
                             [](Timestamp a, const ImuSample& b) { return a < b.t_ns; });
  if (it != imu_.begin()) --it;
  for (; it != imu_.end() && t_prev < t; ++it) {
    const auto next = std::next(it);
    const Timestamp t_next = next == imu_.end() ? t : std::min(next->t_ns, t);
    if (t_next <= t_prev) continue;
    const Eigen::Vector3d w = it->gyro - s.b_g;
    q = q * so3::ExpQuat(Eigen::Vector3d(w * DeltaSeconds(t_prev, t_next)));
    t_prev = t_next;
  }
  if (t_prev < t) return false;
  *q_W_I = q.normalized();
  return true;
}

// One pass over ascending times: the same products as OrientationAt for each time (the
// running rotation is kept at the last sample boundary; the partial interval up to a time is
// applied to a copy), so the values are identical.
void FixedLagSmoother::OrientationsAt(const std::vector<Timestamp>& times,
                                      std::vector<Eigen::Quaterniond>* q_W_I) const {
  CHECK_EQ(times.size(), q_W_I->size());
  if (nodes_.empty()) return;
  int node = -1;  // the node the running rotation starts from
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();
  Timestamp t_prev = 0;
  auto it = imu_.end();
  for (size_t k = 0; k < times.size(); ++k) {
    const Timestamp t = times[k];
    CHECK(k == 0 || times[k - 1] <= t) << "times must ascend";
    if (t < nodes_.at(0).t_ns) continue;
    int i = std::max(node, 0);
    while (i + 1 < nodes_.size() && nodes_.at(i + 1).t_ns <= t) ++i;
    if (i != node) {  // restart from the latest node at or before t
      node = i;
      const NavState s = nodes_.at(i).State();
      q = s.q_W_I;
      b_g = s.b_g;
      t_prev = s.t_ns;
      it = std::upper_bound(imu_.begin(), imu_.end(), t_prev,
                            [](Timestamp a, const ImuSample& b) { return a < b.t_ns; });
      if (it != imu_.begin()) --it;
    }
    // Whole sample intervals up to t advance the running rotation.
    for (; it != imu_.end() && t_prev < t; ++it) {
      const auto next = std::next(it);
      if (next == imu_.end() || next->t_ns > t) break;
      const Timestamp t_next = next->t_ns;
      if (t_next <= t_prev) continue;
      q = q * so3::ExpQuat(Eigen::Vector3d((it->gyro - b_g) * DeltaSeconds(t_prev, t_next)));
      t_prev = t_next;
    }
    Eigen::Quaterniond q_t = q;
    if (t_prev < t) {  // the partial interval to t
      if (it == imu_.end()) continue;
      q_t = q * so3::ExpQuat(Eigen::Vector3d((it->gyro - b_g) * DeltaSeconds(t_prev, t)));
    }
    (*q_W_I)[k] = q_t.normalized();
  }
}

EstimatorStatistics FixedLagSmoother::Statistics() const {
  EstimatorStatistics out;
  const SmootherStats& st = stats_;
  out.update_ms = st.update_ms;
  out.update_t_ns = st.update_t_ns;
  out.events = st.events;
  const std::pair<const char*, double> timing[] = {
      {"solve_ms_median", ComputeQuantiles(st.solve_ms).median},
      {"marginalize_ms_median", ComputeQuantiles(st.marginalize_ms).median},
      {"ceres_preprocessor_s", st.ceres_preprocessor_s},
      {"ceres_linear_solver_s", st.ceres_linear_solver_s},
      {"ceres_jacobian_s", st.ceres_jacobian_s},
      {"ceres_residual_s", st.ceres_residual_s},
      {"ceres_minimizer_s", st.ceres_minimizer_s},
      {"ceres_iterations", static_cast<double>(st.ceres_iterations)},
      {"gn_layout_s", st.gn_layout_s},
      {"gn_linearize_s", st.gn_linearize_s},
      {"gn_analyze_s", st.gn_analyze_s},
      {"gn_factorize_s", st.gn_factorize_s},
      {"gn_step_s", st.gn_step_s},
      {"gn_iterations", static_cast<double>(st.gn_iterations)},
      {"gn_rejected_steps", static_cast<double>(st.gn_rejected_steps)},
      {"gn_analyses", static_cast<double>(st.gn_analyses)},
      {"gauss_newton_fallbacks", static_cast<double>(st.gauss_newton_fallbacks)},
      {"marginalization_cholesky", static_cast<double>(st.marginalization_cholesky)},
      {"incremental_freeze_s", st.incremental_freeze_s},
      {"incremental_rebuilds", static_cast<double>(st.incremental_rebuilds)},
      {"incremental_absorbed_marginalizations",
       static_cast<double>(st.incremental_absorbed_marginalizations)},
      {"incremental_mean_frozen_nodes",
       st.updates > 0 ? static_cast<double>(st.incremental_frozen_nodes) / st.updates : 0.0}};
  for (const auto& [name, value] : timing) out.Add(std::string("timing/") + name, value);
  const std::pair<const char*, int64_t> counts[] = {
      {"nodes", st.nodes},
      {"updates", st.updates},
      {"marginalized_nodes", st.marginalized_nodes},
      {"marginalizations", st.marginalizations},
      {"reinitializations", st.reinitializations},
      {"failed_solves", st.failed_solves},
      {"imu_factors", st.imu_factors},
      {"imu_repropagations", st.imu_repropagations},
      {"leg_factors", st.leg_factors},
      {"leg_intervals_without_legs", st.leg_intervals_without_legs},
      {"unused_measurements", st.unused_measurements},
      {"imu_samples_rejected", st.imu_samples_rejected}};
  for (const auto& [name, value] : counts) out.Add(name, static_cast<double>(value));
  if (options_.batch) {
    out.Add("batch/converged", st.batch_converged ? 1.0 : 0.0);
    out.Add("batch/iterations", static_cast<double>(st.batch_iterations));
    out.Add("batch/initial_cost", st.batch_initial_cost);
    out.Add("batch/final_cost", st.batch_final_cost);
  }
  for (const auto& p : plugins_) {
    for (const auto& [key, value] : p->Counters())
      out.Add("plugins/" + p->name() + "." + key, value);
  }
  return out;
}

}  // namespace vikd
