#include "vikd/legs/leg_odometry_runner.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>

#include "vikd/core/error.h"

namespace vikd {

bool LegOdometryRunOptions::IsValid(std::string* why) const {
  if (!contact.IsValid(why) || !odometry.IsValid(why) || !tracker.IsValid(why) ||
      !encoder_jumps.IsValid(why) || !joint_velocity_check.IsValid(why)) {
    return false;
  }
  if (!gyro_bias.allFinite()) {
    if (why) *why = "gyro_bias: expected finite values";
    return false;
  }
  if (!(max_contact_age_s > 0.0) || !(up_time_constant_s > 0.0)) {
    if (why) *why = "max_contact_age_s, up_time_constant_s: expected values > 0";
    return false;
  }
  return true;
}

namespace {

// Every leg chain joint once, in leg order.
std::vector<int> LegJointColumns(const JointIndexMap& map) {
  std::vector<int> out;
  for (const std::vector<int>& leg : map.leg_columns) {
    for (int c : leg) {
      if (std::find(out.begin(), out.end(), c) == out.end()) out.push_back(c);
    }
  }
  return out;
}

}  // namespace

LegOdometryRun RunLegOdometry(const RobotModel& robot, const Eigen::Isometry3d& T_B_I,
                              const LegLogs& logs, const LegOdometryRunOptions& options) {
  std::string why;
  CHECK(options.IsValid(&why)) << why;
  if (!logs.joint_names || !logs.joints || logs.joints->empty()) {
    throw InputError("joints.csv", 0, "", "leg odometry needs joint samples");
  }
  if (!logs.imu || logs.imu->size() < 2) {
    throw InputError("imu.csv", 0, "", "leg odometry needs at least 2 IMU samples (gyro)");
  }
  const bool by_torque = options.contact.source == ContactOptions::Source::kTorque;
  const int num_legs = robot.NumLegs();
  const JointIndexMap map = robot.MapJoints(*logs.joint_names);
  // Robot foot -> contacts.csv column.
  std::vector<int> contact_column(num_legs, -1);
  if (!by_torque) {
    if (!logs.contact_feet || !logs.contacts || logs.contacts->empty()) {
      throw InputError("contacts.csv", 0, "",
                       "contact source probability/force needs contacts.csv (or use torque)");
    }
    for (int leg = 0; leg < num_legs; ++leg) {
      const auto& feet = *logs.contact_feet;
      const auto it = std::find(feet.begin(), feet.end(), robot.FootNames()[leg]);
      if (it == feet.end()) {
        throw InputError("contacts.csv", 1, robot.FootNames()[leg],
                         "expected a column for foot frame '" + robot.FootNames()[leg] + "'");
      }
      contact_column[leg] = static_cast<int>(it - feet.begin());
    }
  }

  LegOdometry odometry(robot, T_B_I, *logs.joint_names, options.odometry);
  ContactDetector detector(num_legs, options.contact);
  LegOdometryRun run;
  const std::vector<ImuSample>& imu = *logs.imu;
  const Timestamp max_age = FromSeconds(options.max_contact_age_s);
  size_t imu_index = 0;     // imu[imu_index] <= t < imu[imu_index + 1]
  size_t contact_next = 0;  // next contact sample to consider
  Eigen::Vector3d up_I_filtered = Eigen::Vector3d::Zero();
  Timestamp up_t_ns = 0;
  bool up_initialized = false;
  size_t up_index = 0;
  ImuVelocityTracker tracker(options.tracker);
  size_t tracker_index = 0;

  EncoderJumpCorrector encoder(*logs.joints, FindEncoderJumps(*logs.joints, options.encoder_jumps));
  JointVelocityCheck dq_check(LegJointColumns(map), options.joint_velocity_check);
  for (size_t k = 0; k < logs.joints->size(); ++k) {
    const JointState& sample = encoder.Corrected(k);
    dq_check.Add(sample);
    const Timestamp t = sample.t_ns;
    if (t < imu.front().t_ns || t > imu.back().t_ns) continue;
    while (imu_index + 1 < imu.size() && imu[imu_index + 1].t_ns <= t) ++imu_index;
    Eigen::Vector3d gyro = imu[imu_index].gyro;
    if (imu_index + 1 < imu.size() && imu[imu_index].t_ns < t) {
      const double a = static_cast<double>(t - imu[imu_index].t_ns) /
                       static_cast<double>(imu[imu_index + 1].t_ns - imu[imu_index].t_ns);
      gyro = (1.0 - a) * imu[imu_index].gyro + a * imu[imu_index + 1].gyro;
    }
    const Eigen::Vector3d omega_I = gyro - options.gyro_bias;

    // Contact signal per leg at t.
    Eigen::VectorXd signal = Eigen::VectorXd::Constant(num_legs, std::nan(""));
    if (by_torque) {
      if (sample.tau.size() != sample.q.size()) {
        throw InputError("joints.csv", 0, "tau_",
                         "contact source torque needs joint torques (tau_ columns)");
      }
      Eigen::Vector3d up_B;
      if (options.R_W_B_at) {
        up_B = options.R_W_B_at(t).transpose() * Eigen::Vector3d::UnitZ();
      } else {
        // Low-passed specific force: at rest f = R_W_Iᵀ (0, 0, +g), i.e. it points up.
        while (up_index < imu.size() && imu[up_index].t_ns <= t) {
          const Eigen::Vector3d f = imu[up_index].accel;
          if (!up_initialized) {
            up_I_filtered = f;
            up_initialized = true;
          } else {
            const double dt = DeltaSeconds(up_t_ns, imu[up_index].t_ns);
            const double a = 1.0 - std::exp(-dt / options.up_time_constant_s);
            up_I_filtered += a * (f - up_I_filtered);
          }
          up_t_ns = imu[up_index].t_ns;
          ++up_index;
        }
        up_B = T_B_I.linear() * up_I_filtered;
        if (!(up_B.norm() > 1e-6)) up_B = Eigen::Vector3d::UnitZ();
      }
      for (int leg = 0; leg < num_legs; ++leg) {
        const Eigen::VectorXd q = RobotModel::LegVector(map, leg, sample.q);
        const Eigen::VectorXd tau = RobotModel::LegVector(map, leg, sample.tau);
        signal[leg] = NormalForce(EstimateFootForce(robot, leg, q, tau), up_B);
      }
    } else {
      const std::vector<ContactState>& contacts = *logs.contacts;
      while (contact_next < contacts.size() && contacts[contact_next].t_ns <= t) ++contact_next;
      if (contact_next > 0 && t - contacts[contact_next - 1].t_ns <= max_age) {
        const ContactState& c = contacts[contact_next - 1];
        for (int leg = 0; leg < num_legs; ++leg) signal[leg] = c.values[contact_column[leg]];
      } else {
        signal.setZero();  // no recent contact information: swing
      }
    }
    const std::vector<LegContact>& legs = detector.Update(t, signal);
    run.sample_t_ns.push_back(t);
    run.contacts.push_back(legs);
    LegVelocityMeasurement m;
    VelocityPrior prior;
    const VelocityPrior* prior_ptr = nullptr;
    if (options.imu_slip_gate) {
      while (tracker_index < imu.size() && imu[tracker_index].t_ns <= t) {
        tracker.AddImu(imu[tracker_index++], options.gyro_bias);
      }
      if (tracker.HasPrediction()) {
        prior.v_I = tracker.v_I();
        prior.cov = tracker.VelocityCovariance();
        prior_ptr = &prior;
      }
    }
    if (odometry.Process(sample, legs, omega_I, &m, prior_ptr)) {
      if (options.imu_slip_gate) tracker.Update(m.t_ns, m.v_I, m.cov);
      run.measurements.push_back(std::move(m));
    }
  }
  run.stats = odometry.stats();
  run.imu_tracker_resets = tracker.resets();
  run.encoder_jumps = encoder.jumps();
  run.joint_velocity_check = dq_check.Result();
  return run;
}

}  // namespace vikd
