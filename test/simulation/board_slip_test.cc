#include "vikd/simulation/board_slip.h"

#include <gtest/gtest.h>

#include <cmath>

#include "test_paths.h"
#include "vikd/simulation/simulator.h"

namespace vikd::sim {
namespace {

TEST(BoardDriftTest, SlideProfileIsSmoothAndMovesByHalfPeakSpeedTimesDuration) {
  BoardSlide a;
  a.t_start = 1.0;
  a.duration = 0.5;
  a.peak_speed = 0.2;
  a.direction = Eigen::Vector2d(0.6, 0.8);
  BoardSlide b = a;
  b.t_start = 2.0;
  b.duration = 0.4;
  b.peak_speed = 0.3;
  b.direction = Eigen::Vector2d(-1.0, 0.0);
  const BoardDrift drift({a, b});
  Eigen::Vector3d s, v, acc;
  drift.Evaluate(0.5, &s, &v, &acc);
  EXPECT_EQ(s.norm() + v.norm() + acc.norm(), 0.0);
  // Between and after the slides: at rest, displaced by u T / 2 each.
  const Eigen::Vector3d after_a(0.6 * 0.05, 0.8 * 0.05, 0.0);
  drift.Evaluate(1.7, &s, &v, &acc);
  EXPECT_LT((s - after_a).norm(), 1e-15);
  EXPECT_EQ(v.norm() + acc.norm(), 0.0);
  drift.Evaluate(5.0, &s, &v, &acc);
  EXPECT_LT((s - after_a - Eigen::Vector3d(-0.06, 0.0, 0.0)).norm(), 1e-15);
  // Peak speed at mid-slide; v and a are the derivatives of s and v, continuous at the ends.
  drift.Evaluate(1.25, &s, &v, &acc);
  EXPECT_NEAR(v.norm(), 0.2, 1e-12);
  const double h = 1e-6;
  for (double t : {1.0 + 1e-3, 1.1, 1.25, 1.49, 2.0 + 1e-3, 2.3, 2.399}) {
    Eigen::Vector3d sp, vp, ap, sm, vm, am;
    drift.Evaluate(t, &s, &v, &acc);
    drift.Evaluate(t + h, &sp, &vp, &ap);
    drift.Evaluate(t - h, &sm, &vm, &am);
    EXPECT_LT((v - (sp - sm) / (2 * h)).norm(), 1e-8) << t;
    EXPECT_LT((acc - (vp - vm) / (2 * h)).norm(), 1e-6) << t;
  }
  for (double edge : {1.0, 1.5, 2.0, 2.4}) {
    Eigen::Vector3d sp, vp, ap, sm, vm, am;
    drift.Evaluate(edge + 1e-9, &sp, &vp, &ap);
    drift.Evaluate(edge - 1e-9, &sm, &vm, &am);
    EXPECT_LT((sp - sm).norm() + (vp - vm).norm() + (ap - am).norm(), 1e-6) << edge;
  }
}

SimulatorOptions SlipperyOptions(double rate_hz) {
  SimulatorOptions o;
  o.urdf = vikd::testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = Scenario::kSlippery;
  o.scenario.duration_s = 30.0;
  o.scenario.seed = 17;
  o.scenario.terrain.board_slip_rate_hz = rate_hz;
  o.sensors = SensorOptions::NoiseFree();
  o.sensors.camera.enabled = false;
  o.output.round = false;
  o.keep_sample_truth = true;
  return o;
}

// The failure the legs cannot see: with board slips the joints are exactly those of the run
// without them, while the base, the IMU and every foot move by the drift.
TEST(BoardSlipTest, CarriesTheWholeRobotWithoutChangingTheJoints) {
  const SimulationResult plain = Simulate(SlipperyOptions(0.0));
  const SimulationResult slid = Simulate(SlipperyOptions(1.0));
  const SimulationStats& st = slid.truth.stats;
  ASSERT_GE(st.num_board_slips, 3);
  EXPECT_EQ(plain.truth.stats.num_board_slips, 0);
  const Sequence& a = plain.sequence;
  const Sequence& b = slid.sequence;
  ASSERT_EQ(a.joints.samples.size(), b.joints.samples.size());
  double max_offset = 0.0, max_imu_change = 0.0;
  const BoardDrift& drift = slid.truth.drift;
  for (size_t k = 0; k < a.joints.samples.size(); ++k) {
    ASSERT_EQ(a.joints.samples[k].q, b.joints.samples[k].q) << "sample " << k;
    ASSERT_EQ(a.joints.samples[k].dq, b.joints.samples[k].dq) << "sample " << k;
    Eigen::Vector3d s, v, acc;
    drift.Evaluate(ToSeconds(b.groundtruth[k].t_ns), &s, &v, &acc);
    EXPECT_LT((b.groundtruth[k].p_W - a.groundtruth[k].p_W - s).norm(), 1e-12);
    EXPECT_LT((b.groundtruth[k].v_W - a.groundtruth[k].v_W - v).norm(), 1e-12);
    EXPECT_LT(std::abs(s.z()), 1e-15);
    // Every foot, stance or swing, is carried along.
    for (size_t l = 0; l < slid.truth.feet_W.size(); ++l) {
      EXPECT_LT((slid.truth.feet_W[l][k] - plain.truth.feet_W[l][k] - s).norm(), 1e-12);
    }
    max_offset = std::max(max_offset, s.norm());
    max_imu_change = std::max(max_imu_change, (b.imu[k].accel - a.imu[k].accel).norm());
  }
  EXPECT_GT(max_offset, 0.1);
  EXPECT_GT(max_imu_change, 0.3) << "the IMU feels the slides";
  // One board_slip event per slide, foot "all", started on slippery ground at speed.
  int events = 0;
  for (const FootEvent& e : b.events) {
    if (e.type != "board_slip") continue;
    ++events;
    EXPECT_EQ(e.foot, kAllFeet);
    const BaseState planned = slid.truth.gait.base.Evaluate(ToSeconds(e.t_start_ns));
    EXPECT_EQ(slid.truth.scene.terrain.TypeAt(planned.p_W_B.head<2>()), TerrainType::kSlippery);
    EXPECT_GE(planned.v_W_B.head<2>().norm(), 0.1);
    const TerrainOptions& to = SlipperyOptions(1.0).scenario.terrain;
    EXPECT_GE(e.magnitude, to.min_board_slip_speed_mps);
    EXPECT_LE(e.magnitude, to.max_board_slip_speed_mps);
    // Against the planned velocity within the angle spread.
    const BoardSlide& slide = drift.slides()[events - 1];
    EXPECT_LE(std::acos(std::clamp(-slide.direction.dot(planned.v_W_B.head<2>().normalized()), -1.0,
                                   1.0)),
              to.board_slip_max_angle_rad + 1e-9);
  }
  EXPECT_EQ(events, st.num_board_slips);
  EXPECT_NE(b.info.description.find(std::to_string(events) + " board slips"), std::string::npos);
}

TEST(BoardSlipTest, RejectsBadOptions) {
  TerrainOptions o;
  std::string why;
  o.board_slip_rate_hz = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("board_slip_rate_hz"), std::string::npos) << why;
  o = TerrainOptions();
  o.min_board_slip_duration_s = 0.9;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("board_slip_duration_s"), std::string::npos) << why;
  o = TerrainOptions();
  o.min_board_slip_speed_mps = o.max_board_slip_speed_mps = 0.0;  // a scale of 0
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_board_slip_speed_mps"), std::string::npos) << why;
  o = TerrainOptions();
  o.board_slip_max_angle_rad = 4.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("board_slip_max_angle_rad"), std::string::npos) << why;
}

}  // namespace
}  // namespace vikd::sim
