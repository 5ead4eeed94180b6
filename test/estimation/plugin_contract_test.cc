// The FactorPlugin contract that vision builds on: a plugin-owned block (a dummy landmark)
// observed from a few nodes, other measurement kinds routed to plugins, and the leaving hook
// that decides whether the landmark is marginalized with its last observer or dropped before
// it reaches a prior. The checks are on the window's structure: the landmark never lingers and
// the marginalization prior stays on the oldest node's own blocks once the landmark is gone.
#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "vikd/estimation/fixed_lag_smoother.h"

namespace vikd {
namespace {

constexpr double kSigma = 0.01;  // m

// r = (R_W_Iᵀ (l − p_W_I) − z) / σ on (pose[7], landmark[3]).
struct LandmarkResidual {
  explicit LandmarkResidual(const Eigen::Vector3d& z) : z(z) {}
  template <typename T>
  bool operator()(const T* pose, const T* landmark, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p(pose);
    const Eigen::Map<const Eigen::Quaternion<T>> q(pose + 3);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> l(landmark);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = (q.conjugate() * (l - p) - z.cast<T>()) / T(kSigma);
    return true;
  }
  Eigen::Vector3d z;
};

struct Tick : Measurement {
  explicit Tick(Timestamp t) : t(t) {}
  Timestamp time_ns() const override { return t; }
  std::string kind() const override { return "tick"; }
  Timestamp t;
};

struct Other : Measurement {
  Timestamp time_ns() const override { return 0; }
  std::string kind() const override { return "other"; }
};

class LandmarkPlugin : public FactorPlugin {
 public:
  enum class Mode { kMarginalizeWithLastObserver, kDropBeforeFirstObserverLeaves };
  LandmarkPlugin(Mode mode, int64_t first_observer, int64_t last_observer)
      : mode_(mode), first_(first_observer), last_(last_observer) {}

  std::string name() const override { return "landmark"; }
  bool OnMeasurement(const Measurement& m, SmootherContext&) override {
    if (dynamic_cast<const Tick*>(&m) == nullptr) return false;
    ++ticks;
    return true;
  }
  void OnNodeAdded(Node& node, SmootherContext& context) override {
    if (node.index < first_ || node.index > last_ || gone) return;
    WindowProblem& problem = context.problem();
    if (!problem.HasBlock(landmark)) problem.AddBlock(landmark, BlockSpec::Euclidean(3));
    const Eigen::Vector3d z = kTruth - Eigen::Map<const Eigen::Vector3d>(node.pose);
    problem.AddFactor(std::make_unique<ceres::AutoDiffCostFunction<LandmarkResidual, 3, 7, 3>>(
                          new LandmarkResidual(z)),
                      nullptr, {node.pose, landmark}, "landmark");
    observers.insert(node.pose);
  }
  void OnNodeLeaving(const Node& node, SmootherContext& context,
                     std::vector<double*>* marginalize) override {
    left.push_back(node.index);
    WindowProblem& problem = context.problem();
    if (!problem.HasBlock(landmark)) return;
    for (const auto& [id, f] : problem.factors()) {
      if (f.type == "prior" && std::count(f.blocks.begin(), f.blocks.end(), landmark)) {
        landmark_in_prior = true;
      }
    }
    if (mode_ == Mode::kDropBeforeFirstObserverLeaves && node.index == first_) {
      problem.RemoveBlock(landmark);  // its factors go with it
      gone = true;
    } else if (mode_ == Mode::kMarginalizeWithLastObserver && node.index == last_) {
      marginalize->push_back(landmark);
      gone = true;
    }
  }

  const Eigen::Vector3d kTruth{2.0, 0.5, 1.0};
  double landmark[3] = {2.1, 0.4, 1.05};  // off the truth: the window must move it
  std::set<const double*> observers;
  std::vector<int64_t> left;
  bool landmark_in_prior = false;
  bool gone = false;
  int ticks = 0;

 private:
  Mode mode_;
  int64_t first_, last_;
};

struct StandRun {
  std::unique_ptr<FixedLagSmoother> smoother;
  LandmarkPlugin* plugin = nullptr;
  double landmark_error_while_observed = 0.0;
};

// 4 s standing still: 10 Hz nodes, 1 s lag, no legs; the landmark is seen by nodes 2..6.
StandRun Stand(LandmarkPlugin::Mode mode) {
  SmootherOptions o;
  o.lag_s = 1.0;
  o.node_rate_hz = 10.0;
  o.use_leg_odometry = false;
  o.init.mode = InitOptions::Mode::kGroundTruth;
  ImuNoiseParams imu;
  StandRun run;
  run.smoother = std::make_unique<FixedLagSmoother>(o, imu);
  auto plugin = std::make_unique<LandmarkPlugin>(mode, 2, 6);
  run.plugin = plugin.get();
  run.smoother->AddPlugin(std::move(plugin));
  const Timestamp dt = FromSeconds(1.0 / 200.0);
  for (int k = 0; k <= 800; ++k) {
    ImuSample s;
    s.t_ns = 1000000000 + k * dt;
    s.accel = Eigen::Vector3d(0, 0, imu.gravity_magnitude);
    if (k == 0) {
      run.smoother->AddImu(s);
      NavState x0;
      x0.t_ns = s.t_ns;
      run.smoother->InitializeFromState(x0);
      continue;
    }
    if (k % 100 == 0) {
      EXPECT_TRUE(run.smoother->AddMeasurement(Tick(s.t_ns)));
    }
    run.smoother->AddImu(s);
    if (run.smoother->problem().HasBlock(run.plugin->landmark)) {
      run.landmark_error_while_observed =
          (Eigen::Map<const Eigen::Vector3d>(run.plugin->landmark) - run.plugin->kTruth).norm();
    }
  }
  EXPECT_FALSE(run.smoother->AddMeasurement(Other()));
  return run;
}

// Every marginalization prior in the window touches only blocks of the oldest node.
void ExpectPriorsOnOldestNodeOnly(FixedLagSmoother& smoother) {
  std::set<const double*> oldest;
  for (const NodeBlock& b : smoother.nodes().front().Blocks()) oldest.insert(b.data);
  int priors = 0;
  for (const auto& [id, f] : smoother.problem().factors()) {
    if (f.type != "prior") continue;
    ++priors;
    for (const double* b : f.blocks) EXPECT_TRUE(oldest.count(b)) << "prior on a non-oldest block";
  }
  EXPECT_GE(priors, 1);
}

TEST(PluginContract, LandmarkMarginalizedWithItsLastObserverLeavesASparsePrior) {
  StandRun run = Stand(LandmarkPlugin::Mode::kMarginalizeWithLastObserver);
  LandmarkPlugin& p = *run.plugin;
  EXPECT_EQ(p.observers.size(), 5u);
  // The window pulled the landmark onto its true position while it was observed.
  EXPECT_LT(run.landmark_error_while_observed, 1e-3);
  // Nodes 2..5 left while later nodes still saw the landmark: it stayed, inside the prior.
  EXPECT_TRUE(p.landmark_in_prior);
  EXPECT_TRUE(p.gone);
  EXPECT_FALSE(run.smoother->problem().HasBlock(p.landmark));
  EXPECT_EQ(run.smoother->problem().NumFactorsOfType("landmark"), 0);
  ExpectPriorsOnOldestNodeOnly(*run.smoother);
  // The hook saw every leaving node, oldest first.
  ASSERT_GE(p.left.size(), 20u);
  for (size_t i = 0; i < p.left.size(); ++i) EXPECT_EQ(p.left[i], static_cast<int64_t>(i));
  const EstimatorStatistics st = run.smoother->Statistics();
  EXPECT_EQ(st.Get("marginalized_nodes"), static_cast<double>(p.left.size()));
  EXPECT_EQ(st.Get("unused_measurements"), 1.0);
  EXPECT_EQ(p.ticks, 8);
}

TEST(PluginContract, LandmarkDroppedBeforeItsFirstObserverLeavesNeverReachesAPrior) {
  StandRun run = Stand(LandmarkPlugin::Mode::kDropBeforeFirstObserverLeaves);
  LandmarkPlugin& p = *run.plugin;
  EXPECT_FALSE(p.landmark_in_prior);
  EXPECT_TRUE(p.gone);
  EXPECT_FALSE(run.smoother->problem().HasBlock(p.landmark));
  EXPECT_EQ(run.smoother->problem().NumFactorsOfType("landmark"), 0);
  ExpectPriorsOnOldestNodeOnly(*run.smoother);
  EXPECT_EQ(run.smoother->Statistics().Get("reinitializations"), 0.0);
}

}  // namespace
}  // namespace vikd
