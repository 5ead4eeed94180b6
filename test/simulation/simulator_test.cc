#include "vikd/simulation/simulator.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "sample_quantile.h"
#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/core/so3.h"
#include "vikd/io/sequence.h"
#include "vikd/robot/robot_model.h"
#include "vikd/simulation/renderer.h"
#include "vikd/vision/camera_model.h"

namespace vikd::sim {
namespace {

namespace fs = std::filesystem;

std::string Urdf() { return vikd::testing::SourcePath("data/robots/anymal_c_class.urdf"); }

SimulatorOptions Options(Scenario scenario, double duration, uint32_t seed, bool noise) {
  SimulatorOptions o;
  o.urdf = Urdf();
  o.scenario.scenario = scenario;
  o.scenario.duration_s = duration;
  o.scenario.seed = seed;
  if (!noise) {
    o.sensors = SensorOptions::NoiseFree();
    o.output.round = false;
  }
  return o;
}

RobotModel Robot(const Sequence& seq) {
  return RobotModel::FromUrdfFile(Urdf(), seq.calibration.robot.base_frame,
                                  seq.calibration.robot.feet);
}

// Foot position in W from joint angles and the ground-truth base pose.
Eigen::Vector3d FootInWorld(const RobotModel& robot, const JointTable& table,
                            const JointIndexMap& map, int leg, size_t k,
                            const GroundTruthState& gt) {
  const Eigen::VectorXd q = RobotModel::LegVector(map, leg, table.samples[k].q);
  return gt.p_W + gt.q_W * robot.FootPosition(leg, q);
}

// ---------------------------------------------------------------------------------------------
// IMU consistency

struct NavError {
  double position_m = 0.0;
  double rotation_rad = 0.0;
};

// Integrates the IMU from the ground-truth state at sample `k0` for `n` samples and returns the
// final error against the ground truth of the IMU frame. rk4: classical RK4 over pairs of
// samples (h = 2 dt, the middle sample as the midpoint); otherwise the trapezoid/midpoint
// scheme at the IMU rate.
NavError IntegrateImu(const SimulationResult& r, size_t k0, size_t n, bool rk4) {
  const Sequence& seq = r.sequence;
  const Eigen::Matrix3d R_B_I = r.truth.T_B_I.linear();
  const Eigen::Vector3d p_B_I = r.truth.T_B_I.translation();
  const Eigen::Vector3d g(0, 0, -kGravity);
  auto imu_state = [&](size_t k, Eigen::Vector3d* p, Eigen::Quaterniond* q, Eigen::Vector3d* v) {
    const GroundTruthState& gt = seq.groundtruth[k];
    const BaseState st = r.truth.gait.base.Evaluate(ToSeconds(gt.t_ns));
    *p = gt.p_W + gt.q_W * p_B_I;
    *q = gt.q_W * Eigen::Quaterniond(R_B_I);
    *v = gt.v_W + gt.q_W * st.omega_B.cross(p_B_I);
  };
  Eigen::Vector3d p, v;
  Eigen::Quaterniond q;
  imu_state(k0, &p, &q, &v);
  const double dt = DeltaSeconds(seq.imu[0].t_ns, seq.imu[1].t_ns);
  auto deriv = [&](const Eigen::Quaterniond& qq, const Eigen::Vector3d& vv, size_t k,
                   Eigen::Quaterniond* dq, Eigen::Vector3d* dv, Eigen::Vector3d* dp) {
    const Eigen::Vector3d w = seq.imu[k].gyro - seq.groundtruth[k].b_g;
    const Eigen::Vector3d a = seq.imu[k].accel - seq.groundtruth[k].b_a;
    dq->coeffs() = (qq * Eigen::Quaterniond(0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z())).coeffs();
    *dv = qq * a + g;
    *dp = vv;
  };
  if (rk4) {
    for (size_t k = k0; k + 2 <= k0 + n; k += 2) {
      const double h = 2 * dt;
      Eigen::Quaterniond q1, q2, q3, q4, qt;
      Eigen::Vector3d v1, v2, v3, v4, p1, p2, p3, p4;
      deriv(q, v, k, &q1, &v1, &p1);
      qt.coeffs() = q.coeffs() + 0.5 * h * q1.coeffs();
      deriv(qt, v + 0.5 * h * v1, k + 1, &q2, &v2, &p2);
      qt.coeffs() = q.coeffs() + 0.5 * h * q2.coeffs();
      deriv(qt, v + 0.5 * h * v2, k + 1, &q3, &v3, &p3);
      qt.coeffs() = q.coeffs() + h * q3.coeffs();
      deriv(qt, v + h * v3, k + 2, &q4, &v4, &p4);
      q.coeffs() += h / 6 * (q1.coeffs() + 2 * q2.coeffs() + 2 * q3.coeffs() + q4.coeffs());
      q.normalize();
      p += h / 6 * (p1 + 2 * p2 + 2 * p3 + p4);
      v += h / 6 * (v1 + 2 * v2 + 2 * v3 + v4);
    }
  } else {
    for (size_t k = k0; k < k0 + n; ++k) {
      const Eigen::Vector3d w0 = seq.imu[k].gyro - seq.groundtruth[k].b_g;
      const Eigen::Vector3d w1 = seq.imu[k + 1].gyro - seq.groundtruth[k + 1].b_g;
      const Eigen::Quaterniond q_next =
          (q * so3::ExpQuat<double>(0.5 * (w0 + w1) * dt)).normalized();
      const Eigen::Vector3d a0 = q * (seq.imu[k].accel - seq.groundtruth[k].b_a) + g;
      const Eigen::Vector3d a1 = q_next * (seq.imu[k + 1].accel - seq.groundtruth[k + 1].b_a) + g;
      p += v * dt + (2.0 * a0 + a1) / 6.0 * dt * dt;  // exact for linearly varying acceleration
      v += 0.5 * (a0 + a1) * dt;
      q = q_next;
    }
  }
  Eigen::Vector3d p_ref, v_ref;
  Eigen::Quaterniond q_ref;
  imu_state(k0 + n, &p_ref, &q_ref, &v_ref);
  NavError e;
  e.position_m = (p - p_ref).norm();
  e.rotation_rad = q.angularDistance(q_ref);
  return e;
}

TEST(SimulatorTest, NoiseFreeImuIntegratesToTheGroundTruth) {
  // Slippery with board slips (board_slip.h): the IMU must feel the slides exactly.
  for (Scenario scenario : {Scenario::kFlat, Scenario::kObstacle, Scenario::kSlippery}) {
    SimulatorOptions o = Options(scenario, 32.0, 7, /*noise=*/false);
    o.sensors.camera.enabled = false;
    if (scenario == Scenario::kSlippery) o.scenario.terrain.board_slip_rate_hz = 2.0;
    const SimulationResult r = Simulate(o);
    if (scenario == Scenario::kSlippery) {
      ASSERT_GE(r.truth.stats.num_board_slips, 3);
    }
    ASSERT_EQ(r.truth.stats.ik_failures, 0);
    EXPECT_GT(r.truth.stats.distance_m, 5.0);
    // The IMU is off the base origin: the lever-arm terms matter.
    ASSERT_GT(r.truth.T_B_I.translation().norm(), 0.05);
    for (size_t k0 : {size_t{0}, size_t{400 * 20}}) {
      const NavError rk4 = IntegrateImu(r, k0, 4000, true);
      const NavError mid = IntegrateImu(r, k0, 4000, false);
      EXPECT_LT(rk4.position_m, 1e-3) << ScenarioName(scenario) << " from sample " << k0;
      EXPECT_LT(rk4.rotation_rad, 1e-5);
      // The 400 Hz trapezoid/midpoint scheme is also enough for the 1 mm bound (1.5 mm with
      // board slips, whose acceleration changes faster than the gait's).
      const double mid_bound = scenario == Scenario::kSlippery ? 1.5e-3 : 1e-3;
      EXPECT_LT(mid.position_m, mid_bound) << ScenarioName(scenario) << " from sample " << k0;
      RecordProperty(std::string(ScenarioName(scenario)) + "_rk4_mm_" + std::to_string(k0),
                     std::to_string(rk4.position_m * 1e3));
      RecordProperty(std::string(ScenarioName(scenario)) + "_mid_mm_" + std::to_string(k0),
                     std::to_string(mid.position_m * 1e3));
    }
  }
}

TEST(SimulatorTest, GroundTruthDerivativesAreConsistent) {
  SimulatorOptions o = Options(Scenario::kObstacle, 20.0, 3, false);
  o.sensors.camera.enabled = false;
  const SimulationResult r = Simulate(o);
  const BaseTrajectory& base = r.truth.gait.base;
  const double h = 1e-5;
  for (double t = 0.5; t < 19.5; t += 0.377) {
    const BaseState s = base.Evaluate(t), sp = base.Evaluate(t + h), sm = base.Evaluate(t - h);
    EXPECT_LT((s.v_W_B - (sp.p_W_B - sm.p_W_B) / (2 * h)).norm(), 1e-7);
    EXPECT_LT((s.a_W_B - (sp.v_W_B - sm.v_W_B) / (2 * h)).norm(), 1e-5);
    const Eigen::Vector3d w_num = so3::Log<double>(sm.R_W_B.transpose() * sp.R_W_B) / (2 * h);
    EXPECT_LT((s.omega_B - w_num).norm(), 1e-7);
    EXPECT_LT((s.alpha_B - (sp.omega_B - sm.omega_B) / (2 * h)).norm(), 1e-5);
  }
  // C2: acceleration continuous across the spline knots.
  for (int k = 10; k < 300; k += 7) {
    const double t = r.truth.plan.KnotTime(k);
    EXPECT_LT((base.Evaluate(t + 1e-9).a_W_B - base.Evaluate(t - 1e-9).a_W_B).norm(), 1e-5);
  }
}

// ---------------------------------------------------------------------------------------------
// Feet and joints

// Contiguous stance runs [a, b] of one leg from the per-sample truth flags.
std::vector<std::pair<size_t, size_t>> StanceRuns(const std::vector<uint8_t>& flags) {
  std::vector<std::pair<size_t, size_t>> runs;
  for (size_t k = 0; k < flags.size();) {
    if (!flags[k]) {
      ++k;
      continue;
    }
    size_t e = k;
    while (e + 1 < flags.size() && flags[e + 1]) ++e;
    runs.emplace_back(k, e);
    k = e + 1;
  }
  return runs;
}

TEST(SimulatorTest, StanceFeetStayFixedOnFlatGroundAndJointRatesMatchAngles) {
  SimulatorOptions o = Options(Scenario::kFlat, 20.0, 11, false);
  o.sensors.camera.enabled = false;
  const SimulationResult r = Simulate(o);
  const Sequence& seq = r.sequence;
  const RobotModel robot = Robot(seq);
  const JointIndexMap map = robot.MapJoints(seq.joints.names);
  ASSERT_EQ(r.truth.stats.ik_failures, 0);
  EXPECT_LT(r.truth.stats.max_ik_error_m, 1e-9);
  double worst = 0.0;
  int stances = 0;
  for (int leg = 0; leg < robot.NumLegs(); ++leg) {
    for (const auto& [a, b] : StanceRuns(r.truth.in_stance[leg])) {
      const Eigen::Vector3d p0 = FootInWorld(robot, seq.joints, map, leg, a, seq.groundtruth[a]);
      EXPECT_NEAR(p0.z(), 0.0, 1e-6);  // on the floor
      for (size_t k = a; k <= b; ++k) {
        worst = std::max(
            worst, (FootInWorld(robot, seq.joints, map, leg, k, seq.groundtruth[k]) - p0).norm());
      }
      ++stances;
    }
  }
  EXPECT_GT(stances, 4 * 20);
  EXPECT_LT(worst, 1e-6);
  EXPECT_TRUE(seq.events.empty());

  // Joint rates: J(q)·dq equals the foot velocity in B, and agree with differenced angles.
  const double dt = 1.0 / o.sensors.imu.rate_hz;
  double worst_rate = 0.0, worst_diff = 0.0;
  for (size_t k = 1; k + 1 < seq.joints.samples.size(); k += 3) {
    for (int leg = 0; leg < robot.NumLegs(); ++leg) {
      const Eigen::VectorXd q = RobotModel::LegVector(map, leg, seq.joints.samples[k].q);
      const Eigen::VectorXd dq = RobotModel::LegVector(map, leg, seq.joints.samples[k].dq);
      const Eigen::VectorXd qp = RobotModel::LegVector(map, leg, seq.joints.samples[k + 1].q);
      const Eigen::VectorXd qm = RobotModel::LegVector(map, leg, seq.joints.samples[k - 1].q);
      worst_diff = std::max(worst_diff, ((qp - qm) / (2 * dt) - dq).cwiseAbs().maxCoeff());
      Eigen::Matrix<double, 3, Eigen::Dynamic> J;
      const Eigen::Vector3d p_B = robot.FootPosition(leg, q, &J);
      const BaseState st = r.truth.gait.base.Evaluate(ToSeconds(seq.joints.samples[k].t_ns));
      const Eigen::Vector3d v_B =
          st.R_W_B.transpose() * (r.truth.feet_v_W[leg][k] - st.v_W_B) - st.omega_B.cross(p_B);
      worst_rate = std::max(worst_rate, (J * dq - v_B).norm());
    }
  }
  EXPECT_LT(worst_rate, 1e-9);
  EXPECT_LT(worst_diff, 0.05);  // O(dt²) of central differences of smooth joint trajectories
}

TEST(SimulatorTest, QuasiStaticTorquesCarryTheBase) {
  SimulatorOptions o = Options(Scenario::kFlat, 12.0, 4, false);
  o.sensors.camera.enabled = false;
  o.sensors.joints.torques = true;
  const SimulationResult r = Simulate(o);
  const Sequence& seq = r.sequence;
  ASSERT_TRUE(seq.joints.has_torque);
  const RobotModel robot = Robot(seq);
  const JointIndexMap map = robot.MapJoints(seq.joints.names);
  for (size_t k = 0; k < seq.joints.samples.size(); k += 97) {
    // Sum of the stance feet's ground reaction forces F = −J⁻ᵀ τ equals m (a − g) in B.
    Eigen::Vector3d total = Eigen::Vector3d::Zero();
    for (int leg = 0; leg < robot.NumLegs(); ++leg) {
      const Eigen::VectorXd q = RobotModel::LegVector(map, leg, seq.joints.samples[k].q);
      const Eigen::VectorXd tau = RobotModel::LegVector(map, leg, seq.joints.samples[k].tau);
      Eigen::Matrix<double, 3, Eigen::Dynamic> J;
      robot.FootPosition(leg, q, &J);
      if (!r.truth.in_stance[leg][k]) {
        EXPECT_LT(tau.norm(), 1e-12);
        continue;
      }
      total += -(J.transpose()).colPivHouseholderQr().solve(tau);
    }
    const BaseState st = r.truth.gait.base.Evaluate(ToSeconds(seq.joints.samples[k].t_ns));
    const Eigen::Vector3d expected =
        st.R_W_B.transpose() *
        (o.sensors.joints.robot_mass_kg * (st.a_W_B + kGravity * Eigen::Vector3d::UnitZ()));
    EXPECT_LT((total - expected).norm(), 1e-6 * expected.norm()) << k;
  }
}

// Max foot speed and displacement of one stance from FK + ground truth.
struct StanceMotion {
  double max_speed = 0.0;
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
  double max_deviation_before = 0.0;  // before the event starts
};

StanceMotion MeasureStance(const RobotModel& robot, const Sequence& seq, const JointIndexMap& map,
                           int leg, size_t a, size_t b, Timestamp event_start) {
  StanceMotion m;
  const double dt = DeltaSeconds(seq.imu[0].t_ns, seq.imu[1].t_ns);
  const Eigen::Vector3d p0 = FootInWorld(robot, seq.joints, map, leg, a, seq.groundtruth[a]);
  for (size_t k = a; k <= b; ++k) {
    const Eigen::Vector3d p = FootInWorld(robot, seq.joints, map, leg, k, seq.groundtruth[k]);
    if (seq.groundtruth[k].t_ns <= event_start) {
      m.max_deviation_before = std::max(m.max_deviation_before, (p - p0).norm());
    }
    if (k > a && k < b) {
      const Eigen::Vector3d pp =
          FootInWorld(robot, seq.joints, map, leg, k + 1, seq.groundtruth[k + 1]);
      const Eigen::Vector3d pm =
          FootInWorld(robot, seq.joints, map, leg, k - 1, seq.groundtruth[k - 1]);
      m.max_speed = std::max(m.max_speed, (pp - pm).norm() / (2 * dt));
    }
    m.displacement = p - p0;
  }
  return m;
}

void CheckPerturbations(Scenario scenario, const std::string& type) {
  SimulatorOptions o = Options(scenario, 40.0, 5, false);
  o.sensors.camera.enabled = false;
  const SimulationResult r = Simulate(o);
  const Sequence& seq = r.sequence;
  const RobotModel robot = Robot(seq);
  const JointIndexMap map = robot.MapJoints(seq.joints.names);
  const TerrainOptions& to = o.scenario.terrain;
  ASSERT_EQ(r.truth.stats.ik_failures, 0);
  ASSERT_GT(seq.events.size(), 10u) << ScenarioName(scenario);
  std::map<std::string, int> foot_index;
  for (int l = 0; l < robot.NumLegs(); ++l) foot_index[robot.FootNames()[l]] = l;
  const TerrainType patch_type = type == "slip" ? TerrainType::kSlippery : TerrainType::kSoft;
  for (const FootEvent& e : seq.events) EXPECT_EQ(e.type, type);

  int checked_events = 0, rigid_stances = 0, sheared = 0;
  for (int leg = 0; leg < robot.NumLegs(); ++leg) {
    for (const auto& [a, b] : StanceRuns(r.truth.in_stance[leg])) {
      const Timestamp ta = seq.groundtruth[a].t_ns, tb = seq.groundtruth[b].t_ns;
      const FootEvent* event = nullptr;
      for (const FootEvent& e : seq.events) {
        if (foot_index[e.foot] == leg && e.t_start_ns <= tb && e.t_end_ns >= ta - 2500000) {
          event = &e;
        }
      }
      const StanceMotion m =
          MeasureStance(robot, seq, map, leg, a, b, event ? event->t_start_ns : tb);
      if (event == nullptr) {
        // No event: the foot does not move in W.
        EXPECT_LT(m.displacement.norm(), 1e-6);
        EXPECT_LT(m.max_speed, 1e-3);
        ++rigid_stances;
        continue;
      }
      ++checked_events;
      // The stance of the schedule (its exact foothold) that this run belongs to.
      const Stance* stance = nullptr;
      for (const Stance& s : r.truth.gait.schedules[leg].stances) {
        if (s.t_td <= ToSeconds(ta) + 1e-9 && s.t_lo >= ToSeconds(tb) - 1e-9) stance = &s;
      }
      ASSERT_NE(stance, nullptr);
      const Eigen::Vector3d moved =
          FootInWorld(robot, seq.joints, map, leg, b, seq.groundtruth[b]) - stance->foothold_W;
      const Eigen::Vector3d foot = r.truth.feet_W[leg][a];
      const TerrainType where = r.truth.scene.terrain.TypeAt(foot.head<2>());
      EXPECT_EQ(where, patch_type) << "event outside its patch at " << foot.transpose();
      EXPECT_LT(m.max_deviation_before, 1e-6);
      const double duration = DeltaSeconds(event->t_start_ns, event->t_end_ns);
      if (type == "slip") {
        EXPECT_GE(event->magnitude, to.min_slip_speed_mps);
        EXPECT_LE(event->magnitude, to.max_slip_speed_mps);
        EXPECT_GE(duration, to.min_slip_duration_s - 1e-6);
        EXPECT_LE(duration, to.max_slip_duration_s + 1e-6);
        // Peak speed as specified (sampling + differencing cost ~1 %), displacement v_p T / 2.
        EXPECT_NEAR(m.max_speed, event->magnitude, 0.03 * event->magnitude);
        EXPECT_NEAR(moved.head<2>().norm(), 0.5 * event->magnitude * duration, 1e-6);
        EXPECT_LT(std::abs(moved.z()), 1e-6);
      } else {
        EXPECT_GE(event->magnitude, to.min_sink_m);
        EXPECT_LE(event->magnitude, to.max_sink_m);
        EXPECT_NEAR(moved.z(), -event->magnitude, 1e-6);
        // Soil shear: soft_shear_ratio x depth against the travel direction (or none at rest).
        const double shear = stance->sink.shear.norm();
        EXPECT_TRUE(shear < 1e-12 ||
                    std::abs(shear - to.soft_shear_ratio * event->magnitude) < 1e-9);
        EXPECT_LT((moved.head<2>() - stance->sink.shear).norm(), 1e-6);
        sheared += shear > 0.0 ? 1 : 0;
      }
    }
  }
  EXPECT_EQ(checked_events, static_cast<int>(seq.events.size()));
  EXPECT_GT(rigid_stances, checked_events) << "the scenario mixes rigid and perturbed stretches";
  if (type == "sink") {
    EXPECT_GT(sheared, checked_events / 2) << "walking sinks also shear";
  }
  // terrain.csv marks the patch stretches.
  double patch_time = 0.0;
  for (const TerrainInterval& ti : seq.terrain) {
    if (ti.terrain == TerrainName(patch_type)) {
      patch_time += DeltaSeconds(ti.t_start_ns, ti.t_end_ns);
    }
    for (const FootEvent& e : seq.events) {
      if (e.t_start_ns >= ti.t_start_ns && e.t_start_ns < ti.t_end_ns) {
        EXPECT_EQ(ti.terrain, TerrainName(patch_type))
            << "event in a '" << ti.terrain << "' stretch";
      }
    }
  }
  EXPECT_GT(patch_time, 2.0);
  EXPECT_LT(patch_time, 0.9 * o.scenario.duration_s);
}

TEST(SimulatorTest, SlipsHappenOnlyOnSlipperyPatchesWithTheSpecifiedSpeeds) {
  CheckPerturbations(Scenario::kSlippery, "slip");
}

TEST(SimulatorTest, SinksHappenOnlyOnSoftPatchesWithTheSpecifiedDepths) {
  CheckPerturbations(Scenario::kSoft, "sink");
}

TEST(SimulatorTest, ObstacleCourseChangesTheElevationWithoutFootEvents) {
  SimulatorOptions o = Options(Scenario::kObstacle, 60.0, 2, false);
  o.sensors.camera.enabled = false;
  const SimulationResult r = Simulate(o);
  EXPECT_TRUE(r.sequence.events.empty());
  EXPECT_EQ(r.truth.stats.ik_failures, 0);
  double z_min = 1e9, z_max = -1e9;
  for (const GroundTruthState& g : r.sequence.groundtruth) {
    z_min = std::min(z_min, g.p_W.z());
    z_max = std::max(z_max, g.p_W.z());
  }
  EXPECT_GT(z_max - z_min, 0.08);
  EXPECT_LE(r.truth.stats.max_height_m, o.scenario.terrain.max_elevation_m + 1e-9);
  EXPECT_GE(r.truth.stats.min_height_m, -o.scenario.terrain.max_elevation_m - 1e-9);
  bool ramp_or_step = false;
  for (const TerrainInterval& ti : r.sequence.terrain) {
    ramp_or_step |= ti.terrain == "ramp" || ti.terrain == "step";
  }
  EXPECT_TRUE(ramp_or_step);
  // Feet on obstacles stand on the ground under them.
  const Sequence& seq = r.sequence;
  for (int leg = 0; leg < 4; ++leg) {
    for (const auto& [a, b] : StanceRuns(r.truth.in_stance[leg])) {
      const Eigen::Vector3d p = r.truth.feet_W[leg][(a + b) / 2];
      EXPECT_NEAR(p.z(), r.truth.scene.terrain.Height(p.head<2>()), 1e-9);
    }
  }
  (void)seq;
}

// ---------------------------------------------------------------------------------------------
// Gait variety

TEST(SimulatorTest, GaitFrequencyAndSpeedVaryWithinTheirRanges) {
  std::vector<double> freqs;
  for (uint32_t seed : {1u, 2u, 3u}) {
    SimulatorOptions o = Options(Scenario::kFlat, 60.0, seed, true);
    o.sensors.camera.enabled = false;
    const SimulationResult r = Simulate(o);
    const LegSchedule& lf = r.truth.gait.schedules[0];
    int moving_cycles = 0;
    double min_f = 1e9, max_f = 0.0;
    auto near_stand = [&](double t) {
      for (const StandWindow& w : r.truth.gait.stands) {
        if (t > w.t_start - o.scenario.motion.gait_ramp_s - 1.5 &&
            t < w.t_end + o.scenario.motion.gait_ramp_s + 1.5) {
          return true;
        }
      }
      return false;
    };
    for (size_t i = 1; i + 1 < lf.stances.size(); ++i) {
      const double T = lf.stances[i + 1].t_td - lf.stances[i].t_td;
      if (near_stand(lf.stances[i].t_td) || near_stand(lf.stances[i + 1].t_td)) continue;
      const double f = 1.0 / T;
      min_f = std::min(min_f, f);
      max_f = std::max(max_f, f);
      ++moving_cycles;
    }
    ASSERT_GT(moving_cycles, 30);
    EXPECT_GE(min_f, 0.9 * o.scenario.gait.min_step_frequency_hz);
    EXPECT_LE(max_f, 3.0 * 1.1);
    EXPECT_GT(max_f - min_f, 0.2) << "the step frequency should vary over time";
    freqs.push_back(min_f);
    EXPECT_GT(r.truth.stats.max_speed_mps, 0.4);
    EXPECT_LE(r.truth.stats.max_speed_mps, 1.0 + 1e-9);
    EXPECT_GE(r.truth.stats.num_stands, 2);
    // Trot: diagonal pairs touch down together (LF with RH), the other pair half a cycle later.
    const LegSchedule& rh = r.truth.gait.schedules[3];
    const double dphase = rh.stances[5].phase_td - lf.stances[5].phase_td;
    EXPECT_NEAR(dphase - std::round(dphase), 0.0, 0.05);
    const LegSchedule& rf = r.truth.gait.schedules[1];
    const double dphase_rf = rf.stances[5].phase_td - lf.stances[5].phase_td;
    EXPECT_NEAR(std::abs(dphase_rf - std::round(dphase_rf)), 0.5, 0.05);
  }
  EXPECT_NE(freqs[0], freqs[1]);
}

// The cadence and the vertical bounce grow with the speed (docs/simulator.md, "Speed
// dependence"), as on a real robot, so that one second of IMU data carries speed information.
TEST(SimulatorTest, CadenceAndBounceGrowWithSpeed) {
  SimulatorOptions o = Options(Scenario::kFlat, 120.0, 5, false);
  o.sensors.camera.enabled = false;
  const SimulationResult r = Simulate(o);
  const LegSchedule& lf = r.truth.gait.schedules[0];
  double slow_f = 0.0, fast_f = 0.0;
  int slow_n = 0, fast_n = 0;
  std::vector<double> speeds, freqs;
  for (size_t i = 1; i + 1 < lf.stances.size(); ++i) {
    const double t0 = lf.stances[i].t_td, t1 = lf.stances[i + 1].t_td;
    if (t0 < 3.0 || t1 > o.scenario.duration_s - 2.0) continue;
    bool standing = false;
    for (const StandWindow& w : r.truth.gait.stands) {
      if (t1 > w.t_start - 1.0 && t0 < w.t_end + 1.0) standing = true;
    }
    if (standing) continue;
    const BaseState a = r.truth.gait.base.Evaluate(t0), b = r.truth.gait.base.Evaluate(t1);
    const double speed = (b.p_W_B - a.p_W_B).head<2>().norm() / (t1 - t0);
    const double f = 1.0 / (t1 - t0);
    speeds.push_back(speed);
    freqs.push_back(f);
    if (speed < 0.2) slow_f += f, ++slow_n;
    if (speed > 0.6) fast_f += f, ++fast_n;
  }
  ASSERT_GT(slow_n, 5);
  ASSERT_GT(fast_n, 5);
  // Measured 0.25 Hz on seed 5 (slow cycles include turns, whose hip speed counts ωz·r_hip,
  // and the 2.2 Hz cap compresses the fast end).
  EXPECT_GT(fast_f / fast_n - slow_f / slow_n, 0.15) << "cadence should rise with speed";
  // Correlation of cadence and speed over all moving cycles.
  const double n = speeds.size();
  double ms = 0, mf = 0;
  for (size_t i = 0; i < speeds.size(); ++i) ms += speeds[i] / n, mf += freqs[i] / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (size_t i = 0; i < speeds.size(); ++i) {
    sxy += (speeds[i] - ms) * (freqs[i] - mf);
    sxx += (speeds[i] - ms) * (speeds[i] - ms);
    syy += (freqs[i] - mf) * (freqs[i] - mf);
  }
  EXPECT_GT(sxy / std::sqrt(sxx * syy), 0.6);
  // Bounce: the peak-to-peak vertical acceleration over a cycle is larger when fast.
  double slow_a = 0.0, fast_a = 0.0;
  slow_n = fast_n = 0;
  for (size_t i = 1; i + 1 < lf.stances.size(); ++i) {
    const double t0 = lf.stances[i].t_td, t1 = lf.stances[i + 1].t_td;
    if (t0 < 3.0 || t1 > o.scenario.duration_s - 2.0) continue;
    bool standing = false;
    for (const StandWindow& w : r.truth.gait.stands) {
      if (t1 > w.t_start - 1.0 && t0 < w.t_end + 1.0) standing = true;
    }
    if (standing) continue;
    double lo = 1e9, hi = -1e9;
    for (double t = t0; t < t1; t += 0.005) {
      const double az = r.truth.gait.base.Evaluate(t).a_W_B.z();
      lo = std::min(lo, az);
      hi = std::max(hi, az);
    }
    const BaseState a = r.truth.gait.base.Evaluate(t0), b = r.truth.gait.base.Evaluate(t1);
    const double speed = (b.p_W_B - a.p_W_B).head<2>().norm() / (t1 - t0);
    if (speed < 0.2) slow_a += hi - lo, ++slow_n;
    if (speed > 0.6) fast_a += hi - lo, ++fast_n;
  }
  EXPECT_GT(fast_a / fast_n, 1.5 * slow_a / slow_n) << "bounce should grow with speed";
}

// Residual RMS [Hz] of a straight-line fit of the cadence (gait cycles per s) to the hip speed
// s = |(vx, 1.4 vy)| + |ωz|·r_hip of the base (docs/simulator.md "Speed dependence"), both
// averaged over 1 s and sampled at 10 Hz over three sequences (flat, noise free, 60 s each);
// *slope is the fitted Hz per m/s. Only samples away from standstills and where s stays below
// 0.6 m/s within ±1.5 s count: there the clamp and the stride-length rule (which raises the
// cadence up to 1 s before and after fast walking) are inactive.
double CadenceResidualAfterSpeedFit(double base_spread_hz, double wander_hz, double* slope,
                                    double signature_variation = 1.0) {
  std::vector<double> speeds, freqs;
  for (uint32_t seed : {1u, 2u, 3u}) {
    SimulatorOptions o = Options(Scenario::kFlat, 60.0, seed, false);
    o.sensors.camera.enabled = false;
    o.scenario.gait.step_frequency_base_spread_hz = base_spread_hz;
    o.scenario.gait.step_frequency_wander_hz = wander_hz;
    o.scenario.gait.signature_variation = signature_variation;
    const SimulationResult r = Simulate(o);
    double hip_radius = 0.0;
    for (const LegInfo& leg : r.truth.gait.legs) {
      hip_radius = std::max(hip_radius, leg.nominal_B.head<2>().norm());
    }
    std::vector<double> t_k, s_k, f_k;
    for (double t = 1.0; t < o.scenario.duration_s - 1.0; t += 0.1) {
      // Averages over 1 s, so that the body oscillations (sway, surge) drop out.
      const BaseState a = r.truth.gait.base.Evaluate(t - 0.5);
      const BaseState b = r.truth.gait.base.Evaluate(t + 0.5);
      const Eigen::Vector2d v_H =
          Eigen::Rotation2Dd(-0.5 * (a.yaw + b.yaw)) *
          Eigen::Vector2d(b.p_W_B.x() - a.p_W_B.x(), b.p_W_B.y() - a.p_W_B.y());
      t_k.push_back(t);
      s_k.push_back(std::hypot(v_H.x(), 1.4 * v_H.y()) + std::abs(b.yaw - a.yaw) * hip_radius);
      f_k.push_back(b.phase - a.phase);
    }
    for (size_t k = 15; k + 15 < t_k.size(); ++k) {
      bool standing = false;
      for (const StandWindow& w : r.truth.gait.stands) {
        if (t_k[k] > w.t_start - 2.0 && t_k[k] < w.t_end + 2.0) standing = true;
      }
      if (standing) continue;
      if (*std::max_element(s_k.begin() + k - 15, s_k.begin() + k + 16) > 0.6) continue;
      speeds.push_back(s_k[k]);
      freqs.push_back(f_k[k]);
    }
  }
  EXPECT_GT(speeds.size(), 100u);
  const double n = speeds.size();
  double ms = 0, mf = 0;
  for (size_t i = 0; i < speeds.size(); ++i) ms += speeds[i] / n, mf += freqs[i] / n;
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < speeds.size(); ++i) {
    sxy += (speeds[i] - ms) * (freqs[i] - mf);
    sxx += (speeds[i] - ms) * (speeds[i] - ms);
  }
  *slope = sxy / sxx;
  double ss = 0;
  for (size_t i = 0; i < speeds.size(); ++i) {
    const double e = freqs[i] - mf - *slope * (speeds[i] - ms);
    ss += e * e;
  }
  return std::sqrt(ss / n);
}

// GaitOptions::step_frequency_base_spread_hz = step_frequency_wander_hz = 0 (vikd_simulate
// --step_frequency_base_spread_hz=0 --step_frequency_wander_hz=0) leave the cadence a function
// of the speed: what is left around the fit comes from turns (hip speed counts ωz·r_hip), the
// cadence low-pass and the stride-length rule, not from the per-sequence f0 and the wander.
// So does signature_variation = 0, which scales both to zero.
TEST(SimulatorTest, CadenceFollowsTheSpeedWithoutBaseSpreadAndWander) {
  double slope_default = 0.0, slope_fixed = 0.0;
  const double residual_default = CadenceResidualAfterSpeedFit(0.3, 0.15, &slope_default);
  const double residual_fixed = CadenceResidualAfterSpeedFit(0.0, 0.0, &slope_fixed);
  double slope_signature = 0.0;
  const double residual_signature = CadenceResidualAfterSpeedFit(0.3, 0.15, &slope_signature, 0.0);
  std::printf(
      "cadence residual after the speed fit: default %.3f Hz (slope %.2f), "
      "no spread/wander %.3f Hz (slope %.2f), signature_variation 0 %.3f Hz (slope %.2f)\n",
      residual_default, slope_default, residual_fixed, slope_fixed, residual_signature,
      slope_signature);
  EXPECT_LT(residual_signature, 0.4 * residual_default);
  // Measured 0.168 Hz (default) and 0.036 Hz (no spread/wander).
  EXPECT_LT(residual_fixed, 0.4 * residual_default);
  EXPECT_LT(residual_fixed, 0.07);
  EXPECT_GT(slope_fixed, 0.4);
}

// Fore-aft braking ratio of 1 s windows of steady walking: the stance-harmonic (2 per cycle)
// component of the heading-frame fore-aft acceleration, |A| / (ω·|v|), which is the braking
// ratio Δv / v of GaitOptions where the braking is the only motion at that harmonic. Returns
// the window values (noise free, flat, 60 s).
std::vector<double> BrakingRatios(uint32_t seed, double signature_variation) {
  SimulatorOptions o = Options(Scenario::kFlat, 60.0, seed, false);
  o.sensors.camera.enabled = false;
  o.scenario.gait.signature_variation = signature_variation;
  const SimulationResult r = Simulate(o);
  const BaseTrajectory& base = r.truth.gait.base;
  std::vector<double> ratios;
  for (double t0 = 2.0; t0 + 1.0 < o.scenario.duration_s - 1.0; t0 += 0.5) {
    bool standing = false;
    for (const StandWindow& w : r.truth.gait.stands) {
      if (t0 + 1.0 > w.t_start - 1.0 && t0 < w.t_end + 1.0) standing = true;
    }
    if (standing) continue;
    const BaseState a = base.Evaluate(t0), b = base.Evaluate(t0 + 1.0);
    const double yaw = 0.5 * (a.yaw + b.yaw);
    const Eigen::Vector2d v_H = Eigen::Rotation2Dd(-yaw) * (b.p_W_B - a.p_W_B).head<2>();
    if (std::abs(v_H.x()) < 0.3 || std::abs(v_H.y()) > 0.1 || std::abs(b.yaw - a.yaw) > 0.1) {
      continue;  // steady, nearly straight walking only
    }
    std::complex<double> sum = 0.0;
    const int n = 400;
    for (int k = 0; k < n; ++k) {
      const BaseState s = base.Evaluate(t0 + k / 400.0);
      const double ax = (Eigen::Rotation2Dd(-s.yaw) * s.a_W_B.head<2>()).x();
      sum += ax * std::polar(1.0, -2.0 * 2.0 * M_PI * s.phase);
    }
    const double omega = 2.0 * 2.0 * M_PI * (b.phase - a.phase);
    ratios.push_back(2.0 * std::abs(sum) / n / (omega * std::abs(v_H.x())));
  }
  return ratios;
}

using vikd::testing::Quantile;

// GaitOptions::signature_variation = 0 (vikd_simulate --gait_signature_variation=0) makes the
// braking a fixed fraction of the speed in every sequence, without the random-phase surge that
// masks it; 1 keeps the shipped spread (ratio 0.04–0.10 wandering, plus the random surge).
TEST(SimulatorTest, SignatureVariationZeroFixesTheBrakingRatio) {
  std::vector<double> fixed, randomized;
  for (uint32_t seed : {1u, 2u, 3u}) {
    for (double x : BrakingRatios(seed, 0.0)) fixed.push_back(x);
    for (double x : BrakingRatios(seed, 1.0)) randomized.push_back(x);
  }
  ASSERT_GT(fixed.size(), 20u);
  ASSERT_GT(randomized.size(), 20u);
  const double spread_fixed = Quantile(fixed, 0.9) - Quantile(fixed, 0.1);
  const double spread_randomized = Quantile(randomized, 0.9) - Quantile(randomized, 0.1);
  std::printf(
      "braking ratio, 10-90 %% range: variation 0: %.3f (median %.3f, %zu windows), "
      "1: %.3f (median %.3f, %zu windows)\n",
      spread_fixed, Quantile(fixed, 0.5), fixed.size(), spread_randomized,
      Quantile(randomized, 0.5), randomized.size());
  EXPECT_NEAR(Quantile(fixed, 0.5), 0.07, 0.015);     // the midpoint of [0.04, 0.10]
  EXPECT_LT(spread_fixed, 0.35 * spread_randomized);  // measured 0.021 against 0.091
}

// JointSimOptions::encoder_offset_rad adds one constant offset per joint (drawn on its own
// stream): the encoder readings differ from the default ones by a constant per joint of about
// that size, and nothing else in the sequence changes.
TEST(SimulatorTest, EncoderOffsetIsConstantPerJoint) {
  SimulatorOptions o = Options(Scenario::kFlat, 10.0, 5, true);
  o.sensors.camera.enabled = false;
  const SimulationResult plain = Simulate(o);
  o.sensors.joints.encoder_offset_rad = 0.01;
  const SimulationResult offset = Simulate(o);
  const auto& a = plain.sequence.joints.samples;
  const auto& b = offset.sequence.joints.samples;
  ASSERT_EQ(a.size(), b.size());
  const Eigen::VectorXd first = b[0].q - a[0].q;
  double max_change = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    max_change = std::max(max_change, (b[k].q - a[k].q - first).cwiseAbs().maxCoeff());
    ASSERT_EQ(b[k].dq, a[k].dq);
  }
  EXPECT_LT(max_change, 1.5e-4);  // at most two encoder quantization steps (4.8e-5 rad each)
  const double rms = std::sqrt(first.squaredNorm() / first.size());
  EXPECT_GT(rms, 0.004);
  EXPECT_LT(rms, 0.02);
  ASSERT_EQ(plain.sequence.imu.size(), offset.sequence.imu.size());
  for (size_t k = 0; k < plain.sequence.imu.size(); ++k) {
    ASSERT_EQ(plain.sequence.imu[k].accel, offset.sequence.imu[k].accel);
  }
  o.sensors.joints.encoder_offset_rad = 0.5;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("encoder_offset_rad"));
}

// JointSimOptions::foot_radius_m: a rounded foot rolls over its foothold. Everything but the
// legs stays the same; each stance starts on the planned foothold; the centre moves forward by
// r (Δφ × z) for the foot link's turn Δφ over the stance (rolling without slipping), so it
// travels a few per cent of the base's stance distance; and the feet move without jumps.
TEST(SimulatorTest, RoundedFeetRollOverTheirFootholds) {
  SimulatorOptions o = Options(Scenario::kFlat, 10.0, 5, false);
  o.sensors.camera.enabled = false;
  const SimulationResult plain = Simulate(o);
  const double r = 0.03;
  o.sensors.joints.foot_radius_m = r;
  const SimulationResult rolled = Simulate(o);
  ASSERT_EQ(plain.sequence.imu.size(), rolled.sequence.imu.size());
  for (size_t k = 0; k < plain.sequence.imu.size(); ++k) {
    ASSERT_EQ(plain.sequence.imu[k].accel, rolled.sequence.imu[k].accel);
    ASSERT_EQ(plain.sequence.groundtruth[k].p_W, rolled.sequence.groundtruth[k].p_W);
  }
  const RobotModel robot = Robot(rolled.sequence);
  const JointIndexMap map = robot.MapJoints(rolled.sequence.joints.names);
  const auto& gt = rolled.sequence.groundtruth;
  auto foot_R_W = [&](int leg, size_t k) {
    const Eigen::VectorXd q = RobotModel::LegVector(map, leg, rolled.truth.joints[k].q);
    return Eigen::Matrix3d(gt[k].q_W.toRotationMatrix() * robot.FootOrientation(leg, q));
  };
  double roll_along = 0.0, base_along = 0.0, geometry_error = 0.0, max_jump = 0.0;
  int stances = 0;
  for (int l = 0; l < robot.NumLegs(); ++l) {
    const auto& stance = rolled.truth.in_stance[l];
    const auto& c = rolled.truth.feet_W[l];
    const auto& c0 = plain.truth.feet_W[l];
    for (size_t k = 1; k < c.size(); ++k) {
      max_jump = std::max(max_jump, ((c[k] - c[k - 1]) - (c0[k] - c0[k - 1])).norm());
    }
    for (size_t a = 1; a < stance.size(); ++a) {
      if (!stance[a] || stance[a - 1]) continue;
      size_t b = a;
      while (b + 1 < stance.size() && stance[b + 1]) ++b;
      if (b + 1 == stance.size()) break;  // the last stance never lifts off
      EXPECT_LT((c[a] - c0[a]).norm(), 1e-12) << "touchdown off its foothold";
      const Eigen::AngleAxisd turn(foot_R_W(l, b) * foot_R_W(l, a).transpose());
      const Eigen::Vector3d expected =
          r * (turn.angle() * turn.axis()).cross(Eigen::Vector3d::UnitZ());
      const Eigen::Vector3d moved = c[b] - c[a];
      const Eigen::Vector3d base = gt[b].p_W - gt[a].p_W;
      const Eigen::Vector3d heading = base.normalized();
      roll_along += moved.dot(heading);
      base_along += base.norm();
      geometry_error += (moved - expected).norm();
      ++stances;
    }
  }
  ASSERT_GT(stances, 20);
  const double ratio = roll_along / base_along;
  std::cout << stances << " stances: the centre rolled " << roll_along << " m forward while the "
            << "base moved " << base_along << " m (" << 100 * ratio << " %); mean deviation from "
            << "r (Δφ × z) " << geometry_error / stances << " m; largest jump " << max_jump
            << " m\n";
  // About r over the ~0.5 m hip-to-foot distance.
  EXPECT_GT(ratio, 0.02);
  EXPECT_LT(ratio, 0.12);
  EXPECT_LT(geometry_error, 0.05 * roll_along);
  EXPECT_LT(max_jump, 5e-4);  // a step at liftoff or touchdown would be centimetres
  o.sensors.joints.foot_radius_m = 0.5;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("foot_radius_m"));
}

TEST(SimulatorTest, WalkGaitKeepsThreeFeetDown) {
  SimulatorOptions o = Options(Scenario::kFlat, 30.0, 4, false);
  o.scenario.gait.type = GaitType::kWalk;
  o.sensors.camera.enabled = false;
  const SimulationResult r = Simulate(o);
  EXPECT_EQ(r.truth.stats.ik_failures, 0);
  for (size_t k = 0; k < r.sequence.imu.size(); k += 5) {
    int down = 0;
    for (int leg = 0; leg < 4; ++leg) down += r.truth.in_stance[leg][k];
    EXPECT_GE(down, 3) << "at t = " << ToSeconds(r.sequence.imu[k].t_ns);
  }
  EXPECT_LE(r.truth.stats.max_speed_mps, 0.6 + 1e-9);
}

// ---------------------------------------------------------------------------------------------
// Sensors

TEST(SimulatorTest, ImuNoiseAndBiasFollowTheKalibrDensities) {
  SimulatorOptions o = Options(Scenario::kFlat, 10.0, 9, true);
  o.sensors.camera.enabled = false;
  o.output.round = false;
  const SimulationResult r = Simulate(o);
  const Sequence& seq = r.sequence;
  // Initial standstill (2 s): the gyro reads bias + white noise.
  const ImuSimOptions& io = o.sensors.imu;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), var = Eigen::Vector3d::Zero();
  const int n = 700;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d e = seq.imu[k].gyro - r.truth.imu[k].gyro - seq.groundtruth[k].b_g;
    mean += e / n;
    var += e.cwiseProduct(e) / n;
  }
  const double sigma = io.gyroscope_noise_density * std::sqrt(io.rate_hz);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(var[i]), sigma, 0.12 * sigma);
    EXPECT_NEAR(mean[i], 0.0, 4.0 * sigma / std::sqrt(n));
  }
  const double bg = seq.groundtruth[0].b_g.norm(), ba = seq.groundtruth[0].b_a.norm();
  EXPECT_GE(bg, io.min_gyro_bias);
  EXPECT_LE(bg, io.max_gyro_bias);
  EXPECT_GE(ba, io.min_accel_bias);
  EXPECT_LE(ba, io.max_accel_bias);
  // Bias random walk: the bias moves, by about random_walk·√T.
  const double drift = (seq.groundtruth.back().b_a - seq.groundtruth[0].b_a).norm();
  EXPECT_GT(drift, 0.0);
  EXPECT_LT(drift, 6.0 * io.accelerometer_random_walk * std::sqrt(10.0));
}

TEST(SimulatorTest, TouchdownVibrationDecaysAfterTouchdowns) {
  SimulatorOptions o = Options(Scenario::kFlat, 12.0, 9, false);
  o.sensors.imu.touchdown_vibration = true;
  o.sensors.camera.enabled = false;
  const SimulationResult r = Simulate(o);
  std::vector<double> touchdowns;
  for (const LegSchedule& s : r.truth.gait.schedules) {
    for (size_t i = 1; i < s.stances.size(); ++i) touchdowns.push_back(s.stances[i].t_td);
  }
  const ImuSimOptions& io = o.sensors.imu;
  double max_far = 0.0, max_near = 0.0;
  for (size_t k = 0; k < r.sequence.imu.size(); ++k) {
    const double t = ToSeconds(r.sequence.imu[k].t_ns);
    const double e = (r.sequence.imu[k].accel - r.truth.imu[k].accel).norm();
    double since = 1e9;
    for (double td : touchdowns) {
      if (td <= t) since = std::min(since, t - td);
    }
    if (since > 8.0 * io.vibration_max_decay_s) {
      max_far = std::max(max_far, e);
    } else {
      max_near = std::max(max_near, e);
    }
  }
  EXPECT_LT(max_far, 1e-12);
  EXPECT_GT(max_near, 0.5 * io.vibration_min_amplitude);
  EXPECT_LT(max_near, 4.0 * io.vibration_max_amplitude);
}

TEST(SimulatorTest, ContactProbabilityFollowsStanceWithDelays) {
  SimulatorOptions exact = Options(Scenario::kFlat, 15.0, 6, false);
  exact.sensors.camera.enabled = false;
  const SimulationResult r = Simulate(exact);
  auto near_edge = [&](int leg, double t) {
    for (const Stance& s : r.truth.gait.schedules[leg].stances) {
      if (std::abs(t - s.t_td) < 1e-4 || std::abs(t - s.t_lo) < 1e-4) return true;
    }
    return false;
  };
  for (size_t k = 0; k < r.sequence.contacts.samples.size(); ++k) {
    for (int leg = 0; leg < 4; ++leg) {
      if (near_edge(leg, ToSeconds(r.sequence.contacts.samples[k].t_ns))) continue;
      const double p = r.sequence.contacts.samples[k].values[leg];
      if (r.truth.in_stance[leg][k]) {
        EXPECT_GT(p, 0.9) << k;
      } else {
        EXPECT_LT(p, 0.1) << k;
      }
    }
  }
  // With the default model, touchdowns are detected 10–30 ms late.
  SimulatorOptions noisy = Options(Scenario::kFlat, 15.0, 6, true);
  noisy.sensors.camera.enabled = false;
  noisy.sensors.contacts.false_contact_probability = 0.0;
  noisy.sensors.contacts.dropout_probability = 0.0;
  const SimulationResult n = Simulate(noisy);
  int checked = 0;
  for (int leg = 0; leg < 4; ++leg) {
    const std::vector<uint8_t>& st = n.truth.in_stance[leg];
    for (size_t k = 1; k + 20 < st.size(); ++k) {
      if (!(st[k] && !st[k - 1])) continue;
      size_t d = k;
      while (d < k + 20 && n.sequence.contacts.samples[d].values[leg] < 0.5) ++d;
      const double delay =
          DeltaSeconds(n.sequence.contacts.samples[k].t_ns, n.sequence.contacts.samples[d].t_ns);
      EXPECT_GE(delay, 0.0075);
      EXPECT_LE(delay, 0.0325);
      ++checked;
    }
  }
  EXPECT_GT(checked, 40);
}

TEST(SimulatorTest, FeaturesAreExactProjectionsOfTheLandmarks) {
  SimulatorOptions o = Options(Scenario::kFlat, 12.0, 8, false);
  const SimulationResult r = Simulate(o);
  const Sequence& seq = r.sequence;
  ASSERT_EQ(seq.calibration.cameras.size(), 1u);
  const CameraCalibration& cc = seq.calibration.cameras[0];
  const PinholeRadtanCamera camera(cc);
  ASSERT_EQ(r.truth.features.size(), seq.features.size());
  ASSERT_GT(seq.features.size(), 12u * 20u * 30u);
  std::map<Timestamp, size_t> gt_index;
  for (size_t k = 0; k < seq.groundtruth.size(); ++k) gt_index[seq.groundtruth[k].t_ns] = k;
  double worst = 0.0;
  for (size_t i = 0; i < seq.features.size(); ++i) {
    const FeatureObservation& f = seq.features[i];
    const GroundTruthState& gt = seq.groundtruth.at(gt_index.at(f.t_ns));
    const Eigen::Isometry3d T_W_B = Eigen::Translation3d(gt.p_W) * gt.q_W;
    const Eigen::Isometry3d T_W_C = T_W_B * cc.T_B_C;
    const Eigen::Vector3d p_C =
        T_W_C.inverse() * r.truth.scene.landmarks[r.truth.features[i].landmark].p_W;
    Eigen::Vector2d uv;
    ASSERT_TRUE(camera.Project(p_C, &uv));
    EXPECT_FALSE(r.truth.features[i].outlier);
    worst = std::max(worst, (uv - f.uv).norm());
    EXPECT_TRUE(camera.IsInImage(f.uv));
    EXPECT_LE(p_C.norm(), o.sensors.camera.max_range_m + 0.3);
  }
  EXPECT_LT(worst, 1e-6);
}

// Pillars change what the camera sees and nothing else: the same seed without them has the same
// IMU, joints and truth; they stand clear of the true path; no track sees through one.
TEST(SimulatorTest, PillarsOccludeTheCameraAndLeaveTheOtherSensorsAlone) {
  SimulatorOptions plain = Options(Scenario::kFlat, 20.0, 7851, true);
  SimulatorOptions pillared = plain;
  pillared.sensors.camera.room_pillars = 8;
  const SimulationResult a = Simulate(plain);
  const SimulationResult b = Simulate(pillared);
  const std::vector<Pillar>& pillars = b.truth.scene.pillars;
  ASSERT_GE(pillars.size(), 4u);
  EXPECT_TRUE(a.truth.scene.pillars.empty());
  EXPECT_EQ(b.truth.stats.num_pillars, static_cast<int>(pillars.size()));
  ASSERT_EQ(a.sequence.imu.size(), b.sequence.imu.size());
  for (size_t k = 0; k < a.sequence.imu.size(); ++k) {
    ASSERT_EQ(a.sequence.imu[k].accel, b.sequence.imu[k].accel) << k;
    ASSERT_EQ(a.sequence.imu[k].gyro, b.sequence.imu[k].gyro) << k;
  }
  ASSERT_EQ(a.sequence.joints.samples.size(), b.sequence.joints.samples.size());
  EXPECT_EQ(a.sequence.joints.samples.back().q, b.sequence.joints.samples.back().q);
  const double clearance = pillared.sensors.camera.pillar_clearance_m;
  for (const GroundTruthState& gt : b.sequence.groundtruth) {
    for (const Pillar& p : pillars) {
      ASSERT_GE((gt.p_W.head<2>() - p.center).norm(), p.radius + clearance - 1e-6);
    }
  }
  int on_pillars = 0;
  for (const Landmark& l : b.truth.scene.landmarks) {
    for (const Pillar& p : pillars) {
      const double r = (l.p_W.head<2>() - p.center).norm();
      EXPECT_GE(r, p.radius - 1e-9);  // none inside
      if (std::abs(r - p.radius) < 1e-9) ++on_pillars;
    }
  }
  EXPECT_GT(on_pillars, 50);
  // Lines of sight: none of the pillared run's observations passes through a pillar, while the
  // plain run sees landmarks that those pillars would hide.
  auto occluded = [&](const SimulationResult& r, size_t i) {
    const Eigen::Isometry3d T_W_C = TrueCameraPose(r, ToSeconds(r.sequence.features[i].t_ns));
    return PillarOccludes(pillars, T_W_C.translation(),
                          r.truth.scene.landmarks[r.truth.features[i].landmark].p_W);
  };
  int hidden_b = 0, hidden_a = 0;
  for (size_t i = 0; i < b.sequence.features.size(); ++i) hidden_b += occluded(b, i);
  for (size_t i = 0; i < a.sequence.features.size(); ++i) hidden_a += occluded(a, i);
  EXPECT_EQ(hidden_b, 0);
  EXPECT_GT(hidden_a, 100);
  std::printf("%zu pillars, %d pillar landmarks, plain run: %d of %zu observations behind them\n",
              pillars.size(), on_pillars, hidden_a, a.sequence.features.size());
}

TEST(SimulatorTest, FeatureNoiseOutliersAndTracksAreRealistic) {
  SimulatorOptions o = Options(Scenario::kFlat, 30.0, 8, true);
  const SimulationResult r = Simulate(o);
  const Sequence& seq = r.sequence;
  const CameraSimOptions& co = o.sensors.camera;
  int outliers = 0;
  double sq = 0.0;
  int inliers = 0;
  std::map<int64_t, std::pair<Timestamp, Timestamp>> span;
  std::map<int64_t, int> landmark_of_track;
  for (size_t i = 0; i < seq.features.size(); ++i) {
    const FeatureTruth& t = r.truth.features[i];
    if (t.outlier) {
      ++outliers;
    } else {
      sq += (seq.features[i].uv - t.uv_true).squaredNorm();
      ++inliers;
    }
    auto it = span.find(seq.features[i].track_id);
    if (it == span.end()) {
      span[seq.features[i].track_id] = {seq.features[i].t_ns, seq.features[i].t_ns};
      landmark_of_track[seq.features[i].track_id] = t.landmark;
    } else {
      it->second.second = seq.features[i].t_ns;
      EXPECT_EQ(landmark_of_track[seq.features[i].track_id], t.landmark)
          << "one landmark per track";
    }
  }
  const double n = static_cast<double>(seq.features.size());
  EXPECT_NEAR(outliers / n, co.outlier_fraction, 0.4 * co.outlier_fraction);
  EXPECT_NEAR(std::sqrt(sq / (2.0 * inliers)), co.pixel_noise, 0.05 * co.pixel_noise);
  double mean_len = 0.0, max_len = 0.0;
  for (const auto& [id, s] : span) {
    const double frames = DeltaSeconds(s.first, s.second) * co.rate_hz + 1.0;
    mean_len += frames / span.size();
    max_len = std::max(max_len, frames);
  }
  EXPECT_LE(max_len, co.max_track_length_frames + 0.5);
  EXPECT_GT(mean_len, 3.0);
  EXPECT_LT(mean_len, 2.0 * co.mean_track_length_frames);
  const double per_frame = n / r.truth.stats.num_frames;
  EXPECT_GT(per_frame, 0.5 * co.target_features);
  EXPECT_LE(per_frame, co.target_features + 1e-9);
}

TEST(SimulatorTest, MineHasTunnelsSlipperyDustAndVisualBlackouts) {
  SimulatorOptions o = Options(Scenario::kMine, 150.0, 1, true);
  const SimulationResult r = Simulate(o);
  const Sequence& seq = r.sequence;
  EXPECT_EQ(r.truth.stats.ik_failures, 0);
  EXPECT_GT(r.truth.stats.distance_m, 40.0);
  EXPECT_FALSE(r.truth.scene.route.segments.empty());
  // Sloped stretches of floor along the route (flat near the turns).
  const RouteFloor& floor = r.truth.scene.terrain.route_floor();
  ASSERT_GE(floor.s.size(), 3u);
  EXPECT_NE(floor.h.front(), floor.h.back());
  for (size_t k = 1; k < floor.s.size(); ++k) {
    const double slope = std::abs(floor.h[k] - floor.h[k - 1]) / (floor.s[k] - floor.s[k - 1]);
    EXPECT_LE(slope, std::tan(o.scenario.terrain.mine_max_slope_rad) + 1e-9);
  }
  std::vector<std::pair<Timestamp, Timestamp>> blackouts;
  for (const TerrainInterval& ti : seq.terrain) {
    if (ti.terrain == "blackout") blackouts.emplace_back(ti.t_start_ns, ti.t_end_ns);
  }
  ASSERT_FALSE(blackouts.empty());
  for (const auto& [a, b] : blackouts) {
    EXPECT_GE(DeltaSeconds(a, b), o.scenario.terrain.min_blackout_s - 1e-9);
    EXPECT_LE(DeltaSeconds(a, b), o.scenario.terrain.max_blackout_s + 1e-9);
  }
  int inside = 0;
  for (const FeatureObservation& f : seq.features) {
    for (const auto& [a, b] : blackouts) inside += f.t_ns >= a && f.t_ns < b;
  }
  EXPECT_EQ(inside, 0);
  EXPECT_GT(seq.features.size(), 1000u);
  for (const FootEvent& e : seq.events) EXPECT_EQ(e.type, "slip");
}

// ---------------------------------------------------------------------------------------------
// Files

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(SimulatorTest, SameSeedGivesByteIdenticalFiles) {
  const std::string dir = vikd::testing::TempDir("sim_determinism");
  SimulatorOptions o = Options(Scenario::kSlippery, 20.0, 42, true);
  WriteSequence(Simulate(o).sequence, dir + "/a");
  WriteSequence(Simulate(o).sequence, dir + "/b");
  o.scenario.seed = 43;
  WriteSequence(Simulate(o).sequence, dir + "/c");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir + "/a")) {
    const std::string name = entry.path().filename().string();
    EXPECT_EQ(ReadFile(entry.path()), ReadFile(fs::path(dir) / "b" / name)) << name;
    ++files;
  }
  EXPECT_GE(files, 9) << "sequence.yaml, calibration.yaml and 7 CSV files incl. events.csv";
  EXPECT_NE(ReadFile(fs::path(dir) / "a" / "imu.csv"), ReadFile(fs::path(dir) / "c" / "imu.csv"));
  fs::remove_all(dir);
}

TEST(SimulatorTest, EveryScenarioWritesASequenceThatPassesTheReader) {
  const std::string dir = vikd::testing::TempDir("sim_scenarios");
  for (Scenario s : {Scenario::kFlat, Scenario::kSlippery, Scenario::kSoft, Scenario::kObstacle,
                     Scenario::kMine}) {
    SimulatorOptions o = Options(s, s == Scenario::kMine ? 70.0 : 15.0, 3, true);
    const SimulationResult r = Simulate(o);
    EXPECT_EQ(r.truth.stats.ik_failures, 0) << ScenarioName(s);
    const std::string out = dir + "/" + ScenarioName(s);
    WriteSequence(r.sequence, out);
    Sequence read;
    ASSERT_NO_THROW(read = ReadSequence(out)) << ScenarioName(s);
    EXPECT_EQ(read.info.name, r.sequence.info.name);
    EXPECT_THAT(read.info.tags, ::testing::Contains(ScenarioName(s)));
    EXPECT_THAT(read.info.tags, ::testing::Contains("simulated"));
    ASSERT_EQ(read.imu.size(), r.sequence.imu.size());
    EXPECT_EQ(read.imu.size(), static_cast<size_t>(o.scenario.duration_s * 400 + 1));
    EXPECT_EQ(read.imu[123].accel, r.sequence.imu[123].accel) << "files hold the rounded values";
    EXPECT_EQ(read.joints.samples.size(), r.sequence.joints.samples.size());
    EXPECT_EQ(read.joints.names.size(), 12u);
    EXPECT_EQ(read.contacts.samples.size(), r.sequence.contacts.samples.size());
    EXPECT_EQ(read.features.size(), r.sequence.features.size());
    EXPECT_EQ(read.groundtruth.size(), r.sequence.groundtruth.size());
    EXPECT_TRUE(read.groundtruth[0].has_biases);
    EXPECT_EQ(read.terrain.size(), r.sequence.terrain.size());
    EXPECT_EQ(read.events.size(), r.sequence.events.size());
    EXPECT_EQ(read.calibration.imu.frame, "imu_link");
    EXPECT_TRUE(read.calibration.imu.T_B_I.isApprox(r.truth.T_B_I, 1e-12));
    ASSERT_EQ(read.calibration.cameras.size(), 1u);
    EXPECT_TRUE(read.calibration.cameras[0].T_B_C.isApprox(r.truth.T_B_C, 1e-12));
    EXPECT_TRUE(fs::equivalent(read.calibration.robot.urdf, Urdf()));
  }
  fs::remove_all(dir);
}

TEST(SimulatorTest, RejectsBadOptionsAndRobots) {
  SimulatorOptions o = Options(Scenario::kFlat, 10.0, 1, true);
  o.scenario.duration_s = -1.0;
  try {
    Simulate(o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("duration_s"));
  }
  o = Options(Scenario::kFlat, 10.0, 1, true);
  o.scenario.terrain.min_slip_speed_mps = 0.9;  // above max
  EXPECT_THROW(Simulate(o), InputError);
  o = Options(Scenario::kFlat, 10.0, 1, true);
  o.sensors.camera.outlier_fraction = 1.5;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, ::testing::HasSubstr("outlier_fraction"));
  // Speed-dependence options (docs/simulator.md "Speed dependence").
  for (int which = 0; which < 6; ++which) {
    o = Options(Scenario::kFlat, 10.0, 1, true);
    const char* field = "";
    switch (which) {
      case 0:
        o.scenario.gait.oscillation_rest_fraction = 1.5;
        field = "oscillation_rest_fraction";
        break;
      case 1:
        o.scenario.gait.min_stride_surge_ratio = 0.2;  // above max
        field = "min_stride_surge_ratio";
        break;
      case 2:
        o.scenario.gait.step_frequency_speed_gain = -1.0;
        field = "step_frequency_speed_gain";
        break;
      case 3:
        o.scenario.gait.signature_variation = 1.5;
        field = "signature_variation";
        break;
      case 4:
        o.scenario.gait.signature_variation = std::nan("");
        field = "signature_variation";
        break;
      default:
        o.sensors.imu.vibration_rest_fraction = -0.1;
        field = "vibration_rest_fraction";
        break;
    }
    why.clear();
    EXPECT_FALSE(o.IsValid(&why)) << field;
    EXPECT_THAT(why, ::testing::HasSubstr(field));
  }
  o = Options(Scenario::kFlat, 10.0, 1, true);
  o.urdf = "/nonexistent/robot.urdf";
  EXPECT_THROW(Simulate(o), InputError);
  o = Options(Scenario::kFlat, 10.0, 1, true);
  o.imu_frame = "no_such_link";
  try {
    Simulate(o);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("no_such_link"));
  }
  o = Options(Scenario::kFlat, 10.0, 1, true);
  o.feet = {"LF_FOOT", "NO_FOOT"};
  EXPECT_THROW(Simulate(o), InputError);
}

}  // namespace
}  // namespace vikd::sim

namespace vikd::sim {
namespace {

// The shipped sample is what the CLI makes today. After changing the simulator, regenerate it:
//   vikd_simulate --scenario=slippery --duration_s=30 --seed=1
//                 --out=data/sequences/slippery_30s --overwrite=true
TEST(ShippedSampleTest, Slippery30sIsValidAndUpToDate) {
  const std::string dir = vikd::testing::SourcePath("data/sequences/slippery_30s");
  ASSERT_TRUE(std::filesystem::exists(dir + "/sequence.yaml")) << dir;
  const Sequence shipped = ReadSequence(dir);
  EXPECT_EQ(shipped.imu.size(), 12001u);
  EXPECT_TRUE(shipped.HasJoints());
  EXPECT_TRUE(shipped.HasContacts());
  EXPECT_TRUE(shipped.HasFeatures());
  EXPECT_TRUE(shipped.HasGroundTruth());
  ASSERT_FALSE(shipped.events.empty());
  for (const FootEvent& e : shipped.events) EXPECT_EQ(e.type, "slip");
  EXPECT_THAT(shipped.info.tags, ::testing::Contains("slippery"));

  SimulatorOptions o;
  o.urdf = vikd::testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = Scenario::kSlippery;
  o.scenario.duration_s = 30.0;
  o.scenario.seed = 1;
  o.keep_sample_truth = false;
  const Sequence now = Simulate(o).sequence;
  const char* hint = "data/sequences/slippery_30s is out of date: regenerate it with vikd_simulate";
  ASSERT_EQ(now.imu.size(), shipped.imu.size()) << hint;
  ASSERT_EQ(now.features.size(), shipped.features.size()) << hint;
  ASSERT_EQ(now.events.size(), shipped.events.size()) << hint;
  double imu = 0.0, gt = 0.0, q = 0.0;
  for (size_t k = 0; k < now.imu.size(); ++k) {
    imu = std::max(imu, (now.imu[k].accel - shipped.imu[k].accel).cwiseAbs().maxCoeff());
    gt = std::max(gt, (now.groundtruth[k].p_W - shipped.groundtruth[k].p_W).norm());
    q = std::max(q, (now.joints.samples[k].q - shipped.joints.samples[k].q).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(imu, 1e-5) << hint;
  EXPECT_LT(gt, 1e-5) << hint;
  EXPECT_LT(q, 1e-5) << hint;
}

}  // namespace
}  // namespace vikd::sim
