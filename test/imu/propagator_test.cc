#include "vikd/imu/propagator.h"

#include <gtest/gtest.h>

#include <vector>

#include "imu_test_trajectory.h"
#include "vikd/core/error.h"
#include "vikd/imu/preintegration.h"

namespace vikd {
namespace {

using testing::AnalyticTrajectory;
using testing::ConstantSample;
using Vec3 = Eigen::Vector3d;

constexpr Timestamp kMs = 1000000;
constexpr Timestamp kSec = 1000000000;

// Same step as the preintegrator: propagating over a span equals Predict() over it.
TEST(ImuPropagator, MatchesPreintegratorPredict) {
  for (auto scheme : {ImuIntegrationScheme::kEuler, ImuIntegrationScheme::kMidpoint}) {
    const AnalyticTrajectory traj;
    const Vec3 b_a(0.05, -0.03, 0.1), b_g(0.002, -0.004, 0.003);
    const std::vector<ImuSample> samples = traj.Samples(0, 3 * kSec, 2500000, b_a, b_g);
    ImuNoiseParams params;
    params.scheme = scheme;
    const Timestamp t_i = 500 * kMs + 1234, t_j = 2 * kSec + 777777;
    NavState x_i = traj.State(t_i, b_a, b_g);
    ImuPreintegrator pre(params, b_a, b_g);
    pre.Integrate(samples, t_i, t_j);
    const NavState predicted = pre.Predict(x_i);
    const NavState propagated = PropagateImu(x_i, samples, t_j, params);
    EXPECT_EQ(propagated.t_ns, t_j);
    EXPECT_LT((predicted.p_W_I - propagated.p_W_I).norm(), 1e-11);
    EXPECT_LT((predicted.v_W_I - propagated.v_W_I).norm(), 1e-11);
    EXPECT_LT(predicted.q_W_I.angularDistance(propagated.q_W_I), 1e-12);
    EXPECT_EQ(propagated.b_a, b_a);
    // And both are close to the truth (biases removed correctly).
    EXPECT_LT((propagated.p_W_I - traj.Position(ToSeconds(t_j))).norm(),
              scheme == ImuIntegrationScheme::kMidpoint ? 1e-5 : 1e-2);
  }
}

// Incremental use as in an estimator: Reset at a solved state between samples, feed the
// samples as they arrive (including one before the state time, used to interpolate).
TEST(ImuPropagator, IncrementalEqualsBatchAndTracksTruth) {
  const AnalyticTrajectory traj;
  ImuNoiseParams params;
  const std::vector<ImuSample> samples = traj.Samples(0, 6 * kSec, 2500000);
  const Timestamp t0 = 1 * kSec + 1000000;  // between samples
  ImuPropagator prop(params);
  prop.Reset(traj.State(t0));
  double worst_pos = 0;
  for (const ImuSample& s : samples) {
    if (s.t_ns < t0 - 10 * kMs) continue;  // an estimator would start just before its state
    prop.Propagate(s);
    if (s.t_ns > t0) {
      worst_pos =
          std::max(worst_pos, (prop.state().p_W_I - traj.Position(ToSeconds(s.t_ns))).norm());
    }
  }
  EXPECT_EQ(prop.t_ns(), 6 * kSec);
  const NavState batch = PropagateImu(traj.State(t0), samples, 6 * kSec, params);
  EXPECT_LT((batch.p_W_I - prop.state().p_W_I).norm(), 1e-10);
  EXPECT_LT(batch.q_W_I.angularDistance(prop.state().q_W_I), 1e-12);
  // 5 s of open-loop midpoint integration of exact samples (drift grows ~t² from O(dt²) errors).
  std::printf("[ propagator ] 5 s open loop, max position error %.3e m\n", worst_pos);
  EXPECT_LT(worst_pos, 5e-5);
}

TEST(ImuPropagator, StateAtExtrapolatesWithHeldSample) {
  ImuNoiseParams params;
  params.gravity_magnitude = 10.0;
  ImuPropagator prop(params);
  prop.Reset(NavState());
  prop.Propagate(ConstantSample(0, Vec3::Zero(), Vec3(1, 0, 10)));
  prop.Propagate(ConstantSample(10 * kMs, Vec3::Zero(), Vec3(1, 0, 10)));
  const NavState x = prop.StateAt(510 * kMs);
  EXPECT_EQ(x.t_ns, 510 * kMs);
  EXPECT_NEAR(x.v_W_I.x(), 0.51, 1e-14);
  EXPECT_NEAR(x.p_W_I.x(), 0.5 * 0.51 * 0.51, 1e-14);
  EXPECT_NEAR(x.p_W_I.z(), 0.0, 1e-14);
  EXPECT_EQ(prop.t_ns(), 10 * kMs);  // StateAt does not advance
  EXPECT_THROW(prop.StateAt(5 * kMs), InputError);
}

TEST(ImuPropagator, RejectsBadSamplesAndKeepsState) {
  ImuPropagator prop{ImuNoiseParams()};
  NavState x0;
  x0.t_ns = 100;
  prop.Reset(x0);
  EXPECT_THROW(prop.StateAt(200), InputError);                         // nothing fed yet
  prop.Propagate(ConstantSample(50, Vec3::Zero(), Vec3(0, 0, 9.81)));  // before: remembered
  EXPECT_EQ(prop.t_ns(), 100);
  prop.Propagate(ConstantSample(150, Vec3::Zero(), Vec3(0, 0, 9.81)));
  EXPECT_EQ(prop.t_ns(), 150);
  const NavState before = prop.state();
  EXPECT_THROW(prop.Propagate(ConstantSample(150, Vec3::Zero(), Vec3::Zero())), InputError);
  EXPECT_THROW(prop.Propagate(ConstantSample(120, Vec3::Zero(), Vec3::Zero())), InputError);
  ImuSample bad = ConstantSample(200, Vec3::Zero(), Vec3::Zero());
  bad.gyro.y() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(prop.Propagate(bad), InputError);
  EXPECT_EQ(prop.t_ns(), 150);
  EXPECT_EQ(prop.state().p_W_I, before.p_W_I);
  EXPECT_THROW(PropagateImu(x0, {}, 50, ImuNoiseParams()), InputError);  // backwards
  EXPECT_EQ(PropagateImu(x0, {}, 100, ImuNoiseParams()).t_ns, 100);      // no-op
}

}  // namespace
}  // namespace vikd
