#include "vikd/simulation/simulator.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <utility>

#include "vikd/core/error.h"
#include "vikd/robot/robot_model.h"
#include "vikd/simulation/foot_roll.h"
#include "vikd/simulation/random.h"
#include "vikd/vision/camera_model.h"

namespace vikd {
namespace sim {
namespace {

namespace fs = std::filesystem;

// Independent random streams per subsystem (see random.h).
enum Stream : uint32_t {
  kStreamRoute = 1,
  kStreamPlan,
  kStreamScene,
  kStreamGait,
  kStreamImu,
  kStreamVibration,
  kStreamJoints,
  kStreamContacts,
  kStreamCamera,
  kStreamBoardSlip,
  kStreamPillars,
  kStreamJointOffsets,
};

double Round(double v, int decimals) {
  const double scale = std::pow(10.0, decimals);
  const double r = std::round(v * scale) / scale;
  return r == 0.0 ? 0.0 : r;  // no "-0"
}

template <typename Derived>
void RoundAll(Eigen::MatrixBase<Derived>* m, int decimals) {
  for (Eigen::Index i = 0; i < m->size(); ++i) {
    (*m)(i) = Round((*m)(i), decimals);
  }
}

std::string FormatNumber(double v, int precision = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

// Logistic edge used by the contact probability: 0 → 1 around x = 0 with time constant tau.
double Edge(double x, double tau) { return 0.5 * (1.0 + std::tanh(x / tau)); }

struct LegSetup {
  std::vector<LegInfo> legs;
  std::vector<Eigen::VectorXd> seeds;
  double base_height_m = 0.0;
};

// Nominal standing posture from the URDF: feet below the q = 0 foot positions at the standing
// height, and an IK seed per leg that reaches it (knees bent like ANYmal's "X" posture first).
LegSetup SetUpLegs(const RobotModel& robot, const SimulatorOptions& o) {
  LegSetup s;
  const int n_legs = robot.NumLegs();
  std::vector<Eigen::Vector3d> zero(n_legs);
  double depth = 0.0;
  for (int l = 0; l < n_legs; ++l) {
    const int n = static_cast<int>(robot.LegJointNames(l).size());
    zero[l] = robot.FootPosition(l, Eigen::VectorXd::Zero(n));
    depth += -zero[l].z() / n_legs;
  }
  if (!(depth > 0.1)) {
    throw InputError(o.urdf, 0, "feet",
                     "expected the feet about 0.1 m or more below the base at q = 0 (legs "
                     "pointing down), got a mean depth of " +
                         FormatNumber(depth) + " m; set gait.base_height_m");
  }
  s.base_height_m = o.scenario.gait.base_height_m > 0.0
                        ? o.scenario.gait.base_height_m
                        : o.scenario.gait.stance_height_ratio * depth;
  std::vector<Eigen::Vector3d> nominal(n_legs);
  for (int l = 0; l < n_legs; ++l) {
    nominal[l] = Eigen::Vector3d(zero[l].x(), zero[l].y(), -s.base_height_m);
  }
  const std::vector<double> offsets = GaitPhaseOffsets(o.scenario.gait.type, nominal);
  for (int l = 0; l < n_legs; ++l) {
    LegInfo info;
    info.foot = robot.FootNames()[l];
    info.nominal_B = nominal[l];
    info.phase_offset = offsets[l];
    s.legs.push_back(info);
    const int n = static_cast<int>(robot.LegJointNames(l).size());
    std::vector<Eigen::VectorXd> candidates;
    if (n == 3) {
      const double sgn = zero[l].x() >= 0.0 ? 1.0 : -1.0;
      candidates.push_back(Eigen::Vector3d(0.0, 0.6 * sgn, -1.2 * sgn));
      candidates.push_back(Eigen::Vector3d(0.0, -0.6 * sgn, 1.2 * sgn));
    }
    Eigen::VectorXd bent = Eigen::VectorXd::Constant(n, 0.3);
    for (int j = 1; j < n; j += 2) bent[j] = -0.6;
    candidates.push_back(bent);
    candidates.push_back(Eigen::VectorXd::Zero(n));
    bool found = false;
    for (const Eigen::VectorXd& seed : candidates) {
      Eigen::VectorXd q;
      if (robot.InverseKinematics(l, nominal[l], seed, &q, 1e-9, 200)) {
        s.seeds.push_back(q);
        found = true;
        break;
      }
    }
    if (!found) {
      throw InputError(o.urdf, 0, info.foot,
                       "inverse kinematics cannot reach the standing foot position " +
                           FormatNumber(nominal[l].x()) + ", " + FormatNumber(nominal[l].y()) +
                           ", " + FormatNumber(nominal[l].z()) +
                           " m in the base frame; adjust gait.base_height_m");
    }
  }
  return s;
}

Eigen::Isometry3d FramePose(const RobotModel& robot, const std::string& urdf,
                            const std::string& link, const std::string& what) {
  if (!robot.HasLink(link)) {
    throw InputError(
        urdf, 0, what,
        "the URDF has no link '" + link + "' (set the frame option or leave it empty)");
  }
  bool moves = false;
  const Eigen::Isometry3d T = robot.LinkPoseAtZero(link, &moves);
  if (moves) {
    throw InputError(
        urdf, 0, what,
        "link '" + link + "' moves with a joint; it must be rigidly attached to the base");
  }
  return T;
}

// Stance intervals as detected by a contact estimator, with misdetections.
struct DetectedStance {
  double td = 0.0, lo = 0.0;
  double dropout_start = 0.0, dropout_end = -1.0, dropout_value = 0.0;  // spurious swing
  double false_start = 0.0, false_end = -1.0, false_value = 0.0;        // spurious contact after
};

std::vector<DetectedStance> DetectStances(const LegSchedule& schedule, const ContactSimOptions& c,
                                          double t_first, Random* rng) {
  std::vector<DetectedStance> out;
  for (size_t i = 0; i < schedule.stances.size(); ++i) {
    const Stance& s = schedule.stances[i];
    DetectedStance d;
    d.td = i == 0 ? t_first - 1.0
                  : s.t_td + rng->Uniform(c.min_touchdown_delay_s, c.max_touchdown_delay_s);
    d.lo = s.t_lo + rng->Uniform(c.min_liftoff_delay_s, c.max_liftoff_delay_s);
    if (rng->Bernoulli(c.dropout_probability)) {
      const double len = rng->Uniform(c.min_misdetection_s, c.max_misdetection_s);
      const double a = d.td + 0.05, b = d.lo - 0.05 - len;
      if (b > a) {
        d.dropout_start = rng->Uniform(a, b);
        d.dropout_end = d.dropout_start + len;
        d.dropout_value = rng->Uniform(0.05, 0.3);
      }
    }
    if (rng->Bernoulli(c.false_contact_probability) && i + 1 < schedule.stances.size()) {
      const Stance& next = schedule.stances[i + 1];
      const double len = rng->Uniform(c.min_misdetection_s, c.max_misdetection_s);
      const double a = d.lo + 0.02, b = next.t_td - 0.02 - len;
      if (b > a) {
        d.false_start = rng->Uniform(a, b);
        d.false_end = d.false_start + len;
        d.false_value = rng->Uniform(0.7, 0.95);
      }
    }
    out.push_back(d);
  }
  // Keep detected stances ordered even with long delays.
  for (size_t i = 0; i + 1 < out.size(); ++i) {
    out[i].lo = std::min(out[i].lo, out[i + 1].td - 0.002);
  }
  return out;
}

double ContactProbability(const std::vector<DetectedStance>& d, double t, double edge,
                          int* cursor) {
  int& c = *cursor;
  const int n = static_cast<int>(d.size());
  while (c + 1 < n && d[c + 1].td <= t) ++c;
  double p = 0.0;
  for (int i = std::max(0, c - 1); i <= std::min(n - 1, c + 1); ++i) {
    p = std::max(p, Edge(t - d[i].td, edge) * (1.0 - Edge(t - d[i].lo, edge)));
  }
  p = 0.02 + 0.96 * p;
  for (int i = std::max(0, c - 1); i <= std::min(n - 1, c + 1); ++i) {
    if (t >= d[i].dropout_start && t < d[i].dropout_end) p = d[i].dropout_value;
    if (t >= d[i].false_start && t < d[i].false_end) p = d[i].false_value;
  }
  return p;
}

struct Vibration {
  double t0 = 0.0, freq = 50.0, amplitude = 0.0, decay = 0.02, phase = 0.0;
  Eigen::Vector3d accel_dir_B = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d gyro_axis_B = Eigen::Vector3d::UnitX();
};

// Priority of terrain labels in terrain.csv (higher wins when the feet stand on several).
int LabelRank(TerrainType t) {
  switch (t) {
    case TerrainType::kSlippery:
      return 5;
    case TerrainType::kSoft:
      return 4;
    case TerrainType::kStep:
      return 3;
    case TerrainType::kRamp:
      return 2;
    case TerrainType::kSlope:
      return 1;
    case TerrainType::kRigid:
      return 0;
  }
  return 0;
}

// IMU sample times: `rate` samples per second from t = 0, `n` samples in all.
struct SampleClock {
  double rate = 0.0;
  int64_t n = 0;
  // Time of sample k.
  Timestamp TimeNs(int64_t k) const {
    return static_cast<Timestamp>(std::llround(static_cast<double>(k) * 1e9 / rate));
  }
};

// Locates the IMU and camera on the robot and finds its standing posture (legs, IK seeds).
LegSetup SetUpFrames(const RobotModel& robot, const SimulatorOptions& options,
                     SimulationTruth* truth) {
  truth->T_B_I = options.imu_frame.empty()
                     ? Eigen::Isometry3d::Identity()
                     : FramePose(robot, options.urdf, options.imu_frame, "imu_frame");
  if (options.sensors.camera.enabled) {
    truth->T_B_C = FramePose(robot, options.urdf, options.camera_frame, "camera_frame");
  }
  LegSetup setup = SetUpLegs(robot, options);
  truth->ik_seeds = setup.seeds;
  return setup;
}

// Plans the motion (on a mine route in the mine), lays out the scene along it and builds the
// gait and base trajectory on that terrain.
void GenerateMotion(const ScenarioOptions& so, const CameraSimOptions& camera,
                    const LegSetup& setup, SimulationTruth* truth) {
  const uint32_t seed = so.seed;
  MineRoute route;
  if (so.scenario == Scenario::kMine) {
    Random rng_route(seed, kStreamRoute);
    route =
        GenerateMineRoute(so.terrain, so.duration_s * so.motion.max_speed_mps + 60.0, &rng_route);
  }
  Random rng_plan(seed, kStreamPlan);
  truth->plan = PlanMotion(so, so.scenario == Scenario::kMine ? &route : nullptr, &rng_plan);
  Random rng_scene(seed, kStreamScene);
  truth->scene = BuildScene(so, camera, truth->plan, std::move(route), &rng_scene);
  Random rng_gait(seed, kStreamGait);
  truth->gait =
      BuildGait(so, truth->plan, truth->scene, setup.legs, setup.base_height_m, &rng_gait);
  Random rng_board(seed, kStreamBoardSlip);
  truth->drift = BoardDrift(
      SampleBoardSlides(so.terrain, truth->scene, truth->gait.base, so.duration_s, &rng_board));
  if (camera.room_pillars > 0) {
    // Clear of the true path, board slides included.
    std::vector<Eigen::Vector2d> walked;
    for (double t = 0.0; t <= so.duration_s; t += 0.05) {
      walked.push_back(truth->drift.Apply(truth->gait.base.Evaluate(t)).p_W_B.head<2>());
    }
    Random rng_pillars(seed, kStreamPillars);
    AddPillars(camera, walked, &rng_pillars, &truth->scene);
  }
}

// Column of each leg joint in the sequence's joint vector, per leg.
std::vector<std::vector<int>> LegColumns(const RobotModel& robot,
                                         const std::vector<std::string>& joint_names) {
  std::vector<std::vector<int>> leg_columns(robot.NumLegs());
  for (int l = 0; l < robot.NumLegs(); ++l) {
    for (const std::string& j : robot.LegJointNames(l)) {
      leg_columns[l].push_back(static_cast<int>(
          std::find(joint_names.begin(), joint_names.end(), j) - joint_names.begin()));
    }
  }
  return leg_columns;
}

// Names the sequence's joint and contact channels and reserves room for n_samples samples.
void SetUpSequence(const SimulatorOptions& options, const RobotModel& robot, int64_t n_samples,
                   SimulationResult* result) {
  Sequence& seq = result->sequence;
  SimulationTruth& truth = result->truth;
  const int n_legs = robot.NumLegs();
  seq.joints.names = robot.AllLegJointNames();
  seq.joints.has_velocity = true;
  seq.joints.has_torque = options.sensors.joints.torques;
  seq.contacts.feet = robot.FootNames();
  seq.imu.reserve(n_samples);
  seq.joints.samples.reserve(n_samples);
  seq.contacts.samples.reserve(n_samples);
  seq.groundtruth.reserve(n_samples);
  if (options.keep_sample_truth) {
    truth.feet_W.assign(n_legs, {});
    truth.feet_v_W.assign(n_legs, {});
    truth.in_stance.assign(n_legs, {});
    for (int l = 0; l < n_legs; ++l) {
      truth.feet_W[l].reserve(n_samples);
      truth.feet_v_W[l].reserve(n_samples);
      truth.in_stance[l].reserve(n_samples);
    }
    truth.joints.reserve(n_samples);
    truth.imu.reserve(n_samples);
  }
}

// One decaying vibration per touchdown (after each leg's first stance), in time order.
std::vector<Vibration> SampleVibrations(const ImuSimOptions& io, const GaitPlan& gait,
                                        uint32_t seed) {
  std::vector<Vibration> vibrations;
  Random rng_vib(seed, kStreamVibration);
  std::vector<double> touchdowns;
  for (const LegSchedule& s : gait.schedules) {
    for (size_t i = 1; i < s.stances.size(); ++i) touchdowns.push_back(s.stances[i].t_td);
  }
  std::sort(touchdowns.begin(), touchdowns.end());
  for (double t0 : touchdowns) {
    Vibration v;
    v.t0 = t0;
    v.freq = rng_vib.Uniform(io.vibration_min_hz, io.vibration_max_hz);
    v.amplitude = rng_vib.Uniform(io.vibration_min_amplitude, io.vibration_max_amplitude);
    // Harder impacts at higher speed.
    const double speed = gait.base.Evaluate(t0).v_W_B.head<2>().norm();
    v.amplitude *=
        io.vibration_rest_fraction + (1.0 - io.vibration_rest_fraction) *
                                         std::min(speed / io.vibration_reference_speed_mps, 1.5);
    v.decay = rng_vib.Uniform(io.vibration_min_decay_s, io.vibration_max_decay_s);
    v.phase = rng_vib.Uniform(0.0, 2.0 * M_PI);
    v.accel_dir_B = Eigen::Vector3d(rng_vib.Normal(0.3), rng_vib.Normal(0.3), 1.0).normalized();
    v.gyro_axis_B = rng_vib.UnitVector();
    vibrations.push_back(v);
  }
  return vibrations;
}

// The IMU-rate channels of one run (joints, contacts, IMU, ground truth) and the state their
// models carry from sample to sample: random streams, IMU biases, IK seeds and cursors.
class SensorSampler {
 public:
  SensorSampler(const SimulatorOptions& options, const RobotModel& robot, const LegSetup& setup,
                const SampleClock& clock, SimulationResult* result);

  // Samples every channel at every sample time; returns the terrain label of each sample.
  // `progress` (may be empty) gets the fraction of samples done, about every 1 %.
  std::vector<TerrainType> Run(const std::function<void(double)>& progress);

 private:
  // True feet, joint angles and rates (IK) and torques at t; the terrain label under the robot.
  // The legs move as planned (`st`, relative to the feet); the true feet are carried by the
  // board drift like the base (board_slip.h).
  JointState SampleLegs(Timestamp t_ns, double t, const BaseState& st, TerrainType* label);
  // Writes the encoder measurement of the true joint state: noise and quantisation.
  void MeasureJoints(const JointState& js);
  // Writes the contact probabilities of the detected stances, with noise.
  void SampleContacts(Timestamp t_ns, double t);
  // Writes the IMU: exact kinematics of the IMU point, then bias, noise and touchdown vibration.
  void SampleImu(Timestamp t_ns, double t, const BaseState& st);
  // Adds the touchdown vibrations still ringing at t to an IMU measurement.
  void AddVibrations(double t, ImuSample* meas);
  // Writes the ground-truth pose, velocity and the current IMU biases.
  void WriteGroundTruth(Timestamp t_ns, const BaseState& st);
  // Advances the bias random walk by one sample.
  void WalkBiases();

  const SimulatorOptions& options_;
  const RobotModel& robot_;
  const ImuSimOptions& io_;
  const JointSimOptions& jo_;
  const ContactSimOptions& contacts_;
  const SampleClock clock_;
  Sequence& seq_;
  SimulationTruth& truth_;
  SimulationStats& stats_;
  const Scene& scene_;
  const BaseTrajectory& base_;
  const BoardDrift& drift_;
  const int n_legs_;
  const std::vector<std::vector<int>> leg_columns_;
  const Eigen::Vector3d g_W_{0.0, 0.0, -kGravity};

  // IMU model state.
  Random rng_imu_;
  Eigen::Vector3d b_g_, b_a_;
  double sigma_g_ = 0.0, sigma_a_ = 0.0, rw_g_ = 0.0, rw_a_ = 0.0;
  Eigen::Matrix3d R_B_I_;
  Eigen::Vector3d p_B_I_;
  std::vector<Vibration> vibrations_;
  size_t vib_first_ = 0;

  // Joints and contacts.
  Random rng_joints_;
  double q_step_ = 0.0;
  Eigen::VectorXd q_offset_;  // per-joint encoder calibration offset, constant over the sequence
  Random rng_contacts_;
  std::vector<std::vector<DetectedStance>> detected_;
  std::vector<int> contact_cursor_, foot_cursor_;
  std::vector<Eigen::VectorXd> q_prev_;
  std::vector<FootRoll> roll_;  // empty for point feet
};

SensorSampler::SensorSampler(const SimulatorOptions& options, const RobotModel& robot,
                             const LegSetup& setup, const SampleClock& clock,
                             SimulationResult* result)
    : options_(options),
      robot_(robot),
      io_(options.sensors.imu),
      jo_(options.sensors.joints),
      contacts_(options.sensors.contacts),
      clock_(clock),
      seq_(result->sequence),
      truth_(result->truth),
      stats_(result->truth.stats),
      scene_(result->truth.scene),
      base_(result->truth.gait.base),
      drift_(result->truth.drift),
      n_legs_(robot.NumLegs()),
      leg_columns_(LegColumns(robot, result->sequence.joints.names)),
      rng_imu_(options.scenario.seed, kStreamImu),
      b_g_(rng_imu_.UnitVector() * rng_imu_.Uniform(io_.min_gyro_bias, io_.max_gyro_bias)),
      b_a_(rng_imu_.UnitVector() * rng_imu_.Uniform(io_.min_accel_bias, io_.max_accel_bias)),
      rng_joints_(options.scenario.seed, kStreamJoints),
      rng_contacts_(options.scenario.seed, kStreamContacts),
      detected_(robot.NumLegs()),
      contact_cursor_(robot.NumLegs(), 0),
      foot_cursor_(robot.NumLegs(), 0),
      q_prev_(setup.seeds) {
  if (jo_.foot_radius_m > 0.0) roll_.assign(n_legs_, FootRoll(jo_.foot_radius_m));
  const uint32_t seed = options.scenario.seed;
  const double rate = clock.rate;
  const double dt = 1.0 / rate;
  sigma_g_ = io_.white_noise ? io_.gyroscope_noise_density * std::sqrt(rate) : 0.0;
  sigma_a_ = io_.white_noise ? io_.accelerometer_noise_density * std::sqrt(rate) : 0.0;
  rw_g_ = io_.bias_random_walk ? io_.gyroscope_random_walk * std::sqrt(dt) : 0.0;
  rw_a_ = io_.bias_random_walk ? io_.accelerometer_random_walk * std::sqrt(dt) : 0.0;
  R_B_I_ = truth_.T_B_I.linear();
  p_B_I_ = truth_.T_B_I.translation();
  if (io_.touchdown_vibration) vibrations_ = SampleVibrations(io_, truth_.gait, seed);
  q_step_ = jo_.encoder_bits > 0 ? 2.0 * M_PI / std::pow(2.0, jo_.encoder_bits) : 0.0;
  // Own stream, so that the joint noise (and everything else) is the same with and without.
  Random rng_offsets(seed, kStreamJointOffsets);
  q_offset_ =
      Eigen::VectorXd::Zero(static_cast<Eigen::Index>(result->sequence.joints.names.size()));
  if (jo_.encoder_offset_rad > 0.0) {
    for (Eigen::Index j = 0; j < q_offset_.size(); ++j) {
      q_offset_[j] = rng_offsets.Normal(jo_.encoder_offset_rad);
    }
  }
  for (int l = 0; l < n_legs_; ++l) {
    detected_[l] =
        DetectStances(truth_.gait.schedules[l], contacts_, base_.t_begin(), &rng_contacts_);
  }
}

std::vector<TerrainType> SensorSampler::Run(const std::function<void(double)>& progress) {
  // Terrain labels per sample (run-length encoded into the terrain intervals later).
  std::vector<TerrainType> labels;
  labels.reserve(clock_.n);
  stats_.min_height_m = std::numeric_limits<double>::infinity();
  stats_.max_height_m = -std::numeric_limits<double>::infinity();
  const int64_t progress_step = std::max<int64_t>(1, clock_.n / 100);
  for (int64_t k = 0; k < clock_.n; ++k) {
    if (progress && k % progress_step == 0) progress(static_cast<double>(k) / clock_.n);
    const Timestamp t_ns = clock_.TimeNs(k);
    const double t = ToSeconds(t_ns);
    // Planned motion for the legs; the board drift carries the base, the IMU and the truth.
    const BaseState planned = base_.Evaluate(t);
    const BaseState st = drift_.Apply(planned);
    TerrainType label = TerrainType::kRigid;
    JointState js = SampleLegs(t_ns, t, planned, &label);
    labels.push_back(label);
    MeasureJoints(js);
    if (options_.keep_sample_truth) truth_.joints.push_back(std::move(js));
    SampleContacts(t_ns, t);
    SampleImu(t_ns, t, st);
    WriteGroundTruth(t_ns, st);
    WalkBiases();
  }
  return labels;
}

JointState SensorSampler::SampleLegs(Timestamp t_ns, double t, const BaseState& st,
                                     TerrainType* label_out) {
  const Eigen::Matrix3d& R = st.R_W_B;
  const std::vector<std::string>& joint_names = seq_.joints.names;
  JointState js;
  js.t_ns = t_ns;
  js.q.resize(joint_names.size());
  js.dq.resize(joint_names.size());
  if (jo_.torques) js.tau = Eigen::VectorXd::Zero(joint_names.size());
  int n_stance = 0;
  std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>> jacobians(n_legs_);
  std::vector<bool> stance_legs(n_legs_, false);
  TerrainType label = scene_.terrain.TypeAt(st.p_W_B.head<2>());
  const double ground = scene_.terrain.Height(st.p_W_B.head<2>());
  stats_.min_height_m = std::min(stats_.min_height_m, ground);
  stats_.max_height_m = std::max(stats_.max_height_m, ground);
  // The board drift of the true feet (only the truth records need it).
  Eigen::Vector3d drift = Eigen::Vector3d::Zero(), drift_v = Eigen::Vector3d::Zero(), drift_a;
  if (options_.keep_sample_truth) drift_.Evaluate(t, &drift, &drift_v, &drift_a);
  for (int l = 0; l < n_legs_; ++l) {
    Eigen::Vector3d v_W;
    bool stance = false;
    Eigen::Vector3d p_W =
        FootState(truth_.gait.schedules[l], base_, t, &v_W, &foot_cursor_[l], &stance);
    if (!roll_.empty()) {
      const std::vector<Stance>& stances = truth_.gait.schedules[l].stances;
      const size_t c = static_cast<size_t>(foot_cursor_[l]);
      const double t_td = c + 1 < stances.size() ? stances[c + 1].t_td : stances[c].t_lo;
      Eigen::Vector3d rate;
      p_W += roll_[l].Offset(stance, t, stances[c].t_lo, t_td, &rate);
      v_W += rate;
    }
    const Eigen::Vector3d p_B = R.transpose() * (p_W - st.p_W_B);
    const Eigen::Vector3d v_B = R.transpose() * (v_W - st.v_W_B) - st.omega_B.cross(p_B);
    Eigen::VectorXd q;
    if (!robot_.InverseKinematics(l, p_B, q_prev_[l], &q, 1e-9, 50)) {
      if (stats_.ik_failures++ == 0) {
        stats_.first_ik_failure_s = t;
        stats_.first_ik_failure_foot = robot_.FootNames()[l];
      }
    }
    Eigen::Matrix<double, 3, Eigen::Dynamic> J;
    const Eigen::Vector3d p_fk = robot_.FootPosition(l, q, &J);
    stats_.max_ik_error_m = std::max(stats_.max_ik_error_m, (p_fk - p_B).norm());
    // q̇ = J⁺ ṗ_B (exact inverse for 3-DoF legs, minimum norm otherwise).
    const Eigen::VectorXd dq = J.completeOrthogonalDecomposition().solve(v_B);
    q_prev_[l] = q;
    if (!roll_.empty()) roll_[l].Advance(stance, t, R * robot_.FootOrientation(l, q));
    jacobians[l] = J;
    stance_legs[l] = stance;
    n_stance += stance ? 1 : 0;
    for (size_t j = 0; j < leg_columns_[l].size(); ++j) {
      js.q[leg_columns_[l][j]] = q[j];
      js.dq[leg_columns_[l][j]] = dq[j];
    }
    const TerrainType foot_label = scene_.terrain.TypeAt(p_W.head<2>());
    if (LabelRank(foot_label) > LabelRank(label)) label = foot_label;
    if (options_.keep_sample_truth) {
      truth_.feet_W[l].push_back(p_W + drift);
      truth_.feet_v_W[l].push_back(v_W + drift_v);
      truth_.in_stance[l].push_back(stance ? 1 : 0);
    }
  }
  *label_out = label;
  if (jo_.torques && n_stance > 0) {
    // Ground reaction force per stance foot (in B) carrying the base: m (a − g) / n_stance.
    const Eigen::Vector3d F_B = R.transpose() * (jo_.robot_mass_kg * (st.a_W_B - g_W_)) / n_stance;
    for (int l = 0; l < n_legs_; ++l) {
      if (!stance_legs[l]) continue;
      const Eigen::VectorXd tau = -jacobians[l].transpose() * F_B;
      for (size_t j = 0; j < leg_columns_[l].size(); ++j) js.tau[leg_columns_[l][j]] = tau[j];
    }
  }
  return js;
}

void SensorSampler::MeasureJoints(const JointState& js) {
  JointState measured = js;
  for (Eigen::Index j = 0; j < measured.q.size(); ++j) {
    double q = measured.q[j] + q_offset_[j] + rng_joints_.Normal(jo_.position_noise);
    if (q_step_ > 0.0) q = q_step_ * std::round(q / q_step_);
    measured.q[j] = q;
    measured.dq[j] += rng_joints_.Normal(jo_.velocity_noise);
  }
  if (jo_.torques) {
    for (Eigen::Index j = 0; j < measured.tau.size(); ++j) {
      measured.tau[j] += rng_joints_.Normal(jo_.torque_noise);
    }
  }
  seq_.joints.samples.push_back(std::move(measured));
}

void SensorSampler::SampleContacts(Timestamp t_ns, double t) {
  ContactState cs;
  cs.t_ns = t_ns;
  cs.values.resize(n_legs_);
  for (int l = 0; l < n_legs_; ++l) {
    const double p =
        ContactProbability(detected_[l], t, contacts_.edge_time_s, &contact_cursor_[l]) +
        rng_contacts_.Normal(contacts_.noise);
    cs.values[l] = std::clamp(p, 0.0, 1.0);
  }
  seq_.contacts.samples.push_back(std::move(cs));
}

void SensorSampler::SampleImu(Timestamp t_ns, double t, const BaseState& st) {
  const Eigen::Matrix3d& R = st.R_W_B;
  const Eigen::Vector3d& w = st.omega_B;
  const Eigen::Vector3d a_W_I =
      st.a_W_B + R * (st.alpha_B.cross(p_B_I_) + w.cross(w.cross(p_B_I_)));
  const Eigen::Matrix3d R_W_I = R * R_B_I_;
  ImuSample ideal;
  ideal.t_ns = t_ns;
  ideal.gyro = R_B_I_.transpose() * w;
  ideal.accel = R_W_I.transpose() * (a_W_I - g_W_);
  ImuSample meas = ideal;
  meas.gyro += b_g_ + rng_imu_.Normal3(sigma_g_);
  meas.accel += b_a_ + rng_imu_.Normal3(sigma_a_);
  AddVibrations(t, &meas);
  seq_.imu.push_back(meas);
  if (options_.keep_sample_truth) truth_.imu.push_back(ideal);
}

void SensorSampler::AddVibrations(double t, ImuSample* meas) {
  while (vib_first_ < vibrations_.size() &&
         t - vibrations_[vib_first_].t0 > 8.0 * io_.vibration_max_decay_s) {
    ++vib_first_;
  }
  for (size_t i = vib_first_; i < vibrations_.size() && vibrations_[i].t0 <= t; ++i) {
    const Vibration& v = vibrations_[i];
    const double tau = t - v.t0;
    const double s =
        v.amplitude * std::exp(-tau / v.decay) * std::sin(2.0 * M_PI * v.freq * tau + v.phase);
    meas->accel += R_B_I_.transpose() * (s * v.accel_dir_B);
    meas->gyro += R_B_I_.transpose() * (s * io_.vibration_gyro_ratio * v.gyro_axis_B);
  }
}

void SensorSampler::WriteGroundTruth(Timestamp t_ns, const BaseState& st) {
  GroundTruthState gt;
  gt.t_ns = t_ns;
  gt.p_W = st.p_W_B;
  gt.q_W = Eigen::Quaterniond(st.R_W_B).normalized();
  if (gt.q_W.w() < 0.0) gt.q_W.coeffs() *= -1.0;
  gt.has_velocity = true;
  gt.v_W = st.v_W_B;
  gt.has_biases = true;
  gt.b_g = b_g_;
  gt.b_a = b_a_;
  seq_.groundtruth.push_back(gt);
}

void SensorSampler::WalkBiases() {
  b_g_ += rng_imu_.Normal3(rw_g_);
  b_a_ += rng_imu_.Normal3(rw_a_);
}

// Largest normalised radius of the image (corners), with a margin: beyond it the distortion
// polynomial is not trusted, so such points are never "seen" even if they map inside the image.
double MaxImageRadius(const PinholeRadtanCamera& camera, const CameraSimOptions& co) {
  double r_max = 0.0;
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(co.width, 0), Eigen::Vector2d(0, co.height),
        Eigen::Vector2d(co.width, co.height)}) {
    Eigen::Vector3d ray;
    if (camera.Unproject(corner, &ray)) r_max = std::max(r_max, ray.head<2>().norm());
  }
  return r_max > 0.0 ? 1.1 * r_max : 2.0;
}

// Camera feature tracks of one run, frame by frame: landmark visibility, track births and
// deaths, and the noisy observations.
class FeatureTracker {
 public:
  FeatureTracker(const SimulatorOptions& options, SimulationResult* result);

  // Simulates every camera frame of the sequence; `progress` (may be empty) gets the fraction
  // of frames done, about every 1 %.
  void Run(const std::function<void(double)>& progress);

 private:
  struct Track {
    int64_t id;
    int age;
  };

  // Landmarks worth testing from base position p_W_B: everything in the room; the current and
  // neighbouring tunnel segments in the mine (rock occludes the rest). Sorted.
  const std::vector<int>& CandidateLandmarks(const Eigen::Vector3d& p_W_B,
                                             std::vector<int>* candidates);
  // Pixel positions of the landmarks the camera sees at base state st, by landmark.
  std::map<int, Eigen::Vector2d> VisibleLandmarks(const BaseState& st);
  // Ends the tracks that left the view, got too old or are lost by chance, and starts new ones
  // on fresh visible landmarks up to the target count (scaled by fade).
  void UpdateTracks(const std::map<int, Eigen::Vector2d>& visible, double fade);
  // Writes one observation per active track (noisy or an outlier), in track order.
  void Observe(Timestamp t_ns, const std::map<int, Eigen::Vector2d>& visible);

  const CameraSimOptions& co_;
  const double duration_s_;
  const Scene& scene_;
  const BaseTrajectory& base_;
  Sequence& seq_;
  SimulationTruth& truth_;
  SimulationStats& stats_;
  const PinholeRadtanCamera camera_;
  const double r_max_;
  Random rng_cam_;
  const Eigen::Matrix3d R_B_C_;
  const Eigen::Vector3d p_B_C_;
  std::map<int, Track> active_;  // by landmark (ordered: deterministic)
  int64_t next_track_ = 0;
  int route_hint_ = 0;
  std::vector<int> all_;  // every landmark index
};

FeatureTracker::FeatureTracker(const SimulatorOptions& options, SimulationResult* result)
    : co_(options.sensors.camera),
      duration_s_(options.scenario.duration_s),
      scene_(result->truth.scene),
      base_(result->truth.gait.base),
      seq_(result->sequence),
      truth_(result->truth),
      stats_(result->truth.stats),
      camera_(co_.width, co_.height, co_.fx, co_.fy, co_.cx, co_.cy, co_.distortion),
      r_max_(MaxImageRadius(camera_, co_)),
      rng_cam_(options.scenario.seed, kStreamCamera),
      R_B_C_(result->truth.T_B_C.linear()),
      p_B_C_(result->truth.T_B_C.translation()),
      all_(result->truth.scene.landmarks.size()) {
  for (size_t i = 0; i < all_.size(); ++i) all_[i] = static_cast<int>(i);
}

void FeatureTracker::Run(const std::function<void(double)>& progress) {
  const int64_t n_frames = static_cast<int64_t>(std::floor(duration_s_ * co_.rate_hz + 1e-9)) + 1;
  const int64_t progress_step = std::max<int64_t>(1, n_frames / 100);
  for (int64_t f = 0; f < n_frames; ++f) {
    if (progress && f % progress_step == 0) progress(static_cast<double>(f) / n_frames);
    const Timestamp t_ns =
        static_cast<Timestamp>(std::llround(static_cast<double>(f) * 1e9 / co_.rate_hz));
    const double t = ToSeconds(t_ns);
    ++stats_.num_frames;
    bool blackout = false;
    const double fade = BlackoutFade(scene_.blackouts, t, co_.fade_s, &blackout);
    if (blackout) {
      active_.clear();
      continue;
    }
    const std::map<int, Eigen::Vector2d> visible =
        VisibleLandmarks(truth_.drift.Apply(base_.Evaluate(t)));
    UpdateTracks(visible, fade);
    Observe(t_ns, visible);
  }
  stats_.num_features = static_cast<int64_t>(seq_.features.size());
}

const std::vector<int>& FeatureTracker::CandidateLandmarks(const Eigen::Vector3d& p_W_B,
                                                           std::vector<int>* candidates) {
  if (scene_.landmarks_by_region.empty()) return all_;
  int seg = 0;
  scene_.route.Project(p_W_B.head<2>(), &seg, route_hint_);
  route_hint_ = seg;
  for (int r = std::max(0, seg - 1);
       r <= std::min(static_cast<int>(scene_.landmarks_by_region.size()) - 1, seg + 1); ++r) {
    const std::vector<int>& ids = scene_.landmarks_by_region[r];
    candidates->insert(candidates->end(), ids.begin(), ids.end());
  }
  std::sort(candidates->begin(), candidates->end());
  return *candidates;
}

std::map<int, Eigen::Vector2d> FeatureTracker::VisibleLandmarks(const BaseState& st) {
  const Eigen::Matrix3d R_W_C = st.R_W_B * R_B_C_;
  const Eigen::Vector3d p_W_C = st.p_W_B + st.R_W_B * p_B_C_;
  std::vector<int> candidates;
  std::map<int, Eigen::Vector2d> visible;
  for (int id : CandidateLandmarks(st.p_W_B, &candidates)) {
    const Landmark& lm = scene_.landmarks[id];
    const Eigen::Vector3d d = lm.p_W - p_W_C;
    const double range = d.norm();
    if (range < co_.min_range_m || range > co_.max_range_m) continue;
    if (-lm.n_W.dot(d) < co_.min_view_cosine * range) continue;
    if (!scene_.pillars.empty() && PillarOccludes(scene_.pillars, p_W_C, lm.p_W)) continue;
    const Eigen::Vector3d p_C = R_W_C.transpose() * d;
    if (p_C.z() < 0.1) continue;
    if (std::hypot(p_C.x() / p_C.z(), p_C.y() / p_C.z()) > r_max_) continue;
    Eigen::Vector2d uv;
    if (!camera_.Project(p_C, &uv) || !camera_.IsInImage(uv, co_.border_px)) continue;
    visible.emplace(id, uv);
  }
  return visible;
}

void FeatureTracker::UpdateTracks(const std::map<int, Eigen::Vector2d>& visible, double fade) {
  std::vector<int> ended;  // sorted: active_ is ordered by landmark
  for (auto it = active_.begin(); it != active_.end();) {
    const bool lost = !visible.count(it->first) ||
                      it->second.age + 1 >= co_.max_track_length_frames ||
                      rng_cam_.Bernoulli(1.0 / co_.mean_track_length_frames);
    if (lost) {
      ended.push_back(it->first);
      it = active_.erase(it);
    } else {
      ++it->second.age;
      ++it;
    }
  }
  const int target = static_cast<int>(std::round(co_.target_features * fade));
  if (static_cast<int>(active_.size()) >= target) return;
  std::vector<int> fresh;
  for (const auto& [id, uv] : visible) {
    if (!active_.count(id) && !std::binary_search(ended.begin(), ended.end(), id)) {
      fresh.push_back(id);
    }
  }
  for (int i = static_cast<int>(fresh.size()) - 1; i > 0; --i) {
    std::swap(fresh[i], fresh[rng_cam_.UniformInt(i + 1)]);
  }
  for (size_t i = 0; i < fresh.size() && static_cast<int>(active_.size()) < target; ++i) {
    active_.emplace(fresh[i], Track{next_track_++, 0});
    ++stats_.num_tracks;
  }
}

void FeatureTracker::Observe(Timestamp t_ns, const std::map<int, Eigen::Vector2d>& visible) {
  std::vector<std::pair<int64_t, int>> order;
  for (const auto& [id, track] : active_) order.emplace_back(track.id, id);
  std::sort(order.begin(), order.end());
  for (const auto& [track_id, id] : order) {
    FeatureTruth ft;
    ft.landmark = id;
    ft.uv_true = visible.at(id);
    Eigen::Vector2d uv;
    if (rng_cam_.Bernoulli(co_.outlier_fraction)) {
      ft.outlier = true;
      uv = Eigen::Vector2d(rng_cam_.Uniform(0.0, co_.width), rng_cam_.Uniform(0.0, co_.height));
    } else {
      uv = ft.uv_true +
           Eigen::Vector2d(rng_cam_.Normal(co_.pixel_noise), rng_cam_.Normal(co_.pixel_noise));
    }
    if (!camera_.IsInImage(uv)) continue;
    FeatureObservation obs;
    obs.t_ns = t_ns;
    obs.camera_id = 0;
    obs.track_id = track_id;
    obs.uv = uv;
    seq_.features.push_back(obs);
    truth_.features.push_back(ft);
  }
}

// Terrain intervals: the per-sample labels run-length encoded, plus the visual blackouts, in
// start order.
void WriteTerrainIntervals(const SampleClock& clock, const std::vector<TerrainType>& labels,
                           const std::vector<Blackout>& blackouts, Sequence* seq,
                           SimulationStats* stats) {
  const int64_t n_samples = clock.n;
  for (int64_t k = 0; k < n_samples;) {
    int64_t e = k;
    while (e < n_samples && labels[e] == labels[k]) ++e;
    TerrainInterval ti;
    ti.t_start_ns = clock.TimeNs(k);
    ti.t_end_ns = e < n_samples ? clock.TimeNs(e) : clock.TimeNs(n_samples - 1) + clock.TimeNs(1);
    ti.terrain = TerrainName(labels[k]);
    seq->terrain.push_back(ti);
    k = e;
  }
  for (const Blackout& b : blackouts) {
    TerrainInterval ti;
    ti.t_start_ns = FromSeconds(b.t_start);
    ti.t_end_ns = FromSeconds(b.t_end);
    ti.terrain = "blackout";
    seq->terrain.push_back(ti);
    stats->blackout_s += b.t_end - b.t_start;
  }
  std::stable_sort(seq->terrain.begin(), seq->terrain.end(),
                   [](const TerrainInterval& a, const TerrainInterval& b) {
                     return a.t_start_ns < b.t_start_ns;
                   });
}

// Slip and sink events of every foot and the board slips (foot "all") in start order; counts
// the stances, slips, sinks and board slips.
void WriteFootEvents(const RobotModel& robot, const GaitPlan& gait, const BoardDrift& drift,
                     double duration_s, Sequence* seq, SimulationStats* stats) {
  for (const BoardSlide& b : drift.slides()) {
    FootEvent e;
    e.t_start_ns = FromSeconds(b.t_start);
    e.t_end_ns = FromSeconds(b.t_start + b.duration);
    e.foot = kAllFeet;
    e.type = "board_slip";
    e.magnitude = b.peak_speed;
    seq->events.push_back(e);
    ++stats->num_board_slips;
  }
  for (int l = 0; l < robot.NumLegs(); ++l) {
    for (const Stance& s : gait.schedules[l].stances) {
      if (s.t_td >= 0.0 && s.t_td <= duration_s) ++stats->num_stances;
      if (s.has_slip) {
        FootEvent e;
        e.t_start_ns = FromSeconds(s.slip.t_start);
        e.t_end_ns = FromSeconds(s.slip.t_start + s.slip.duration);
        e.foot = robot.FootNames()[l];
        e.type = "slip";
        e.magnitude = s.slip.peak_speed;
        seq->events.push_back(e);
        ++stats->num_slips;
      }
      if (s.has_sink) {
        FootEvent e;
        e.t_start_ns = FromSeconds(s.sink.t_start);
        e.t_end_ns = FromSeconds(s.sink.t_start + s.sink.duration);
        e.foot = robot.FootNames()[l];
        e.type = "sink";
        e.magnitude = s.sink.depth;
        seq->events.push_back(e);
        ++stats->num_sinks;
      }
    }
  }
  std::stable_sort(
      seq->events.begin(), seq->events.end(),
      [](const FootEvent& a, const FootEvent& b) { return a.t_start_ns < b.t_start_ns; });
}

// Counts the standstills and measures the walked distance and top speed within the sequence.
void CountMotionStats(const GaitPlan& gait, const MotionPlan& plan, double duration_s,
                      SimulationStats* stats) {
  for (const StandWindow& w : gait.stands) {
    if (w.t_end > 0.0 && w.t_start < duration_s) ++stats->num_stands;
  }
  for (int k = 1; k < plan.size(); ++k) {
    const double tk = plan.KnotTime(k);
    if (tk <= 0.0 || tk > duration_s) continue;
    stats->distance_m += (plan.pose[k] - plan.pose[k - 1]).head<2>().norm();
    stats->max_speed_mps = std::max(stats->max_speed_mps, plan.twist[k].head<2>().norm());
  }
}

// Calibration written with the sequence: robot, IMU, joint and contact noise, the camera and the
// ground-truth frame.
void WriteCalibration(const SimulatorOptions& options, const RobotModel& robot,
                      const SimulationTruth& truth, double rate, Calibration* cal) {
  const SensorOptions& sen = options.sensors;
  const ImuSimOptions& io = sen.imu;
  const JointSimOptions& jo = sen.joints;
  cal->has_robot = true;
  std::error_code ec;
  const fs::path urdf_abs = fs::weakly_canonical(fs::absolute(options.urdf), ec);
  cal->robot.urdf = ec ? options.urdf : urdf_abs.string();
  cal->robot.base_frame = options.base_frame;
  cal->robot.feet = robot.FootNames();
  cal->imu.frame = options.imu_frame;
  cal->imu.T_B_I = truth.T_B_I;
  cal->imu.rate_hz = rate;
  cal->imu.gyroscope_noise_density = io.gyroscope_noise_density;
  cal->imu.gyroscope_random_walk = io.gyroscope_random_walk;
  cal->imu.accelerometer_noise_density = io.accelerometer_noise_density;
  cal->imu.accelerometer_random_walk = io.accelerometer_random_walk;
  cal->joints.position_noise = jo.position_noise > 0.0 ? jo.position_noise : 1e-6;
  cal->joints.velocity_noise = jo.velocity_noise > 0.0 ? jo.velocity_noise : 1e-6;
  cal->contacts.type = ContactCalibration::Type::kProbability;
  cal->contacts.threshold = 0.5;
  if (sen.camera.enabled) {
    CameraCalibration cc;
    cc.id = 0;
    cc.model = "pinhole-radtan";
    cc.width = sen.camera.width;
    cc.height = sen.camera.height;
    cc.fx = sen.camera.fx;
    cc.fy = sen.camera.fy;
    cc.cx = sen.camera.cx;
    cc.cy = sen.camera.cy;
    cc.distortion = sen.camera.distortion;
    cc.frame = options.camera_frame;
    cc.T_B_C = truth.T_B_C;
    cc.pixel_noise = sen.camera.pixel_noise > 0.0 ? sen.camera.pixel_noise : 0.01;
    cal->cameras.push_back(cc);
  }
  cal->has_groundtruth = true;
  cal->groundtruth.frame = "base";
  cal->T_B_G = Eigen::Isometry3d::Identity();
}

// sequence.yaml's name, duration, description (what was simulated, with the run's statistics)
// and tags.
void WriteSequenceInfo(const SimulatorOptions& options, const RobotModel& robot,
                       const SampleClock& clock, const SimulationStats& stats, SequenceInfo* info) {
  const ScenarioOptions& so = options.scenario;
  const SensorOptions& sen = options.sensors;
  const std::string scenario_name = ScenarioName(so.scenario);
  std::ostringstream dur;
  dur << so.duration_s;
  info->name = !options.name.empty()
                   ? options.name
                   : scenario_name + "_" + dur.str() + "s_seed" + std::to_string(so.seed);
  info->duration_s = static_cast<double>(clock.TimeNs(clock.n - 1)) / 1e9;
  std::ostringstream desc;
  desc << "Simulated " << GaitName(so.gait.type) << " of the robot '" << robot.name() << "' ("
       << robot.NumLegs() << " legs), scenario '" << scenario_name << "', seed " << so.seed << ", "
       << FormatNumber(info->duration_s, 1) << " s, " << FormatNumber(stats.distance_m, 1)
       << " m walked, " << stats.num_slips << " slips, " << stats.num_sinks << " sinks, "
       << stats.num_stands << " standstills";
  if (stats.num_board_slips > 0) desc << ", " << stats.num_board_slips << " board slips";
  if (sen.camera.enabled) {
    if (stats.num_pillars > 0) desc << ", " << stats.num_pillars << " pillars";
    desc << ", " << stats.num_features << " features";
    if (stats.blackout_s > 0.0)
      desc << ", " << FormatNumber(stats.blackout_s, 1) << " s of visual blackout";
  }
  desc << ". Ground truth: base pose, velocity and the true IMU biases.";
  if (!options.command_line.empty()) desc << " Generated by: " << options.command_line;
  info->description = desc.str();
  info->tags = {"simulated", scenario_name, GaitName(so.gait.type)};
  if (sen.camera.enabled) info->tags.push_back("camera");
  if (stats.num_pillars > 0) info->tags.push_back("pillars");
  if (!sen.imu.white_noise && !sen.imu.touchdown_vibration && sen.joints.position_noise == 0.0) {
    info->tags.push_back("noise-free");
  }
  info->calibration = "calibration.yaml";
}

// Rounds what is written to the files' precision, so that the files equal the returned sequence.
void RoundOutputs(const OutputOptions& out, Sequence* seq) {
  for (ImuSample& s : seq->imu) {
    RoundAll(&s.gyro, out.imu_decimals);
    RoundAll(&s.accel, out.imu_decimals);
  }
  for (JointState& s : seq->joints.samples) {
    RoundAll(&s.q, out.joint_position_decimals);
    RoundAll(&s.dq, out.joint_velocity_decimals);
    RoundAll(&s.tau, out.joint_velocity_decimals);
  }
  for (ContactState& s : seq->contacts.samples) RoundAll(&s.values, out.contact_decimals);
  for (FeatureObservation& f : seq->features) RoundAll(&f.uv, out.pixel_decimals);
  for (GroundTruthState& g : seq->groundtruth) {
    RoundAll(&g.p_W, out.position_decimals);
    RoundAll(&g.v_W, out.position_decimals);
    Eigen::Vector4d c = g.q_W.coeffs();
    RoundAll(&c, out.quaternion_decimals);
    g.q_W.coeffs() = c;
    RoundAll(&g.b_g, out.bias_decimals);
    RoundAll(&g.b_a, out.bias_decimals);
  }
}

}  // namespace

bool SimulatorOptions::IsValid(std::string* why) const {
  if (!scenario.IsValid(why) || !sensors.IsValid(why) || !output.IsValid(why)) return false;
  auto fail = [why](const std::string& msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (urdf.empty()) return fail("urdf: expected the path of a robot URDF");
  if (base_frame.empty()) return fail("base_frame: expected a URDF link name");
  if (feet.empty()) return fail("feet: expected at least one foot frame");
  if (sensors.camera.enabled && camera_frame.empty()) {
    return fail("camera_frame: expected a URDF link for the camera (or disable the camera)");
  }
  return true;
}

SimulationResult Simulate(const SimulatorOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  std::string why;
  if (!options.IsValid(&why)) throw InputError("simulator options", 0, "", why);
  const ScenarioOptions& so = options.scenario;

  const RobotModel robot = RobotModel::FromUrdfFile(options.urdf, options.base_frame, options.feet);
  SimulationResult result;
  SimulationTruth& truth = result.truth;
  const LegSetup setup = SetUpFrames(robot, options, &truth);
  GenerateMotion(so, options.sensors.camera, setup, &truth);

  // IMU-rate channels, then the camera.
  SampleClock clock;
  clock.rate = options.sensors.imu.rate_hz;
  clock.n = static_cast<int64_t>(std::floor(so.duration_s * clock.rate + 1e-9)) + 1;
  SetUpSequence(options, robot, clock.n, &result);
  // Progress over the two time loops; the camera frames took about 30 % of the run time of a
  // 600 s mine sequence, the IMU-rate channels the rest.
  const bool camera = options.sensors.camera.enabled;
  const double sensor_share = camera ? 0.7 : 1.0;
  std::function<void(double)> sensor_progress, camera_progress;
  if (options.progress) {
    sensor_progress = [&](double f) { options.progress(sensor_share * f); };
    camera_progress = [&](double f) { options.progress(sensor_share + (1 - sensor_share) * f); };
  }
  const std::vector<TerrainType> labels =
      SensorSampler(options, robot, setup, clock, &result).Run(sensor_progress);
  if (camera) FeatureTracker(options, &result).Run(camera_progress);

  // Annotations, statistics, calibration and sequence info.
  Sequence& seq = result.sequence;
  SimulationStats& stats = truth.stats;
  WriteTerrainIntervals(clock, labels, truth.scene.blackouts, &seq, &stats);
  WriteFootEvents(robot, truth.gait, truth.drift, so.duration_s, &seq, &stats);
  stats.num_pillars = static_cast<int>(truth.scene.pillars.size());
  CountMotionStats(truth.gait, truth.plan, so.duration_s, &stats);
  WriteCalibration(options, robot, truth, clock.rate, &seq.calibration);
  WriteSequenceInfo(options, robot, clock, stats, &seq.info);
  if (options.output.round) RoundOutputs(options.output, &seq);
  if (options.progress) options.progress(1.0);
  stats.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace sim
}  // namespace vikd
