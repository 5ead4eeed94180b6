#include "vikd/runner/estimator_runner.h"

#include <glog/logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "vikd/core/error.h"
#include "vikd/core/so3.h"
#include "vikd/robot/robot_model.h"
#include "vikd/runner/consistency.h"
#include "vikd/runner/sequence_inputs.h"
#include "vikd/vision/reprojection_model.h"
#include "vision_frames.h"

namespace vikd {
namespace {

PoseSample ToGroundTruthFrame(const NavState& s, const Eigen::Isometry3d& T_I_G) {
  Eigen::Isometry3d T_W_I = Eigen::Isometry3d::Identity();
  T_W_I.linear() = s.q_W_I.normalized().toRotationMatrix();
  T_W_I.translation() = s.p_W_I;
  const Eigen::Isometry3d T_W_G = T_W_I * T_I_G;
  PoseSample out;
  out.t_ns = s.t_ns;
  out.p = T_W_G.translation();
  out.q = Eigen::Quaterniond(T_W_G.linear()).normalized();
  return out;
}

// Ground-truth pose of G at t (linear / slerp interpolation); false outside the span.
bool GroundTruthAt(const std::vector<GroundTruthState>& gt, Timestamp t, Eigen::Isometry3d* T) {
  auto it = std::lower_bound(gt.begin(), gt.end(), t,
                             [](const GroundTruthState& g, Timestamp x) { return g.t_ns < x; });
  if (it == gt.end() || it == gt.begin()) {
    if (it != gt.end() && it->t_ns == t) {
      T->linear() = it->q_W.toRotationMatrix();
      T->translation() = it->p_W;
      return true;
    }
    return false;
  }
  const GroundTruthState& b = *it;
  const GroundTruthState& a = *std::prev(it);
  const double u = DeltaSeconds(a.t_ns, t) / DeltaSeconds(a.t_ns, b.t_ns);
  *T = Eigen::Isometry3d::Identity();
  T->linear() = a.q_W.slerp(u, b.q_W).toRotationMatrix();
  T->translation() = (1 - u) * a.p_W + u * b.p_W;
  return true;
}

// The ground truth as IMU poses (T_W_I = T_W_G · T_I_G⁻¹), for the displacement records.
GroundTruthPoseFn GroundTruthImuPose(const Sequence& seq, const Eigen::Isometry3d& T_I_G) {
  const Eigen::Isometry3d T_G_I = T_I_G.inverse();
  const std::vector<GroundTruthState>* gt = &seq.groundtruth;
  return [gt, T_G_I](Timestamp t, Eigen::Vector3d* p, Eigen::Quaterniond* q) {
    Eigen::Isometry3d T_W_G;
    if (!GroundTruthAt(*gt, t, &T_W_G)) return false;
    const Eigen::Isometry3d T_W_I = T_W_G * T_G_I;
    *p = T_W_I.translation();
    *q = Eigen::Quaterniond(T_W_I.linear()).normalized();
    return true;
  };
}

NavState GroundTruthInitialState(const Sequence& seq, const Eigen::Isometry3d& T_I_G,
                                 Timestamp t0) {
  const Eigen::Isometry3d T_G_I = T_I_G.inverse();
  Eigen::Isometry3d T0, Ta, Tb;
  const Timestamp h = FromSeconds(0.05);
  if (!GroundTruthAt(seq.groundtruth, t0, &T0) || !GroundTruthAt(seq.groundtruth, t0 + h, &Tb)) {
    throw InputError(seq.dir + "/groundtruth.csv", 0, "t_ns",
                     "ground-truth initialization needs ground truth at the first IMU time");
  }
  if (!GroundTruthAt(seq.groundtruth, t0 - h, &Ta)) Ta = T0;
  const Eigen::Isometry3d T_W_I0 = T0 * T_G_I;
  const double span = (Ta.isApprox(T0) ? 1.0 : 2.0) * ToSeconds(h);
  NavState s;
  s.t_ns = t0;
  s.p_W_I = T_W_I0.translation();
  s.q_W_I = Eigen::Quaterniond(T_W_I0.linear()).normalized();
  s.v_W_I = ((Tb * T_G_I).translation() - (Ta * T_G_I).translation()) / span;
  return s;
}

}  // namespace

bool EstimatorConfig::IsValid(std::string* why) const {
  if (!smoother.IsValid(why)) return false;
  if (family == Family::kFilter) {
    if (!FilterOptionsOf(*this).IsValid(why)) return false;
    if (use_displacement && !FilterDisplacementOptionsOf(*this).IsValid(why)) return false;
  }
  if (use_displacement && model_path.empty()) {
    if (why) *why = "use_displacement needs model_path";
    return false;
  }
  if (use_displacement && !displacement.IsValid(why)) return false;
  if (use_vision && family == Family::kFilter) {
    if (why) *why = "vision is implemented for the smoother (FG-VIK, FG-VIKD) only";
    return false;
  }
  if (use_vision && !vision.IsValid(why)) return false;
  if (use_vision && vision_keyframe_nodes && !vision_keyframes.IsValid(why)) return false;
  if (use_vision && !frontend.IsValid(why)) return false;
  if (use_vision && !FrontendVisionOptions().IsValid(why)) return false;
  if (!(vision_frontend_noise_scale > 0.0)) {
    if (why) *why = "vision_frontend_noise_scale must be > 0";
    return false;
  }
  if (!(displacement.rate_hz > 0)) {
    if (why) *why = "displacement_rate_hz must be > 0";
    return false;
  }
  if (!(imu_gyro_noise_scale > 0 && imu_accel_noise_scale > 0) ||
      !std::isfinite(imu_gyro_noise_scale) || !std::isfinite(imu_accel_noise_scale)) {
    if (why) *why = "imu_gyro_noise_scale and imu_accel_noise_scale must be finite and > 0";
    return false;
  }
  return true;
}

void WriteDisplacementRecordsCsv(const std::vector<DisplacementRecord>& records,
                                 const std::string& path) {
  std::ofstream f(path);
  if (!f) throw InputError(path, 0, "", "cannot write");
  f << "t_start_ns,t_end_ns,d_x,d_y,d_z,net_x,net_y,net_z,sigma_x,sigma_y,sigma_z,pred_x,pred_y,"
       "pred_z,yaw,chi2,accepted,has_truth,true_x,true_y,true_z,yaw_true,yaw_rate_true\n";
  f << std::setprecision(9);
  auto vec = [&f](const Eigen::Vector3d& v) { f << v.x() << "," << v.y() << "," << v.z() << ","; };
  for (const DisplacementRecord& r : records) {
    f << r.t_start_ns << "," << r.t_end_ns << ",";
    vec(r.d);
    vec(r.d_network);
    vec(r.sigma);
    vec(r.predicted);
    f << r.yaw << "," << r.chi2 << "," << (r.accepted ? 1 : 0) << "," << (r.has_truth ? 1 : 0)
      << ",";
    vec(r.d_true);
    f << r.yaw_true << "," << r.yaw_rate_true << "\n";
  }
  if (!f) throw InputError(path, 0, "", "write failed");
}

void WriteNavStatesCsv(const std::vector<NavState>& states, const std::string& path) {
  std::ofstream f(path);
  if (!f) throw InputError(path, 0, "", "cannot write");
  f << "#t_ns,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bgx,bgy,bgz,bax,bay,baz,bvx,bvy,bvz,sv\n";
  f << std::setprecision(10);
  for (const NavState& s : states) {
    const Eigen::Quaterniond q = s.q_W_I.normalized();
    f << s.t_ns;
    for (double v : {s.p_W_I.x(), s.p_W_I.y(), s.p_W_I.z(), q.w(), q.x(), q.y(), q.z(), s.v_W_I.x(),
                     s.v_W_I.y(), s.v_W_I.z(), s.b_g.x(), s.b_g.y(), s.b_g.z(), s.b_a.x(),
                     s.b_a.y(), s.b_a.z(), s.b_v.x(), s.b_v.y(), s.b_v.z()}) {
      f << "," << v;
    }
    f << "," << s.s_v;
    f << "\n";
  }
  if (!f) throw InputError(path, 0, "", "write failed");
}

Eigen::Isometry3d ImuToGroundTruthFrame(const Calibration& calibration) {
  return calibration.imu.T_B_I.inverse() * calibration.T_B_G;
}

namespace {

// Contact detection from what the sequence has: contacts.csv (probability or force), else the
// joint torques. Throws InputError when it has neither.
void SetContactSource(const Sequence& seq, ContactOptions* contact) {
  const Calibration& calib = seq.calibration;
  if (seq.HasContacts()) {
    if (calib.contacts.type == ContactCalibration::Type::kProbability) {
      contact->source = ContactOptions::Source::kProbability;
      contact->probability_threshold = calib.contacts.threshold;
    } else {
      contact->source = ContactOptions::Source::kForce;
      contact->force_threshold_n = calib.contacts.threshold_n;
      contact->force_hysteresis_n = calib.contacts.hysteresis_n;
    }
  } else if (seq.joints.has_torque) {
    contact->source = ContactOptions::Source::kTorque;
    contact->force_threshold_n = calib.contacts.threshold_n;
    contact->force_hysteresis_n = calib.contacts.hysteresis_n;
  } else {
    throw InputError(seq.dir, 0, "contacts.csv",
                     "leg odometry needs contacts.csv or tau_ columns in joints.csv");
  }
}

// Encoder jumps as a count and one event each (logged for the first few).
void ReportEncoderJumps(const Sequence& seq, const std::vector<EncoderJump>& jumps,
                        EstimatorStatistics* stats) {
  stats->Add("leg_encoder_jumps", static_cast<double>(jumps.size()));
  for (size_t i = 0; i < jumps.size(); ++i) {
    const EncoderJump& j = jumps[i];
    std::ostringstream os;
    os << std::showpos << std::setprecision(4) << "encoder jump of " << j.jump << std::noshowpos
       << " on joint " << seq.joints.names.at(j.joint)
       << " at t = " << DeltaSeconds(seq.imu.front().t_ns, j.t_ns)
       << " s: the position step exceeds what its velocity explains; removed from that joint "
          "for the rest of the log";
    stats->events.push_back(os.str());
    if (i < 5) LOG(WARNING) << os.str();
  }
}

// The dq check as metrics; when leg odometry integrates dq and dq disagrees with the derivative
// of q, a warning that names the key which avoids dq.
void ReportJointVelocityCheck(const Sequence& seq, const JointVelocityCheckResult& check,
                              LegOdometryOptions::VelocitySource source,
                              EstimatorStatistics* stats) {
  stats->Add("leg_dq_joints_judged", check.judged);
  stats->Add("leg_dq_joints_disagreeing", check.disagreeing);
  if (check.worst < 0) return;
  const JointVelocityAgreement& w = check.joints[check.worst];
  stats->Add("leg_dq_worst_gain", w.gain);
  stats->Add("leg_dq_worst_relative_residual", w.relative_residual);
  if (check.agrees() || source != LegOdometryOptions::VelocitySource::kJointVelocity) return;
  std::ostringstream os;
  os << std::setprecision(3) << "joint velocities disagree with the derivative of the joint "
     << "positions on " << check.disagreeing << " of " << check.judged << " leg joints (worst "
     << seq.joints.names.at(w.column) << ": integral of dq = " << w.gain
     << " x the change of q), so leg odometry from dq is biased. The --config "
     << "key leg_velocity_source: kinematic_difference uses q alone; it is noisier at high joint "
     << "rates, so compare both (docs/legs.md \"Joint velocity check\")";
  stats->events.push_back(os.str());
  LOG(WARNING) << os.str();
}

// Leg odometry over the whole sequence (causal, per joint sample): the base-velocity
// measurements the estimator consumes.
std::vector<LegVelocityMeasurement> LegMeasurementsOf(const Sequence& seq,
                                                      const EstimatorConfig& config,
                                                      RunResult* result) {
  const Calibration& calib = seq.calibration;
  if (!calib.has_robot || !seq.HasJoints()) {
    throw InputError(seq.dir, 0, "joints.csv",
                     "preset " + config.preset + " needs leg kinematics (robot and joints.csv)");
  }
  const RobotModel robot =
      RobotModel::FromUrdfFile(calib.robot.urdf, calib.robot.base_frame, calib.robot.feet);
  LegOdometryRunOptions lo;
  lo.odometry = config.leg_odometry;
  lo.odometry.noise.joint_position = calib.joints.position_noise;
  lo.odometry.noise.joint_velocity = calib.joints.velocity_noise;
  lo.tracker.accelerometer_noise_density =
      calib.imu.accelerometer_noise_density * config.imu_accel_noise_scale;
  lo.contact.touchdown_debounce_s = config.leg_touchdown_debounce_s;
  lo.contact.impact_window_s = config.leg_impact_window_s;
  SetContactSource(seq, &lo.contact);
  // The ω×r term uses the gyro; its bias is taken from the first (stationary) half second.
  Eigen::Vector3d w_mean = Eigen::Vector3d::Zero();
  int n = 0;
  const Timestamp t_init =
      seq.imu.front().t_ns + FromSeconds(config.smoother.init.stationary_window_s);
  for (const ImuSample& s : seq.imu) {
    if (s.t_ns > t_init) break;
    w_mean += s.gyro;
    ++n;
  }
  if (config.smoother.init.mode == InitOptions::Mode::kStationary && n > 0) {
    lo.gyro_bias = w_mean / n;
  }
  LegOdometryRun run = RunLegOdometry(robot, calib.imu.T_B_I, LegLogsOf(seq), lo);
  result->leg_stats = run.stats;
  result->encoder_jumps = std::move(run.encoder_jumps);
  result->joint_velocity_check = std::move(run.joint_velocity_check);
  return std::move(run.measurements);
}

// Node times of the regular node clock (from the first IMU sample) wherever no camera frame at
// all is within half a period: before the first frame, in blackouts. The frames' own nodes come
// from the frame source as the frames are consumed.
std::vector<Timestamp> ClockNodesBetweenFrames(const Sequence& seq, const VisionFrameSource& frames,
                                               double node_rate_hz) {
  const Timestamp period = FromSeconds(1.0 / node_rate_hz);
  std::vector<Timestamp> times;
  size_t f = 0;
  for (Timestamp t = seq.imu.front().t_ns; t <= seq.imu.back().t_ns; t += period) {
    while (f < frames.size() && frames.time(f) < t - period / 2) ++f;
    const bool frame_near = f < frames.size() && frames.time(f) <= t + period / 2;
    if (!frame_near) times.push_back(t);
  }
  return times;
}

std::unique_ptr<FactorPlugin> MakeVisionPlugin(const Sequence& seq, const EstimatorConfig& config) {
  const CameraCalibration& cam = VisionCamera(seq, config);
  auto model = std::make_shared<const ReprojectionModel>(seq.calibration.imu, cam);
  const double scale = seq.HasFeatures() ? 1.0 : config.vision_frontend_noise_scale;
  return std::make_unique<VisionPlugin>(
      std::move(model), scale * cam.pixel_noise,
      seq.HasFeatures() ? config.vision : config.FrontendVisionOptions());
}

// The FG preset's smoother with its plugins; `displacement` receives the learned-displacement
// plugin (or nullptr) so that its records can be collected after the run.
std::unique_ptr<Estimator> MakeSmoother(const Sequence& seq, const EstimatorConfig& config,
                                        const Eigen::Isometry3d& T_I_G,
                                        const DisplacementPlugin** displacement) {
  SmootherOptions options = config.smoother;
  // Vision: nodes at the camera's frames (VisionNodeSchedule), requested by the feeder.
  if (config.use_vision) options.external_node_trigger = true;
  auto smoother =
      std::make_unique<FixedLagSmoother>(options, ImuParamsOf(seq.calibration.imu, config));
  *displacement = nullptr;
  for (auto& plugin : MakePlugins(config)) {
    if (auto* d = dynamic_cast<DisplacementPlugin*>(plugin.get())) {
      if (seq.HasGroundTruth()) d->SetGroundTruth(GroundTruthImuPose(seq, T_I_G));
      *displacement = d;
    }
    smoother->AddPlugin(std::move(plugin));
  }
  if (config.use_vision) smoother->AddPlugin(MakeVisionPlugin(seq, config));
  if (!config.initial_guess.empty()) {
    const std::vector<NavState>* guess = &config.initial_guess;
    smoother->SetInitialGuess([guess](Timestamp t, NavState* s) {
      auto it = std::lower_bound(guess->begin(), guess->end(), t - 1000000,
                                 [](const NavState& a, Timestamp x) { return a.t_ns < x; });
      if (it == guess->end() || std::llabs(it->t_ns - t) > 1000000) return false;
      *s = *it;
      return true;
    });
  }
  return smoother;
}

// The EKF preset's filter; `records` receives the learned-displacement updater's records (or
// nullptr), `ekf` the filter (for its output covariances).
std::unique_ptr<Estimator> MakeFilter(const Sequence& seq, const EstimatorConfig& config,
                                      const Eigen::Isometry3d& T_I_G,
                                      const std::vector<DisplacementRecord>** records,
                                      const ErrorStateEkf** ekf) {
  auto filter = std::make_unique<ErrorStateEkf>(FilterOptionsOf(config),
                                                ImuParamsOf(seq.calibration.imu, config));
  *ekf = filter.get();
  *records = nullptr;
  if (config.use_displacement) {
    DisplacementNetworkOptions no;
    no.model_path = config.model_path;
    auto updater = std::make_unique<EkfDisplacementUpdater>(
        std::make_unique<DisplacementNetwork>(no), FilterDisplacementOptionsOf(config));
    if (seq.HasGroundTruth()) updater->SetGroundTruth(GroundTruthImuPose(seq, T_I_G));
    *records = &updater->records();
    filter->AddUpdater(std::move(updater));
  }
  return filter;
}

// kGroundTruth initialization: feeds the first IMU sample with ground truth before it and
// starts the estimator at the true state there. Returns that sample's time.
Timestamp InitializeAtGroundTruth(const Sequence& seq, const Eigen::Isometry3d& T_I_G,
                                  Estimator* estimator) {
  if (!seq.HasGroundTruth()) {
    throw InputError(seq.dir, 0, "groundtruth.csv",
                     "ground-truth initialization needs groundtruth.csv");
  }
  const Timestamp t0 =
      std::max(seq.imu.front().t_ns, seq.groundtruth.front().t_ns + FromSeconds(0.05));
  auto it = std::lower_bound(seq.imu.begin(), seq.imu.end(), t0,
                             [](const ImuSample& s, Timestamp t) { return s.t_ns < t; });
  if (it == seq.imu.end()) throw InputError(seq.dir, 0, "groundtruth.csv", "no IMU overlap");
  estimator->AddImu(*it);  // first sample: the node needs a sample at or before it
  estimator->InitializeFromState(GroundTruthInitialState(seq, T_I_G, it->t_ns));
  return it->t_ns;
}

// Copies `seq` into `cleaned` without its unusable IMU samples (ImuSampleUsable) when it has
// any; returns how many were dropped (0: `cleaned` is untouched).
int64_t DropUnusableImu(const Sequence& seq, Sequence* cleaned) {
  std::vector<ImuSample> usable;
  usable.reserve(seq.imu.size());
  for (const ImuSample& s : seq.imu) {
    if (ImuSampleUsable(s, !usable.empty(), usable.empty() ? 0 : usable.back().t_ns)) {
      usable.push_back(s);
    }
  }
  const int64_t dropped = static_cast<int64_t>(seq.imu.size() - usable.size());
  if (dropped == 0) return 0;
  *cleaned = seq;
  cleaned->imu = std::move(usable);
  LOG(WARNING) << seq.dir << ": dropped " << dropped
               << " IMU sample(s) that are not finite or not after the previous one";
  return dropped;
}

// Feeds IMU, leg and camera measurements in time order (legs and frames up to each IMU sample
// first, so a frame is with the plugin before the sample that creates its node), requesting the
// vision node times (node frames and the clock between frames, merged in time order) as the
// samples reach them; skips IMU samples at or before `fed_until`. `frames` may be null.
void FeedInTimeOrder(const Sequence& seq, const std::vector<LegVelocityMeasurement>& legs,
                     VisionFrameSource* frames, double node_rate_hz, Timestamp fed_until,
                     const ProgressCallback& progress, Estimator* estimator) {
  const std::vector<Timestamp> clock_nodes =
      frames != nullptr ? ClockNodesBetweenFrames(seq, *frames, node_rate_hz)
                        : std::vector<Timestamp>();
  std::vector<Timestamp> frame_nodes;  // node frames consumed, not yet requested
  size_t leg_i = 0, frame_i = 0, clock_i = 0, frame_node_i = 0;
  const size_t n_frames = frames != nullptr ? frames->size() : 0;
  const Timestamp t_first = seq.imu.front().t_ns;
  const double total = DeltaSeconds(t_first, seq.imu.back().t_ns);
  int64_t last_tick = -1;
  const double tick_s = total > 0.0 ? std::min(1.0, total / 100.0) : 1.0;
  for (const ImuSample& s : seq.imu) {
    if (s.t_ns <= fed_until) continue;
    while (leg_i < legs.size() && legs[leg_i].t_ns <= s.t_ns) {
      estimator->AddLegVelocity(legs[leg_i++]);
    }
    while (frame_i < n_frames && frames->time(frame_i) <= s.t_ns) {
      bool node_frame = false;
      const FeatureFrame& frame = frames->Next(frame_i++, &node_frame);
      if (!node_frame) continue;  // frames without a node are not used
      estimator->AddMeasurement(frame);
      frame_nodes.push_back(frame.t_ns);
    }
    for (;;) {
      const bool clock = clock_i < clock_nodes.size() && clock_nodes[clock_i] <= s.t_ns;
      const bool frame = frame_node_i < frame_nodes.size();
      if (!clock && !frame) break;
      if (frame && (!clock || frame_nodes[frame_node_i] < clock_nodes[clock_i])) {
        estimator->RequestNode(frame_nodes[frame_node_i++]);
      } else {
        estimator->RequestNode(clock_nodes[clock_i++]);
      }
    }
    estimator->AddImu(s);
    if (progress) {
      // Once per percent or per second of data, whichever is finer, so that a caller can
      // sample at a fixed sequence-time interval (vikd_soak samples its memory every minute).
      const double done_s = DeltaSeconds(t_first, s.t_ns);
      const auto tick = static_cast<int64_t>(std::floor(done_s / tick_s));
      if (tick != last_tick) {
        last_tick = tick;
        progress(total > 0.0 ? done_s / total : 1.0);
      }
    }
  }
}

}  // namespace

EkfOptions FilterOptionsOf(const EstimatorConfig& config) {
  EkfOptions o;
  o.init = config.smoother.init;
  o.use_leg_odometry = config.smoother.use_leg_odometry;
  o.leg_velocity_sigma_floor = config.smoother.leg_velocity_sigma_floor;
  o.output_rate_hz = config.smoother.node_rate_hz;
  o.gate_probability = config.filter_gate_probability;
  o.gate_recovery_s = config.filter_gate_recovery_s;
  o.leg_floor_correlation_s = config.filter_leg_floor_correlation_s;
  o.estimate_leg_bias = config.filter_leg_bias;
  o.leg_bias_random_walk = config.filter_leg_bias_random_walk;
  o.estimate_leg_scale = config.smoother.estimate_leg_scale;
  o.leg_scale_random_walk = config.smoother.leg_scale_random_walk;
  return o;
}

EkfDisplacementOptions FilterDisplacementOptionsOf(const EstimatorConfig& config) {
  EkfDisplacementOptions o;
  o.rate_hz = config.displacement.rate_hz;
  o.inflation.setConstant(config.filter_displacement_inflation);
  o.oracle = config.displacement.oracle;
  return o;
}

ImuNoiseParams ImuParamsOf(const ImuCalibration& calibration, const EstimatorConfig& config) {
  ImuNoiseParams p;
  p.gyroscope_noise_density = calibration.gyroscope_noise_density * config.imu_gyro_noise_scale;
  p.gyroscope_random_walk = calibration.gyroscope_random_walk;
  p.accelerometer_noise_density =
      calibration.accelerometer_noise_density * config.imu_accel_noise_scale;
  p.accelerometer_random_walk = calibration.accelerometer_random_walk;
  return p;
}

RunResult RunEstimator(const Sequence& input, const EstimatorConfig& config,
                       const ProgressCallback& progress) {
  std::string why;
  if (!config.IsValid(&why)) throw InputError("estimator configuration", 0, "", why);
  // Sequences built in memory skip the readers' checks: unusable IMU samples are dropped here,
  // before leg odometry and the estimator see them, and counted.
  Sequence cleaned;
  const int64_t imu_rejected = DropUnusableImu(input, &cleaned);
  const Sequence& seq = imu_rejected > 0 ? cleaned : input;
  if (seq.imu.size() < 2) throw InputError(seq.dir + "/imu.csv", 0, "", "needs IMU samples");
  const Eigen::Isometry3d T_I_G = ImuToGroundTruthFrame(seq.calibration);
  const auto t_start = std::chrono::steady_clock::now();

  RunResult result;
  std::vector<LegVelocityMeasurement> legs;
  if (config.smoother.use_leg_odometry) {
    legs = LegMeasurementsOf(seq, config, &result);
  }
  const DisplacementPlugin* displacement = nullptr;
  const std::vector<DisplacementRecord>* filter_records = nullptr;
  const ErrorStateEkf* ekf = nullptr;
  std::unique_ptr<Estimator> estimator = config.family == EstimatorConfig::Family::kFilter
                                             ? MakeFilter(seq, config, T_I_G, &filter_records, &ekf)
                                             : MakeSmoother(seq, config, T_I_G, &displacement);
  estimator->SetHighRateCallback(
      [&](const NavState& s) { result.high_rate_G.push_back(ToGroundTruthFrame(s, T_I_G)); });
  Timestamp fed_until = std::numeric_limits<Timestamp>::min();
  if (config.smoother.init.mode == InitOptions::Mode::kGroundTruth) {
    fed_until = InitializeAtGroundTruth(seq, T_I_G, estimator.get());
  }
  std::unique_ptr<VisionFrameSource> frames;
  if (config.use_vision && config.family == EstimatorConfig::Family::kSmoother) {
    frames = std::make_unique<VisionFrameSource>(seq, config);
  }
  FeedInTimeOrder(seq, legs, frames.get(), config.smoother.node_rate_hz, fed_until, progress,
                  estimator.get());
  EstimatorStatistics frontend_stats;
  if (frames != nullptr) frames->AddStatistics(&frontend_stats);
  estimator->Finish();

  result.processing_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  result.duration_s = DeltaSeconds(seq.imu.front().t_ns, seq.imu.back().t_ns);
  result.final_I = estimator->final_trajectory();
  result.online_I = estimator->online_trajectory();
  for (const NavState& s : result.final_I) result.final_G.push_back(ToGroundTruthFrame(s, T_I_G));
  for (const NavState& s : result.online_I) {
    result.online_G.push_back(ToGroundTruthFrame(s, T_I_G));
  }
  result.statistics = estimator->Statistics();
  result.statistics.Add("input_imu_samples_rejected", static_cast<double>(imu_rejected));
  for (const auto& [name, value] : frontend_stats.values) result.statistics.Add(name, value);
  ReportEncoderJumps(seq, result.encoder_jumps, &result.statistics);
  if (config.smoother.use_leg_odometry) {
    ReportJointVelocityCheck(seq, result.joint_velocity_check, config.leg_odometry.source,
                             &result.statistics);
  }
  if (displacement != nullptr) result.displacement_records = displacement->records();
  if (filter_records != nullptr) result.displacement_records = *filter_records;
  if (ekf != nullptr && seq.HasGroundTruth()) {
    const ConsistencyResult c = FilterConsistency(
        ekf->final_trajectory(), ekf->output_covariances(), GroundTruthImuPose(seq, T_I_G));
    result.statistics.Add("consistency/samples", c.samples);
    result.statistics.Add("consistency/nees_position_mean", c.nees_position_mean);
    result.statistics.Add("consistency/nees_yaw_mean", c.nees_yaw_mean);
  }
  return result;
}

}  // namespace vikd
