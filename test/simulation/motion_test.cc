#include "vikd/simulation/motion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "vikd/core/so3.h"

namespace vikd::sim {
namespace {

// Smooth analytic angles for the Euler kinematics check.
Jet2 Angle(double t, double a, double w, double p) {
  return Jet2(a * std::sin(w * t + p), a * w * std::cos(w * t + p),
              -a * w * w * std::sin(w * t + p));
}

TEST(EulerZyxKinematicsTest, BodyRateAndAccelerationMatchNumericDerivatives) {
  auto rot = [](double t, Eigen::Vector3d* w, Eigen::Vector3d* a) {
    Eigen::Matrix3d R;
    Eigen::Vector3d w_, a_;
    EulerZyxKinematics(Angle(t, 2.0, 0.7, 0.1), Angle(t, 0.4, 3.1, 0.5), Angle(t, 0.3, 5.3, 1.0),
                       &R, w ? w : &w_, a ? a : &a_);
    return R;
  };
  const double h = 1e-6;
  for (double t = 0.0; t < 3.0; t += 0.173) {
    Eigen::Vector3d w, a;
    const Eigen::Matrix3d R = rot(t, &w, &a);
    // Ṙ = R [ω]×  ⇒  ω ≈ Log(R(t−h)ᵀ R(t+h)) / 2h.
    const Eigen::Vector3d w_num =
        so3::Log<double>(rot(t - h, nullptr, nullptr).transpose() * rot(t + h, nullptr, nullptr)) /
        (2 * h);
    EXPECT_LT((w - w_num).norm(), 1e-6) << t;
    Eigen::Vector3d wp, wm;
    rot(t + h, &wp, nullptr);
    rot(t - h, &wm, nullptr);
    EXPECT_LT((a - (wp - wm) / (2 * h)).norm(), 1e-4) << t;
    // Composition order: R = Rz(ψ) Ry(θ) Rx(φ).
    const Eigen::Matrix3d R_ref =
        (Eigen::AngleAxisd(Angle(t, 2.0, 0.7, 0.1).v, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(Angle(t, 0.4, 3.1, 0.5).v, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(Angle(t, 0.3, 5.3, 1.0).v, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    EXPECT_LT((R - R_ref).norm(), 1e-14);
  }
}

ScenarioOptions LabOptions(uint32_t seed, double duration) {
  ScenarioOptions o;
  o.scenario = Scenario::kFlat;
  o.duration_s = duration;
  o.seed = seed;
  return o;
}

TEST(PlanMotionTest, StaysInTheRoomWithinSpeedLimitsAndVariesTheCommands) {
  int stops = 0, kinds_seen = 0;
  bool seen[7] = {false};
  for (uint32_t seed = 1; seed <= 4; ++seed) {
    const ScenarioOptions o = LabOptions(seed, 300.0);
    Random rng(seed, 0);
    const MotionPlan plan = PlanMotion(o, nullptr, &rng);
    ASSERT_GT(plan.size(), 100);
    for (int k = 0; k < plan.size(); ++k) {
      const Eigen::Vector3d& p = plan.pose[k];
      // The robot turns back at the margin; it may overshoot a little but never reaches a wall.
      EXPECT_LT(std::abs(p.x()), 0.5 * o.motion.room_length_m - 0.5) << "seed " << seed;
      EXPECT_LT(std::abs(p.y()), 0.5 * o.motion.room_width_m - 0.5) << "seed " << seed;
      EXPECT_LE(plan.twist[k].head<2>().norm(), o.motion.max_speed_mps + 1e-9);
      EXPECT_LE(std::abs(plan.twist[k].z()), o.motion.max_yaw_rate_radps + 1e-9);
      if (k > 0) {
        const double dv = (plan.twist[k] - plan.twist[k - 1]).head<2>().norm() / plan.dt;
        EXPECT_LE(dv, o.motion.linear_acceleration_mps2 + 1e-6);
      }
    }
    for (const CommandSegment& s : plan.segments) {
      seen[static_cast<int>(s.type)] = true;
      if (s.type == SegmentType::kStop) ++stops;
    }
    // Initial standstill: exactly still from the start until initial_stand_s.
    ASSERT_FALSE(plan.stands.empty());
    EXPECT_LE(plan.stands[0].t_start, plan.t0);
    EXPECT_DOUBLE_EQ(plan.stands[0].t_end, o.motion.initial_stand_s);
    for (const StandWindow& w : plan.stands) {
      const int a = static_cast<int>(std::ceil((w.t_start - plan.t0) / plan.dt));
      const int b =
          std::min(plan.size() - 1, static_cast<int>(std::floor((w.t_end - plan.t0) / plan.dt)));
      for (int k = std::max(0, a - 3); k <= b; ++k) {
        EXPECT_EQ(plan.pose[k], plan.pose[std::max(0, a - 3)]);
        EXPECT_TRUE(plan.twist[k].isZero(0.0));
      }
    }
    // Final standstill reaches the end of the sequence.
    EXPECT_GE(plan.stands.back().t_end, o.duration_s);
  }
  for (bool s : seen) kinds_seen += s ? 1 : 0;
  EXPECT_GE(kinds_seen, 6) << "forward, turn, sideways, backward, diagonal, stop (+return)";
  EXPECT_GT(stops, 4);
}

TEST(PlanMotionTest, MineFollowsTheRouteForHundredsOfMetres) {
  ScenarioOptions o;
  o.scenario = Scenario::kMine;
  o.duration_s = 600.0;
  o.seed = 3;
  Random rng_route(3, 1), rng(3, 2);
  const MineRoute route = GenerateMineRoute(o.terrain, 700.0, &rng_route);
  EXPECT_GE(route.Length(), 700.0);
  const MotionPlan plan = PlanMotion(o, &route, &rng);
  double distance = 0.0, worst = -1e9;  // largest (distance to the centre line − half width)
  int hint = 0;
  for (int k = 1; k < plan.size(); ++k) {
    distance += (plan.pose[k] - plan.pose[k - 1]).head<2>().norm();
    int seg = 0;
    const double s = route.Project(plan.pose[k].head<2>(), &seg, -1);
    hint = seg;
    const double off = (route.PointAt(s) - plan.pose[k].head<2>()).norm();
    worst = std::max(worst, off - 0.5 * route.segments[seg].width);
  }
  (void)hint;
  EXPECT_GT(distance, 200.0);
  EXPECT_LT(worst, -0.3) << "the robot comes within " << -worst << " m of a wall";
}

}  // namespace
}  // namespace vikd::sim
