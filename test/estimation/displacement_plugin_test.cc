// DisplacementPlugin: the chi-square gate, the oracle (truth + injected error), the records and
// counters, and the residual model it hands to the factor. The network is the random-weight test
// fixture: with the oracle on, only its σ matters, and the gate's decision is forced by the
// injected error (none: χ² = 0; 100 m: far beyond any σ of the clamp range).
#include "vikd/estimation/displacement_plugin.h"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <memory>
#include <string>

#include "displacement_fixtures.h"
#include "test_paths.h"
#include "vikd/core/chi_square.h"
#include "vikd/core/so3.h"
#include "vikd/factors/marginalization_prior_factor.h"
#include "vikd/factors/tangent_sparsity.h"

namespace vikd {
namespace {

constexpr double kYaw = 0.3;    // constant heading of the straight walk [rad]
constexpr double kSpeed = 0.5;  // [m/s]

// Walking at v_H (heading frame) per second: along the heading at kSpeed unless a test says.
Eigen::Vector3d TruePosition(Timestamp t,
                             const Eigen::Vector3d& v_H = Eigen::Vector3d(kSpeed, 0, 0)) {
  return so3::Rz(kYaw) * (ToSeconds(t) * v_H);
}

class FakeContext : public SmootherContext {
 public:
  WindowProblem& problem() override { return problem_; }
  NodeWindow& nodes() override { return nodes_; }
  const std::deque<ImuSample>& imu_history() const override { return imu_; }
  bool OrientationAt(Timestamp, Eigen::Quaterniond* q) const override {
    *q = Eigen::Quaterniond(so3::Rz(kYaw));
    return true;
  }
  const ImuNoiseParams& imu_params() const override { return params_; }

  WindowProblem problem_;
  NodeWindow nodes_;
  std::deque<ImuSample> imu_;
  ImuNoiseParams params_;
};

struct PluginRun {
  std::unique_ptr<DisplacementPlugin> plugin;
  FakeContext context;
};

// 3 s of straight walking: IMU at 400 Hz, nodes at 20 Hz on the true poses.
void Walk(DisplacementPluginOptions options, PluginRun* run,
          const std::string& model = "test/learning/fixtures/tiny.onnx",
          const Eigen::Vector3d& v_H = Eigen::Vector3d(kSpeed, 0, 0)) {
  DisplacementNetworkOptions no;
  no.model_path = testing::SourcePath(model);
  run->plugin =
      std::make_unique<DisplacementPlugin>(std::make_unique<DisplacementNetwork>(no), options);
  run->plugin->SetGroundTruth([v_H](Timestamp t, Eigen::Vector3d* p, Eigen::Quaterniond* q) {
    *p = TruePosition(t, v_H);
    *q = Eigen::Quaterniond(so3::Rz(kYaw));
    return true;
  });
  for (int k = 0; k <= 1200; ++k) {
    ImuSample s;
    s.t_ns = FromSeconds(k / 400.0);
    s.accel = Eigen::Vector3d(0, 0, 9.81);
    run->plugin->OnImu(s);
    if (k % 20 != 0) continue;
    Node& node = run->context.nodes_.Add(s.t_ns);
    const Eigen::Vector3d p = TruePosition(s.t_ns, v_H);
    const Eigen::Quaterniond q(so3::Rz(kYaw));
    for (int i = 0; i < 3; ++i) node.pose[i] = p[i];
    for (int i = 0; i < 4; ++i) node.pose[3 + i] = q.coeffs()[i];
    run->context.problem_.AddBlock(node.pose, BlockSpec::Pose());
    run->plugin->OnNodeAdded(node, run->context);
  }
}

DisplacementPluginOptions OracleOptions(const Eigen::Vector3d& bias) {
  DisplacementPluginOptions o;
  o.oracle.enabled = true;
  o.oracle.bias_m = bias;
  return o;
}

TEST(DisplacementPlugin, OracleWithoutErrorPassesTheGateWithZeroChiSquare) {
  PluginRun run;
  Walk(OracleOptions(Eigen::Vector3d::Zero()), &run);
  const auto& records = run.plugin->records();
  // Nodes 1 s apart exist from t = 1 s on: one measurement per node from then (41 nodes).
  ASSERT_EQ(records.size(), 41u);
  for (const DisplacementRecord& r : records) {
    ASSERT_TRUE(r.has_truth);
    EXPECT_TRUE(r.accepted);
    EXPECT_NEAR(r.chi2, 0.0, 1e-18);
    EXPECT_LT((r.d - Eigen::Vector3d(kSpeed, 0, 0)).norm(), 1e-9);
    EXPECT_LT((r.d_true - Eigen::Vector3d(kSpeed, 0, 0)).norm(), 1e-9);
    EXPECT_LT((r.predicted - r.d_true).norm(), 1e-9);
    EXPECT_NEAR(r.yaw, kYaw, 1e-9);
    EXPECT_NEAR(r.yaw_true, kYaw, 1e-12);
    EXPECT_TRUE((r.sigma.array() > 0).all());
  }
  EXPECT_EQ(run.plugin->factors_added(), 41);
  EXPECT_EQ(run.plugin->gated(), 0);
  EXPECT_EQ(run.context.problem_.NumFactorsOfType("displacement"), 41);
}

// A mixture model: each measurement is the mode SelectDisplacementMode picks with the window's
// prediction. Every window of the walk holds the same IMU data, so the network's modes are
// those of one window built here. The walk has the displacement of each mode in turn, so that
// once the choice is the network's most probable mode and once the other one.
TEST(DisplacementPlugin, MixtureModelUsesTheModeThePredictionSelects) {
  const DisplacementNetworkOptions no = testing::TinyModesNetworkOptions();
  const DisplacementMeasurement m = testing::OutputOnALevelStillWindow(no);
  ASSERT_EQ(m.modes.size(), 2u);
  DisplacementPluginOptions o;
  o.gate_probability = 0.0;  // every measurement becomes a factor
  for (int chosen = 0; chosen < 2; ++chosen) {
    const Eigen::Vector3d v_H = m.modes[chosen].d;
    ASSERT_EQ(SelectDisplacementMode(m, v_H, o.gate_prediction_sigma_m), chosen);
    PluginRun run;
    Walk(o, &run, "test/learning/fixtures/tiny_modes.onnx", v_H);
    ASSERT_EQ(run.plugin->records().size(), 41u);
    for (const DisplacementRecord& r : run.plugin->records()) {
      EXPECT_LT((r.predicted - v_H).norm(), 1e-9 * (1 + v_H.norm()));
      EXPECT_LT((r.d_network - m.modes[chosen].d).norm(), 1e-5);
      EXPECT_LT((r.sigma - m.modes[chosen].log_sigma.array().exp().matrix()).norm(), 1e-5);
    }
    double overridden = -1.0;
    for (const auto& [key, value] : run.plugin->Counters()) {
      if (key == "modes_overridden") overridden = value;
    }
    EXPECT_EQ(overridden, chosen == m.mode ? 0.0 : 41.0) << chosen;
    EXPECT_EQ(run.context.problem_.NumFactorsOfType("displacement"), 41);
  }
}

TEST(DisplacementPlugin, GateRejectsAMeasurementFarFromThePrediction) {
  PluginRun run;
  Walk(OracleOptions(Eigen::Vector3d(100.0, 0, 0)), &run);
  EXPECT_EQ(run.plugin->factors_added(), 0);
  EXPECT_EQ(run.plugin->gated(), 41);
  EXPECT_EQ(run.context.problem_.NumFactorsOfType("displacement"), 0);
  for (const DisplacementRecord& r : run.plugin->records()) {
    EXPECT_FALSE(r.accepted);
    EXPECT_GT(r.chi2, ChiSquareQuantile(0.99, 3));
  }
  bool found = false;
  for (const auto& [key, value] : run.plugin->Counters()) {
    if (key == "gated") {
      found = true;
      EXPECT_EQ(value, 41.0);
    }
  }
  EXPECT_TRUE(found);
}

// The threshold is the chi-square quantile: a 1σ error on one axis passes at 99 %, and is
// rejected once the gate probability is low enough that its quantile falls below χ² = 1.
TEST(DisplacementPlugin, GateThresholdIsTheChiSquareQuantile) {
  PluginRun probe;
  Walk(OracleOptions(Eigen::Vector3d::Zero()), &probe);
  // The fixture's σ for this constant input is the same for every window.
  const DisplacementRecord first = probe.plugin->records().front();
  const double s_pred = 0.05;
  const double one_sigma = std::sqrt(first.sigma.x() * first.sigma.x() + s_pred * s_pred);
  for (double p : {0.99, 0.1}) {
    PluginRun run;
    DisplacementPluginOptions o = OracleOptions(Eigen::Vector3d(one_sigma, 0, 0));
    o.gate_probability = p;
    Walk(o, &run);
    const DisplacementRecord& r = run.plugin->records().front();
    EXPECT_NEAR(r.chi2, 1.0, 1e-6);
    EXPECT_EQ(r.accepted, p == 0.99) << p;
  }
}

TEST(DisplacementPlugin, WhiteOracleNoiseHasItsStatedSpread) {
  PluginRun run;
  DisplacementPluginOptions o = OracleOptions(Eigen::Vector3d::Zero());
  o.oracle.white_sigma_m = Eigen::Vector3d::Constant(0.02);
  o.gate_probability = 0;
  Walk(o, &run);
  double ss = 0;
  int n = 0;
  for (const DisplacementRecord& r : run.plugin->records()) {
    ss += (r.d - r.d_true).squaredNorm();
    n += 3;
  }
  EXPECT_NEAR(std::sqrt(ss / n), 0.02, 0.006);  // 123 samples
}

// The factor gets the configured residual model: fixed heading → pose_i's rotation unused.
TEST(DisplacementPlugin, FixedHeadingReachesTheFactor) {
  PluginRun run;
  DisplacementPluginOptions o = OracleOptions(Eigen::Vector3d::Zero());
  o.fixed_heading = true;
  o.axis_weight = Eigen::Vector3d(1, 0, 1);
  Walk(o, &run);
  int checked = 0;
  for (const auto& [id, f] : run.context.problem_.factors()) {
    if (f.type != "displacement") continue;
    ASSERT_EQ(f.used_tangent_masks.size(), 2u);
    EXPECT_EQ(f.used_tangent_masks[0], kPosePositionMask);
    EXPECT_EQ(f.used_tangent_masks[1], kPosePositionMask);
    ++checked;
  }
  EXPECT_EQ(checked, 41);
}

// The live heading (the paper's form) makes the factor use pose_i's rotation too.
TEST(DisplacementPlugin, LiveHeadingUsesTheStartRotation) {
  PluginRun run;
  DisplacementPluginOptions o = OracleOptions(Eigen::Vector3d::Zero());
  o.fixed_heading = false;
  Walk(o, &run);
  int checked = 0;
  for (const auto& [id, f] : run.context.problem_.factors()) {
    if (f.type != "displacement") continue;
    ASSERT_EQ(f.used_tangent_masks.size(), 2u);
    EXPECT_NE(f.used_tangent_masks[0], kPosePositionMask);
    EXPECT_EQ(f.used_tangent_masks[1], kPosePositionMask);
    ++checked;
  }
  EXPECT_EQ(checked, 41);
}

// Inflation precedence: per-axis option, scalar option, the model's measured error correlation
// time × rate, the window overlap count.
TEST(DisplacementPlugin, OverlapInflationPrecedence) {
  DisplacementModelInfo model;
  DisplacementPluginOptions o;
  o.rate_hz = 20.0;
  o.correlation_inflation_factor = 1.0;
  EXPECT_EQ(OverlapInflation(o, model, 1.0), Eigen::Vector3d::Constant(20.0));
  model.error_correlation_s = Eigen::Vector3d(4.0, 3.0, 0.02);
  EXPECT_EQ(OverlapInflation(o, model, 1.0), Eigen::Vector3d(80.0, 60.0, 1.0));
  o.correlation_inflation_factor = 16.0;
  EXPECT_TRUE(OverlapInflation(o, model, 1.0).isApprox(Eigen::Vector3d(1280.0, 960.0, 6.4), 1e-12));
  o.correlation_inflation_factor = 1.0;
  o.rate_hz = 1.0;
  EXPECT_EQ(OverlapInflation(o, model, 1.0), Eigen::Vector3d(4.0, 3.0, 1.0));
  o.overlap_inflation = 7.0;
  EXPECT_EQ(OverlapInflation(o, model, 1.0), Eigen::Vector3d::Constant(7.0));
  o.overlap_inflation_xyz = Eigen::Vector3d(2, 3, 4);
  EXPECT_EQ(OverlapInflation(o, model, 1.0), Eigen::Vector3d(2, 3, 4));
}

TEST(DisplacementPlugin, InvalidOptionsAreNamed) {
  std::string why;
  DisplacementPluginOptions o;
  o.axis_weight = Eigen::Vector3d(0, 0, 0);
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("axis"), std::string::npos);
  o = DisplacementPluginOptions();
  o.gate_probability = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("gate_probability"), std::string::npos);
  o = DisplacementPluginOptions();
  o.oracle.correlation_s = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("correlation_s"), std::string::npos);
}

}  // namespace
}  // namespace vikd
