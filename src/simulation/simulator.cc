#include "vikd/simulation/simulator.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>
#include <utility>

#include "vikd/core/error.h"
#include "vikd/legs/robot_model.h"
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
  const SensorOptions& sen = options.sensors;
  const uint32_t seed = so.seed;

  const RobotModel robot = RobotModel::FromUrdfFile(options.urdf, options.base_frame, options.feet);
  SimulationResult result;
  SimulationTruth& truth = result.truth;
  truth.T_B_I = options.imu_frame.empty()
                    ? Eigen::Isometry3d::Identity()
                    : FramePose(robot, options.urdf, options.imu_frame, "imu_frame");
  if (sen.camera.enabled) {
    truth.T_B_C = FramePose(robot, options.urdf, options.camera_frame, "camera_frame");
  }
  const LegSetup setup = SetUpLegs(robot, options);
  truth.ik_seeds = setup.seeds;
  const int n_legs = robot.NumLegs();

  // ---- Plan, scene, gait. ----
  MineRoute route;
  if (so.scenario == Scenario::kMine) {
    Random rng_route(seed, kStreamRoute);
    route =
        GenerateMineRoute(so.terrain, so.duration_s * so.motion.max_speed_mps + 60.0, &rng_route);
  }
  Random rng_plan(seed, kStreamPlan);
  truth.plan = PlanMotion(so, so.scenario == Scenario::kMine ? &route : nullptr, &rng_plan);
  Random rng_scene(seed, kStreamScene);
  truth.scene = BuildScene(so, sen.camera, truth.plan, std::move(route), &rng_scene);
  Random rng_gait(seed, kStreamGait);
  truth.gait = BuildGait(so, truth.plan, truth.scene, setup.legs, setup.base_height_m, &rng_gait);
  const BaseTrajectory& base = truth.gait.base;
  const Scene& scene = truth.scene;

  // ---- Sequence skeleton. ----
  Sequence& seq = result.sequence;
  const double rate = sen.imu.rate_hz;
  const int64_t n_samples = static_cast<int64_t>(std::floor(so.duration_s * rate + 1e-9)) + 1;
  auto sample_time_ns = [rate](int64_t k) {
    return static_cast<Timestamp>(std::llround(static_cast<double>(k) * 1e9 / rate));
  };
  const std::vector<std::string> joint_names = robot.AllLegJointNames();
  seq.joints.names = joint_names;
  seq.joints.has_velocity = true;
  seq.joints.has_torque = sen.joints.torques;
  std::vector<std::vector<int>> leg_columns(n_legs);
  for (int l = 0; l < n_legs; ++l) {
    for (const std::string& j : robot.LegJointNames(l)) {
      leg_columns[l].push_back(static_cast<int>(
          std::find(joint_names.begin(), joint_names.end(), j) - joint_names.begin()));
    }
  }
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

  // ---- IMU model state. ----
  Random rng_imu(seed, kStreamImu);
  const ImuSimOptions& io = sen.imu;
  const double dt = 1.0 / rate;
  Eigen::Vector3d b_g = rng_imu.UnitVector() * rng_imu.Uniform(io.min_gyro_bias, io.max_gyro_bias);
  Eigen::Vector3d b_a =
      rng_imu.UnitVector() * rng_imu.Uniform(io.min_accel_bias, io.max_accel_bias);
  const double sigma_g = io.white_noise ? io.gyroscope_noise_density * std::sqrt(rate) : 0.0;
  const double sigma_a = io.white_noise ? io.accelerometer_noise_density * std::sqrt(rate) : 0.0;
  const double rw_g = io.bias_random_walk ? io.gyroscope_random_walk * std::sqrt(dt) : 0.0;
  const double rw_a = io.bias_random_walk ? io.accelerometer_random_walk * std::sqrt(dt) : 0.0;
  const Eigen::Matrix3d R_B_I = truth.T_B_I.linear();
  const Eigen::Vector3d p_B_I = truth.T_B_I.translation();
  const Eigen::Vector3d g_W(0.0, 0.0, -kGravity);

  std::vector<Vibration> vibrations;
  if (io.touchdown_vibration) {
    Random rng_vib(seed, kStreamVibration);
    std::vector<double> touchdowns;
    for (const LegSchedule& s : truth.gait.schedules) {
      for (size_t i = 1; i < s.stances.size(); ++i) touchdowns.push_back(s.stances[i].t_td);
    }
    std::sort(touchdowns.begin(), touchdowns.end());
    for (double t0 : touchdowns) {
      Vibration v;
      v.t0 = t0;
      v.freq = rng_vib.Uniform(io.vibration_min_hz, io.vibration_max_hz);
      v.amplitude = rng_vib.Uniform(io.vibration_min_amplitude, io.vibration_max_amplitude);
      // Harder impacts at higher speed.
      const double speed = truth.gait.base.Evaluate(t0).v_W_B.head<2>().norm();
      v.amplitude *=
          io.vibration_rest_fraction + (1.0 - io.vibration_rest_fraction) *
                                           std::min(speed / io.vibration_reference_speed_mps, 1.5);
      v.decay = rng_vib.Uniform(io.vibration_min_decay_s, io.vibration_max_decay_s);
      v.phase = rng_vib.Uniform(0.0, 2.0 * M_PI);
      v.accel_dir_B = Eigen::Vector3d(rng_vib.Normal(0.3), rng_vib.Normal(0.3), 1.0).normalized();
      v.gyro_axis_B = rng_vib.UnitVector();
      vibrations.push_back(v);
    }
  }
  size_t vib_first = 0;

  // ---- Joints and contacts. ----
  Random rng_joints(seed, kStreamJoints);
  const JointSimOptions& jo = sen.joints;
  const double q_step = jo.encoder_bits > 0 ? 2.0 * M_PI / std::pow(2.0, jo.encoder_bits) : 0.0;
  Random rng_contacts(seed, kStreamContacts);
  std::vector<std::vector<DetectedStance>> detected(n_legs);
  for (int l = 0; l < n_legs; ++l) {
    detected[l] =
        DetectStances(truth.gait.schedules[l], sen.contacts, base.t_begin(), &rng_contacts);
  }
  std::vector<int> contact_cursor(n_legs, 0), foot_cursor(n_legs, 0);
  std::vector<Eigen::VectorXd> q_prev = setup.seeds;

  // Terrain labels per sample (run-length encoded below).
  std::vector<TerrainType> labels;
  labels.reserve(n_samples);
  SimulationStats& stats = truth.stats;
  stats.min_height_m = std::numeric_limits<double>::infinity();
  stats.max_height_m = -std::numeric_limits<double>::infinity();

  for (int64_t k = 0; k < n_samples; ++k) {
    const Timestamp t_ns = sample_time_ns(k);
    const double t = ToSeconds(t_ns);
    const BaseState st = base.Evaluate(t);
    const Eigen::Matrix3d& R = st.R_W_B;

    // Feet and joints.
    JointState js;
    js.t_ns = t_ns;
    js.q.resize(joint_names.size());
    js.dq.resize(joint_names.size());
    if (jo.torques) js.tau = Eigen::VectorXd::Zero(joint_names.size());
    int n_stance = 0;
    std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>> jacobians(n_legs);
    std::vector<bool> stance_legs(n_legs, false);
    TerrainType label = scene.terrain.TypeAt(st.p_W_B.head<2>());
    const double ground = scene.terrain.Height(st.p_W_B.head<2>());
    stats.min_height_m = std::min(stats.min_height_m, ground);
    stats.max_height_m = std::max(stats.max_height_m, ground);
    for (int l = 0; l < n_legs; ++l) {
      Eigen::Vector3d v_W;
      bool stance = false;
      const Eigen::Vector3d p_W =
          FootState(truth.gait.schedules[l], base, t, &v_W, &foot_cursor[l], &stance);
      const Eigen::Vector3d p_B = R.transpose() * (p_W - st.p_W_B);
      const Eigen::Vector3d v_B = R.transpose() * (v_W - st.v_W_B) - st.omega_B.cross(p_B);
      Eigen::VectorXd q;
      if (!robot.InverseKinematics(l, p_B, q_prev[l], &q, 1e-9, 50)) {
        if (stats.ik_failures++ == 0) {
          stats.first_ik_failure_s = t;
          stats.first_ik_failure_foot = robot.FootNames()[l];
        }
      }
      Eigen::Matrix<double, 3, Eigen::Dynamic> J;
      const Eigen::Vector3d p_fk = robot.FootPosition(l, q, &J);
      stats.max_ik_error_m = std::max(stats.max_ik_error_m, (p_fk - p_B).norm());
      // q̇ = J⁺ ṗ_B (exact inverse for 3-DoF legs, minimum norm otherwise).
      const Eigen::VectorXd dq = J.completeOrthogonalDecomposition().solve(v_B);
      q_prev[l] = q;
      jacobians[l] = J;
      stance_legs[l] = stance;
      n_stance += stance ? 1 : 0;
      for (size_t j = 0; j < leg_columns[l].size(); ++j) {
        js.q[leg_columns[l][j]] = q[j];
        js.dq[leg_columns[l][j]] = dq[j];
      }
      const TerrainType foot_label = scene.terrain.TypeAt(p_W.head<2>());
      if (LabelRank(foot_label) > LabelRank(label)) label = foot_label;
      if (options.keep_sample_truth) {
        truth.feet_W[l].push_back(p_W);
        truth.feet_v_W[l].push_back(v_W);
        truth.in_stance[l].push_back(stance ? 1 : 0);
      }
    }
    labels.push_back(label);
    if (jo.torques && n_stance > 0) {
      // Ground reaction force per stance foot (in B) carrying the base: m (a − g) / n_stance.
      const Eigen::Vector3d F_B = R.transpose() * (jo.robot_mass_kg * (st.a_W_B - g_W)) / n_stance;
      for (int l = 0; l < n_legs; ++l) {
        if (!stance_legs[l]) continue;
        const Eigen::VectorXd tau = -jacobians[l].transpose() * F_B;
        for (size_t j = 0; j < leg_columns[l].size(); ++j) js.tau[leg_columns[l][j]] = tau[j];
      }
    }
    JointState measured = js;
    for (Eigen::Index j = 0; j < measured.q.size(); ++j) {
      double q = measured.q[j] + rng_joints.Normal(jo.position_noise);
      if (q_step > 0.0) q = q_step * std::round(q / q_step);
      measured.q[j] = q;
      measured.dq[j] += rng_joints.Normal(jo.velocity_noise);
    }
    if (jo.torques) {
      for (Eigen::Index j = 0; j < measured.tau.size(); ++j) {
        measured.tau[j] += rng_joints.Normal(jo.torque_noise);
      }
    }
    seq.joints.samples.push_back(std::move(measured));
    if (options.keep_sample_truth) truth.joints.push_back(std::move(js));

    // Contacts.
    ContactState cs;
    cs.t_ns = t_ns;
    cs.values.resize(n_legs);
    for (int l = 0; l < n_legs; ++l) {
      const double p =
          ContactProbability(detected[l], t, sen.contacts.edge_time_s, &contact_cursor[l]) +
          rng_contacts.Normal(sen.contacts.noise);
      cs.values[l] = std::clamp(p, 0.0, 1.0);
    }
    seq.contacts.samples.push_back(std::move(cs));

    // IMU: exact kinematics of the IMU point, then bias, noise and touchdown vibration.
    const Eigen::Vector3d& w = st.omega_B;
    const Eigen::Vector3d a_W_I =
        st.a_W_B + R * (st.alpha_B.cross(p_B_I) + w.cross(w.cross(p_B_I)));
    const Eigen::Matrix3d R_W_I = R * R_B_I;
    ImuSample ideal;
    ideal.t_ns = t_ns;
    ideal.gyro = R_B_I.transpose() * w;
    ideal.accel = R_W_I.transpose() * (a_W_I - g_W);
    ImuSample meas = ideal;
    meas.gyro += b_g + rng_imu.Normal3(sigma_g);
    meas.accel += b_a + rng_imu.Normal3(sigma_a);
    while (vib_first < vibrations.size() &&
           t - vibrations[vib_first].t0 > 8.0 * io.vibration_max_decay_s) {
      ++vib_first;
    }
    for (size_t i = vib_first; i < vibrations.size() && vibrations[i].t0 <= t; ++i) {
      const Vibration& v = vibrations[i];
      const double tau = t - v.t0;
      const double s =
          v.amplitude * std::exp(-tau / v.decay) * std::sin(2.0 * M_PI * v.freq * tau + v.phase);
      meas.accel += R_B_I.transpose() * (s * v.accel_dir_B);
      meas.gyro += R_B_I.transpose() * (s * io.vibration_gyro_ratio * v.gyro_axis_B);
    }
    seq.imu.push_back(meas);
    if (options.keep_sample_truth) truth.imu.push_back(ideal);

    GroundTruthState gt;
    gt.t_ns = t_ns;
    gt.p_W = st.p_W_B;
    gt.q_W = Eigen::Quaterniond(R).normalized();
    if (gt.q_W.w() < 0.0) gt.q_W.coeffs() *= -1.0;
    gt.has_velocity = true;
    gt.v_W = st.v_W_B;
    gt.has_biases = true;
    gt.b_g = b_g;
    gt.b_a = b_a;
    seq.groundtruth.push_back(gt);
    b_g += rng_imu.Normal3(rw_g);
    b_a += rng_imu.Normal3(rw_a);
  }

  // ---- Camera features. ----
  if (sen.camera.enabled) {
    const CameraSimOptions& co = sen.camera;
    const PinholeRadtanCamera camera(co.width, co.height, co.fx, co.fy, co.cx, co.cy,
                                     co.distortion);
    // Largest normalised radius of the image (corners): beyond it the distortion polynomial is
    // not trusted, so such points are never "seen" even if they map inside the image.
    double r_max = 0.0;
    for (const Eigen::Vector2d& corner :
         {Eigen::Vector2d(0, 0), Eigen::Vector2d(co.width, 0), Eigen::Vector2d(0, co.height),
          Eigen::Vector2d(co.width, co.height)}) {
      Eigen::Vector3d ray;
      if (camera.Unproject(corner, &ray)) r_max = std::max(r_max, ray.head<2>().norm());
    }
    r_max = r_max > 0.0 ? 1.1 * r_max : 2.0;
    Random rng_cam(seed, kStreamCamera);
    const Eigen::Matrix3d R_B_C = truth.T_B_C.linear();
    const Eigen::Vector3d p_B_C = truth.T_B_C.translation();
    struct Track {
      int64_t id;
      int age;
    };
    std::map<int, Track> active;  // by landmark (ordered: deterministic)
    int64_t next_track = 0;
    int route_hint = 0;
    const int64_t n_frames =
        static_cast<int64_t>(std::floor(so.duration_s * co.rate_hz + 1e-9)) + 1;
    std::vector<int> all(scene.landmarks.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    for (int64_t f = 0; f < n_frames; ++f) {
      const Timestamp t_ns =
          static_cast<Timestamp>(std::llround(static_cast<double>(f) * 1e9 / co.rate_hz));
      const double t = ToSeconds(t_ns);
      ++stats.num_frames;
      double fade = 1.0;
      bool blackout = false;
      for (const Blackout& b : scene.blackouts) {
        if (t >= b.t_start && t < b.t_end) blackout = true;
        const double d = t < b.t_start ? b.t_start - t : t - b.t_end;
        if (co.fade_s > 0.0 && d >= 0.0)
          fade = std::min(fade, 0.25 + 0.75 * std::min(1.0, d / co.fade_s));
      }
      if (blackout) {
        active.clear();
        continue;
      }
      const BaseState st = base.Evaluate(t);
      const Eigen::Matrix3d R_W_C = st.R_W_B * R_B_C;
      const Eigen::Vector3d p_W_C = st.p_W_B + st.R_W_B * p_B_C;
      // Candidate landmarks: everything in the room; the current and neighbouring tunnel
      // segments in the mine (rock occludes the rest).
      std::vector<int> candidates;
      const std::vector<int>* pool = &all;
      if (!scene.landmarks_by_region.empty()) {
        int seg = 0;
        scene.route.Project(st.p_W_B.head<2>(), &seg, route_hint);
        route_hint = seg;
        for (int r = std::max(0, seg - 1);
             r <= std::min(static_cast<int>(scene.landmarks_by_region.size()) - 1, seg + 1); ++r) {
          const std::vector<int>& ids = scene.landmarks_by_region[r];
          candidates.insert(candidates.end(), ids.begin(), ids.end());
        }
        std::sort(candidates.begin(), candidates.end());
        pool = &candidates;
      }
      std::map<int, Eigen::Vector2d> visible;
      for (int id : *pool) {
        const Landmark& lm = scene.landmarks[id];
        const Eigen::Vector3d d = lm.p_W - p_W_C;
        const double range = d.norm();
        if (range < co.min_range_m || range > co.max_range_m) continue;
        if (-lm.n_W.dot(d) < co.min_view_cosine * range) continue;
        const Eigen::Vector3d p_C = R_W_C.transpose() * d;
        if (p_C.z() < 0.1) continue;
        if (std::hypot(p_C.x() / p_C.z(), p_C.y() / p_C.z()) > r_max) continue;
        Eigen::Vector2d uv;
        if (!camera.Project(p_C, &uv) || !camera.IsInImage(uv, co.border_px)) continue;
        visible.emplace(id, uv);
      }
      // Track bookkeeping: lose tracks that left the view, got too old, or by chance.
      std::vector<int> ended;
      for (auto it = active.begin(); it != active.end();) {
        const bool lost = !visible.count(it->first) ||
                          it->second.age + 1 >= co.max_track_length_frames ||
                          rng_cam.Bernoulli(1.0 / co.mean_track_length_frames);
        if (lost) {
          ended.push_back(it->first);
          it = active.erase(it);
        } else {
          ++it->second.age;
          ++it;
        }
      }
      const int target = static_cast<int>(std::round(co.target_features * fade));
      if (static_cast<int>(active.size()) < target) {
        std::vector<int> fresh;
        for (const auto& [id, uv] : visible) {
          if (!active.count(id) && !std::binary_search(ended.begin(), ended.end(), id)) {
            fresh.push_back(id);
          }
        }
        for (int i = static_cast<int>(fresh.size()) - 1; i > 0; --i) {
          std::swap(fresh[i], fresh[rng_cam.UniformInt(i + 1)]);
        }
        for (size_t i = 0; i < fresh.size() && static_cast<int>(active.size()) < target; ++i) {
          active.emplace(fresh[i], Track{next_track++, 0});
          ++stats.num_tracks;
        }
      }
      // Observations in track order.
      std::vector<std::pair<int64_t, int>> order;
      for (const auto& [id, track] : active) order.emplace_back(track.id, id);
      std::sort(order.begin(), order.end());
      for (const auto& [track_id, id] : order) {
        FeatureTruth ft;
        ft.landmark = id;
        ft.uv_true = visible.at(id);
        Eigen::Vector2d uv;
        if (rng_cam.Bernoulli(co.outlier_fraction)) {
          ft.outlier = true;
          uv = Eigen::Vector2d(rng_cam.Uniform(0.0, co.width), rng_cam.Uniform(0.0, co.height));
        } else {
          uv = ft.uv_true +
               Eigen::Vector2d(rng_cam.Normal(co.pixel_noise), rng_cam.Normal(co.pixel_noise));
        }
        if (!camera.IsInImage(uv)) continue;
        FeatureObservation obs;
        obs.t_ns = t_ns;
        obs.camera_id = 0;
        obs.track_id = track_id;
        obs.uv = uv;
        seq.features.push_back(obs);
        truth.features.push_back(ft);
      }
    }
    stats.num_features = static_cast<int64_t>(seq.features.size());
  }

  // ---- Terrain intervals, blackouts and foot events. ----
  for (int64_t k = 0; k < n_samples;) {
    int64_t e = k;
    while (e < n_samples && labels[e] == labels[k]) ++e;
    TerrainInterval ti;
    ti.t_start_ns = sample_time_ns(k);
    ti.t_end_ns =
        e < n_samples ? sample_time_ns(e) : sample_time_ns(n_samples - 1) + sample_time_ns(1);
    ti.terrain = TerrainName(labels[k]);
    seq.terrain.push_back(ti);
    k = e;
  }
  for (const Blackout& b : scene.blackouts) {
    TerrainInterval ti;
    ti.t_start_ns = FromSeconds(b.t_start);
    ti.t_end_ns = FromSeconds(b.t_end);
    ti.terrain = "blackout";
    seq.terrain.push_back(ti);
    stats.blackout_s += b.t_end - b.t_start;
  }
  std::stable_sort(seq.terrain.begin(), seq.terrain.end(),
                   [](const TerrainInterval& a, const TerrainInterval& b) {
                     return a.t_start_ns < b.t_start_ns;
                   });
  for (int l = 0; l < n_legs; ++l) {
    for (const Stance& s : truth.gait.schedules[l].stances) {
      if (s.t_td >= 0.0 && s.t_td <= so.duration_s) ++stats.num_stances;
      if (s.has_slip) {
        FootEvent e;
        e.t_start_ns = FromSeconds(s.slip.t_start);
        e.t_end_ns = FromSeconds(s.slip.t_start + s.slip.duration);
        e.foot = robot.FootNames()[l];
        e.type = "slip";
        e.magnitude = s.slip.peak_speed;
        seq.events.push_back(e);
        ++stats.num_slips;
      }
      if (s.has_sink) {
        FootEvent e;
        e.t_start_ns = FromSeconds(s.sink.t_start);
        e.t_end_ns = FromSeconds(s.sink.t_start + s.sink.duration);
        e.foot = robot.FootNames()[l];
        e.type = "sink";
        e.magnitude = s.sink.depth;
        seq.events.push_back(e);
        ++stats.num_sinks;
      }
    }
  }
  std::stable_sort(
      seq.events.begin(), seq.events.end(),
      [](const FootEvent& a, const FootEvent& b) { return a.t_start_ns < b.t_start_ns; });
  for (const StandWindow& w : truth.gait.stands) {
    if (w.t_end > 0.0 && w.t_start < so.duration_s) ++stats.num_stands;
  }
  for (int k = 1; k < truth.plan.size(); ++k) {
    const double tk = truth.plan.KnotTime(k);
    if (tk <= 0.0 || tk > so.duration_s) continue;
    stats.distance_m += (truth.plan.pose[k] - truth.plan.pose[k - 1]).head<2>().norm();
    stats.max_speed_mps = std::max(stats.max_speed_mps, truth.plan.twist[k].head<2>().norm());
  }

  // ---- Calibration and sequence info. ----
  Calibration& cal = seq.calibration;
  cal.has_robot = true;
  std::error_code ec;
  const fs::path urdf_abs = fs::weakly_canonical(fs::absolute(options.urdf), ec);
  cal.robot.urdf = ec ? options.urdf : urdf_abs.string();
  cal.robot.base_frame = options.base_frame;
  cal.robot.feet = robot.FootNames();
  cal.imu.frame = options.imu_frame;
  cal.imu.T_B_I = truth.T_B_I;
  cal.imu.rate_hz = rate;
  cal.imu.gyroscope_noise_density = io.gyroscope_noise_density;
  cal.imu.gyroscope_random_walk = io.gyroscope_random_walk;
  cal.imu.accelerometer_noise_density = io.accelerometer_noise_density;
  cal.imu.accelerometer_random_walk = io.accelerometer_random_walk;
  cal.joints.position_noise = jo.position_noise > 0.0 ? jo.position_noise : 1e-6;
  cal.joints.velocity_noise = jo.velocity_noise > 0.0 ? jo.velocity_noise : 1e-6;
  cal.contacts.type = ContactCalibration::Type::kProbability;
  cal.contacts.threshold = 0.5;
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
    cal.cameras.push_back(cc);
  }
  cal.has_groundtruth = true;
  cal.groundtruth.frame = "base";
  cal.T_B_G = Eigen::Isometry3d::Identity();

  SequenceInfo& info = seq.info;
  const std::string scenario_name = ScenarioName(so.scenario);
  std::ostringstream dur;
  dur << so.duration_s;
  info.name = !options.name.empty()
                  ? options.name
                  : scenario_name + "_" + dur.str() + "s_seed" + std::to_string(seed);
  info.duration_s = static_cast<double>(sample_time_ns(n_samples - 1)) / 1e9;
  std::ostringstream desc;
  desc << "Simulated " << GaitName(so.gait.type) << " of the robot '" << robot.name() << "' ("
       << n_legs << " legs), scenario '" << scenario_name << "', seed " << seed << ", "
       << FormatNumber(info.duration_s, 1) << " s, " << FormatNumber(stats.distance_m, 1)
       << " m walked, " << stats.num_slips << " slips, " << stats.num_sinks << " sinks, "
       << stats.num_stands << " standstills";
  if (sen.camera.enabled) {
    desc << ", " << stats.num_features << " features";
    if (stats.blackout_s > 0.0)
      desc << ", " << FormatNumber(stats.blackout_s, 1) << " s of visual blackout";
  }
  desc << ". Ground truth: base pose, velocity and the true IMU biases.";
  if (!options.command_line.empty()) desc << " Generated by: " << options.command_line;
  info.description = desc.str();
  info.tags = {"simulated", scenario_name, GaitName(so.gait.type)};
  if (sen.camera.enabled) info.tags.push_back("camera");
  if (!io.white_noise && !io.touchdown_vibration && jo.position_noise == 0.0) {
    info.tags.push_back("noise-free");
  }
  info.calibration = "calibration.yaml";

  // ---- Rounding of what is written (files == memory). ----
  const OutputOptions& out = options.output;
  if (out.round) {
    for (ImuSample& s : seq.imu) {
      RoundAll(&s.gyro, out.imu_decimals);
      RoundAll(&s.accel, out.imu_decimals);
    }
    for (JointState& s : seq.joints.samples) {
      RoundAll(&s.q, out.joint_position_decimals);
      RoundAll(&s.dq, out.joint_velocity_decimals);
      RoundAll(&s.tau, out.joint_velocity_decimals);
    }
    for (ContactState& s : seq.contacts.samples) RoundAll(&s.values, out.contact_decimals);
    for (FeatureObservation& f : seq.features) RoundAll(&f.uv, out.pixel_decimals);
    for (GroundTruthState& g : seq.groundtruth) {
      RoundAll(&g.p_W, out.position_decimals);
      RoundAll(&g.v_W, out.position_decimals);
      Eigen::Vector4d c = g.q_W.coeffs();
      RoundAll(&c, out.quaternion_decimals);
      g.q_W.coeffs() = c;
      RoundAll(&g.b_g, out.bias_decimals);
      RoundAll(&g.b_a, out.bias_decimals);
    }
  }
  stats.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return result;
}

}  // namespace sim
}  // namespace vikd
