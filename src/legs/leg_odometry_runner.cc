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

// Robot foot -> contacts.csv column (all −1 for the torque source).
std::vector<int> ContactColumns(const RobotModel& robot, const LegLogs& logs, bool by_torque) {
  std::vector<int> column(robot.NumLegs(), -1);
  if (by_torque) return column;
  if (!logs.contact_feet || !logs.contacts || logs.contacts->empty()) {
    throw InputError("contacts.csv", 0, "",
                     "contact source probability/force needs contacts.csv (or use torque)");
  }
  const auto& feet = *logs.contact_feet;
  for (int leg = 0; leg < robot.NumLegs(); ++leg) {
    const auto it = std::find(feet.begin(), feet.end(), robot.FootNames()[leg]);
    if (it == feet.end()) {
      throw InputError("contacts.csv", 1, robot.FootNames()[leg],
                       "expected a column for foot frame '" + robot.FootNames()[leg] + "'");
    }
    column[leg] = static_cast<int>(it - feet.begin());
  }
  return column;
}

// The gyro at t, linear between the samples around it; `index` advances monotonically
// (imu[index] <= t < imu[index + 1]).
Eigen::Vector3d GyroAt(const std::vector<ImuSample>& imu, Timestamp t, size_t* index) {
  size_t& i = *index;
  while (i + 1 < imu.size() && imu[i + 1].t_ns <= t) ++i;
  if (i + 1 < imu.size() && imu[i].t_ns < t) {
    const double a =
        static_cast<double>(t - imu[i].t_ns) / static_cast<double>(imu[i + 1].t_ns - imu[i].t_ns);
    return (1.0 - a) * imu[i].gyro + a * imu[i + 1].gyro;
  }
  return imu[i].gyro;
}

// The up direction in the IMU frame from the low-passed specific force: at rest
// f = R_W_Iᵀ (0, 0, +g), i.e. it points up.
class UpFilter {
 public:
  explicit UpFilter(double time_constant_s) : tau_(time_constant_s) {}
  const Eigen::Vector3d& Advance(const std::vector<ImuSample>& imu, Timestamp t) {
    while (next_ < imu.size() && imu[next_].t_ns <= t) {
      const Eigen::Vector3d& f = imu[next_].accel;
      if (!initialized_) {
        up_I_ = f;
        initialized_ = true;
      } else {
        const double a = 1.0 - std::exp(-DeltaSeconds(t_ns_, imu[next_].t_ns) / tau_);
        up_I_ += a * (f - up_I_);
      }
      t_ns_ = imu[next_].t_ns;
      ++next_;
    }
    return up_I_;
  }

 private:
  double tau_;
  Eigen::Vector3d up_I_ = Eigen::Vector3d::Zero();
  Timestamp t_ns_ = 0;
  bool initialized_ = false;
  size_t next_ = 0;
};

// The state RunLegOdometry carries from one joint sample to the next.
struct LegOdometryRunner {
  LegOdometryRunner(const RobotModel& robot, const Eigen::Isometry3d& T_B_I, const LegLogs& logs,
                    const LegOdometryRunOptions& options)
      : robot(robot),
        T_B_I(T_B_I),
        logs(logs),
        options(options),
        imu(*logs.imu),
        by_torque(options.contact.source == ContactOptions::Source::kTorque),
        map(robot.MapJoints(*logs.joint_names)),
        contact_column(ContactColumns(robot, logs, by_torque)),
        odometry(robot, T_B_I, *logs.joint_names, options.odometry),
        detector(robot.NumLegs(), options.contact),
        up(options.up_time_constant_s),
        tracker(options.tracker) {}

  // Contact signal per leg at t: the normal foot force from the joint torques, or the latest
  // contacts.csv row (swing when it is older than max_contact_age_s).
  Eigen::VectorXd ContactSignal(const JointState& sample) {
    const Timestamp t = sample.t_ns;
    const int num_legs = robot.NumLegs();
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
        up_B = T_B_I.linear() * up.Advance(imu, t);
        if (!(up_B.norm() > 1e-6)) up_B = Eigen::Vector3d::UnitZ();
      }
      for (int leg = 0; leg < num_legs; ++leg) {
        const Eigen::VectorXd q = RobotModel::LegVector(map, leg, sample.q);
        const Eigen::VectorXd tau = RobotModel::LegVector(map, leg, sample.tau);
        signal[leg] = NormalForce(EstimateFootForce(robot, leg, q, tau), up_B);
      }
      return signal;
    }
    const std::vector<ContactState>& contacts = *logs.contacts;
    while (contact_next < contacts.size() && contacts[contact_next].t_ns <= t) ++contact_next;
    if (contact_next > 0 &&
        t - contacts[contact_next - 1].t_ns <= FromSeconds(options.max_contact_age_s)) {
      const ContactState& c = contacts[contact_next - 1];
      for (int leg = 0; leg < num_legs; ++leg) signal[leg] = c.values[contact_column[leg]];
    } else {
      signal.setZero();  // no recent contact information: swing
    }
    return signal;
  }

  // One joint sample: contacts, the IMU velocity prior of the slip gate, the leg velocity.
  void Process(const JointState& sample, LegOdometryRun* run) {
    const Timestamp t = sample.t_ns;
    const Eigen::Vector3d omega_I = GyroAt(imu, t, &imu_index) - options.gyro_bias;
    const std::vector<LegContact>& legs = detector.Update(t, ContactSignal(sample));
    run->sample_t_ns.push_back(t);
    run->contacts.push_back(legs);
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
      run->measurements.push_back(std::move(m));
    }
  }

  const RobotModel& robot;
  const Eigen::Isometry3d& T_B_I;
  const LegLogs& logs;
  const LegOdometryRunOptions& options;
  const std::vector<ImuSample>& imu;
  const bool by_torque;
  const JointIndexMap map;
  const std::vector<int> contact_column;
  LegOdometry odometry;
  ContactDetector detector;
  UpFilter up;
  ImuVelocityTracker tracker;
  size_t imu_index = 0;      // imu[imu_index] <= t < imu[imu_index + 1]
  size_t contact_next = 0;   // next contact sample to consider
  size_t tracker_index = 0;  // next IMU sample for the slip gate's tracker
};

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
  LegOdometryRunner runner(robot, T_B_I, logs, options);
  LegOdometryRun run;
  const std::vector<ImuSample>& imu = *logs.imu;
  EncoderJumpCorrector encoder(*logs.joints, FindEncoderJumps(*logs.joints, options.encoder_jumps));
  JointVelocityCheck dq_check(LegJointColumns(runner.map), options.joint_velocity_check);
  for (size_t k = 0; k < logs.joints->size(); ++k) {
    const JointState& sample = encoder.Corrected(k);
    dq_check.Add(sample);
    if (sample.t_ns < imu.front().t_ns || sample.t_ns > imu.back().t_ns) continue;
    runner.Process(sample, &run);
  }
  run.stats = runner.odometry.stats();
  run.imu_tracker_resets = runner.tracker.resets();
  run.encoder_jumps = encoder.jumps();
  run.joint_velocity_check = dq_check.Result();
  return run;
}

}  // namespace vikd
