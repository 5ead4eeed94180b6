// Leg odometry on simulated sequences: stance-leg velocity accuracy on flat ground, and slip
// rejection scored against the simulator's per-foot event log (events.csv).
#include <gtest/gtest.h>

#include <cmath>

#include "test_paths.h"
#include "vikd/legs/leg_odometry_runner.h"
#include "vikd/robot/robot_model.h"
#include "vikd/runner/sequence_inputs.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace {

struct LegRun {
  Sequence seq;
  RobotModel robot;
  LegOdometryRun run;
};

LegRun RunLegs(sim::Scenario scenario, double duration_s, uint32_t seed,
               double foot_radius_m = 0.0) {
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = scenario;
  o.scenario.duration_s = duration_s;
  o.scenario.seed = seed;
  o.sensors.joints.foot_radius_m = foot_radius_m;
  Sequence seq = sim::Simulate(o).sequence;
  const Calibration& c = seq.calibration;
  RobotModel robot = RobotModel::FromUrdfFile(c.robot.urdf, c.robot.base_frame, c.robot.feet);
  LegOdometryRunOptions lo;
  lo.contact.source = ContactOptions::Source::kProbability;
  lo.contact.probability_threshold = c.contacts.threshold;
  lo.odometry.noise.joint_position = c.joints.position_noise;
  lo.odometry.noise.joint_velocity = c.joints.velocity_noise;
  LegOdometryRun run = RunLegOdometry(robot, c.imu.T_B_I, LegLogsOf(seq), lo);
  return {std::move(seq), std::move(robot), std::move(run)};
}

// Velocity of I in I from the 400 Hz ground truth (central differences of p_W_I).
bool TrueVelocityInImu(const Sequence& seq, Timestamp t, Eigen::Vector3d* v_I) {
  const auto& gt = seq.groundtruth;
  auto it = std::lower_bound(gt.begin(), gt.end(), t,
                             [](const GroundTruthState& g, Timestamp x) { return g.t_ns < x; });
  if (it == gt.begin() || it == gt.end() || std::next(it) == gt.end() || it->t_ns != t) {
    return false;
  }
  auto pose = [&](const GroundTruthState& g) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = g.q_W.toRotationMatrix();
    T.translation() = g.p_W;
    return T * seq.calibration.imu.T_B_I;
  };
  const Eigen::Isometry3d a = pose(*std::prev(it)), b = pose(*std::next(it));
  const double dt = DeltaSeconds(std::prev(it)->t_ns, std::next(it)->t_ns);
  *v_I = pose(*it).linear().transpose() * (b.translation() - a.translation()) / dt;
  return true;
}

TEST(LegOdometrySim, FlatStanceVelocityRms) {
  const LegRun r = RunLegs(sim::Scenario::kFlat, 30.0, 21);
  double sum_sq = 0.0;
  Eigen::Vector3d sum_err = Eigen::Vector3d::Zero();
  int n = 0;
  for (const auto& m : r.run.measurements) {
    Eigen::Vector3d v_true;
    if (!TrueVelocityInImu(r.seq, m.t_ns, &v_true)) continue;
    sum_sq += (m.v_I - v_true).squaredNorm();
    sum_err += m.v_I - v_true;
    ++n;
  }
  const Eigen::Vector3d mean_err = sum_err / n;
  std::cout << "flat 30 s: stance-leg velocity mean error (IMU frame) " << mean_err.transpose()
            << " m/s\n";
  ASSERT_GT(n, 5000);
  const double rms = std::sqrt(sum_sq / n);
  std::cout << "flat 30 s: stance-leg velocity RMS error " << rms << " m/s over " << n
            << " samples\n";
  // Joint-velocity noise 0.02 rad/s through a ~0.5 m leg gives ~0.01 m/s per leg and axis
  // (~0.017 m/s per leg as a 3-D norm), fused over 2–4 stance legs; touchdown transients and
  // contact-detection delay add to it. 0.05 m/s is twice that budget.
  EXPECT_LT(rms, 0.05);
}

// Mean stance-leg velocity error along the true velocity, as a fraction of the mean speed.
double SpeedError(const LegRun& r) {
  double along = 0.0, speed = 0.0;
  for (const auto& m : r.run.measurements) {
    Eigen::Vector3d v_true;
    if (!TrueVelocityInImu(r.seq, m.t_ns, &v_true) || v_true.norm() < 0.05) continue;
    along += (m.v_I - v_true).dot(v_true.normalized());
    speed += v_true.norm();
  }
  return along / speed;
}

// Rolling feet (docs/simulator.md "Joint encoders"): the kinematics measure the centre of the
// foot, which rolls forward in stance, so leg odometry under-reads the speed by about r over the
// hip-to-foot distance; with point feet the speed is unbiased.
TEST(LegOdometrySim, RollingFeetUnderReadTheSpeed) {
  const double point = SpeedError(RunLegs(sim::Scenario::kFlat, 30.0, 21));
  const double rolling = SpeedError(RunLegs(sim::Scenario::kFlat, 30.0, 21, 0.03));
  std::cout << "flat 30 s: mean speed error of leg odometry " << 100 * point
            << " % with point feet, " << 100 * rolling << " % with 3 cm rolling feet\n";
  EXPECT_LT(std::abs(point), 0.01);
  EXPECT_LT(rolling, -0.02);
  EXPECT_GT(rolling, -0.12);
}

TEST(LegOdometrySim, SlipperyRejectionRates) {
  const LegRun r = RunLegs(sim::Scenario::kSlippery, 60.0, 22);
  const auto& feet = r.robot.FootNames();
  int64_t slip_eval = 0, slip_rejected = 0, hold_eval = 0, hold_rejected = 0;
  int64_t fast_eval = 0, fast_rejected = 0;
  for (const auto& m : r.run.measurements) {
    for (const auto& leg : m.legs) {
      bool slipping = false;
      double slip_speed = 0.0;
      for (const FootEvent& e : r.seq.events) {
        if (e.type == "slip" && e.foot == feet[leg.leg] && m.t_ns >= e.t_start_ns &&
            m.t_ns <= e.t_end_ns) {
          slipping = true;
          // The simulator's slip profile: peak · sin²(π τ / T) (docs/simulator.md).
          const double s = std::sin(M_PI * DeltaSeconds(e.t_start_ns, m.t_ns) /
                                    DeltaSeconds(e.t_start_ns, e.t_end_ns));
          slip_speed = e.magnitude * s * s;
          break;
        }
      }
      if (slipping) {
        ++slip_eval;
        slip_rejected += leg.rejected ? 1 : 0;
        if (slip_speed >= 0.1) {
          ++fast_eval;
          fast_rejected += leg.rejected ? 1 : 0;
        }
      } else {
        ++hold_eval;
        hold_rejected += leg.rejected ? 1 : 0;
      }
    }
  }
  ASSERT_GT(slip_eval, 100) << "the scenario should produce slips";
  const double tpr = static_cast<double>(slip_rejected) / slip_eval;
  const double fpr = static_cast<double>(hold_rejected) / hold_eval;
  const double tpr_fast = static_cast<double>(fast_rejected) / fast_eval;
  std::cout << "slippery 60 s: slipping leg-samples rejected " << slip_rejected << "/" << slip_eval
            << " (" << tpr << "), holding leg-samples wrongly rejected " << hold_rejected << "/"
            << hold_eval << " (" << fpr << "); slipping faster than 0.1 m/s rejected "
            << fast_rejected << "/" << fast_eval << " (" << tpr_fast << ")\n";
  // Each stance leg is gated against the IMU-predicted velocity (ImuVelocityTracker) and the
  // other legs. Slips ramp up from zero speed (sin² profile), so their slow start and end stay
  // within the legs' noise and cannot be told apart; the faster part must be rejected almost
  // always. Measured: 59 % of all slipping leg-samples (96 % of those faster than 0.1 m/s),
  // 2.3 % false rejections. Leg-samples of
  // joint samples whose legs were all rejected produce no measurement and are not counted
  // here, so the rejection rates are lower bounds.
  EXPECT_GT(tpr, 0.5);
  EXPECT_GT(tpr_fast, 0.8);
  EXPECT_LT(fpr, 0.05);
}

}  // namespace
}  // namespace vikd
