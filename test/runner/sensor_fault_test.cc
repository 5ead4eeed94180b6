// Sensor and model faults injected into the shipped sequence (docs/robustness.md "Injected
// faults"): a stuck contact sensor, a frozen and a jumping joint encoder, corrupt model files, a
// model that outputs NaN and a forced solver failure. For each: the run ends, every output is
// finite, the fault is visible in the statistics (metrics.json) or as a clear error, and the
// estimate degrades gracefully (APE bounded against the clean run).
#include <ceres/sized_cost_function.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>

#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/io/sequence.h"
#include "vikd/robot/robot_model.h"
#include "vikd/runner/presets.h"
#include "vikd/runner/sequence_inputs.h"

namespace vikd {
namespace {

namespace ev = evaluation;
namespace fs = std::filesystem;

double ApeOf(const Sequence& seq, const std::vector<PoseSample>& poses) {
  return ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"),
                      ev::TrajectoryFromPoses(poses, "estimate"), ev::EvaluationOptions())
      .ape.rmse;
}

bool AllFinite(const std::vector<PoseSample>& poses) {
  for (const PoseSample& p : poses) {
    if (!p.p.allFinite() || !p.q.coeffs().allFinite()) return false;
  }
  return !poses.empty();
}

bool AllFinite(const RunResult& r) {
  for (const NavState& s : r.final_I) {
    if (!s.p_W_I.allFinite() || !s.v_W_I.allFinite() || !s.b_a.allFinite() || !s.b_g.allFinite()) {
      return false;
    }
  }
  for (const auto& [name, value] : r.statistics.values) {
    if (std::isnan(value)) return false;
  }
  return AllFinite(r.final_G) && AllFinite(r.high_rate_G) && !r.final_I.empty();
}

EstimatorConfig Preset(const std::string& name) {
  EstimatorConfig c;
  std::string why;
  EXPECT_TRUE(MakePreset(name, &c, &why)) << why;
  return c;
}

const Sequence& Clean() {
  static const Sequence seq = ReadSequence(testing::SourcePath("data/sequences/slippery_30s"));
  return seq;
}

// APE of the clean run of a preset (computed once per preset).
double CleanApe(const std::string& preset) {
  static std::map<std::string, double> ape;
  if (!ape.count(preset))
    ape[preset] = ApeOf(Clean(), RunEstimator(Clean(), Preset(preset)).final_G);
  return ape[preset];
}

int LegOf(const Sequence& seq, const std::string& foot) {
  const auto& feet = seq.calibration.robot.feet;
  return static_cast<int>(std::find(feet.begin(), feet.end(), foot) - feet.begin());
}

// Slip-rejected stance samples of one leg: where a leg fault shows up (metrics.json
// leg_slip_rejection_rate is their share over all legs).
int64_t Rejected(const RunResult& r, int leg) { return r.leg_stats.rejected_per_leg.at(leg); }

// Checks a leg fault against the clean run for both estimator families: finite outputs, more
// slip rejections on the faulty leg, and an APE within `ape_factor` of the clean one (+1 cm).
void ExpectGracefulLegFault(const Sequence& faulty, int leg, double ape_factor,
                            int64_t min_extra_rejections) {
  for (const char* preset : {"FG-IK", "EKF-IK"}) {
    SCOPED_TRACE(preset);
    const RunResult ok = RunEstimator(Clean(), Preset(preset));
    const RunResult bad = RunEstimator(faulty, Preset(preset));
    ASSERT_TRUE(AllFinite(bad));
    EXPECT_GE(Rejected(bad, leg), Rejected(ok, leg) + min_extra_rejections)
        << "clean " << Rejected(ok, leg) << ", faulty " << Rejected(bad, leg);
    const double ape_ok = ApeOf(Clean(), ok.final_G);
    const double ape_bad = ApeOf(faulty, bad.final_G);
    std::cout << preset << ": APE clean " << ape_ok << " m, faulty " << ape_bad
              << " m; slip rejections of the leg clean " << Rejected(ok, leg) << ", faulty "
              << Rejected(bad, leg) << " (all legs " << ok.leg_stats.leg_samples_rejected << ", "
              << bad.leg_stats.leg_samples_rejected << " of " << bad.leg_stats.leg_samples_evaluated
              << ")\n";
    ::testing::Test::RecordProperty(std::string(preset) + "_ape_clean", std::to_string(ape_ok));
    ::testing::Test::RecordProperty(std::string(preset) + "_ape_faulty", std::to_string(ape_bad));
    EXPECT_LE(ape_bad, ape_factor * ape_ok + 0.01) << "clean APE " << ape_ok;
  }
}

// The column of `joint` in joints.csv.
int JointColumn(const Sequence& seq, const std::string& joint) {
  const int j = seq.joints.IndexOf(joint);
  EXPECT_GE(j, 0) << joint;
  return std::max(j, 0);  // a failed expectation, but no out-of-range access
}

TEST(SensorFaults, StuckContactSensorIsRejectedAsSlipAndTheEstimateDegradesGracefully) {
  // LF_FOOT's contact flag stuck at "stance" from 5 s on, through every swing phase.
  Sequence faulty = Clean();
  const int foot = LegOf(faulty, "LF_FOOT");
  const Timestamp t_from = faulty.imu.front().t_ns + FromSeconds(5.0);
  for (ContactState& c : faulty.contacts.samples) {
    if (c.t_ns >= t_from) c.values[foot] = 1.0;
  }
  // The leg is rejected in its swing phases: no loss of accuracy on this sequence.
  ExpectGracefulLegFault(faulty, foot, 1.5, 2000);
}

TEST(SensorFaults, FrozenJointEncoderIsRejectedAsSlipAndTheEstimateDegradesGracefully) {
  // LF_KFE's encoder stops updating at 10 s: the last position is repeated, the velocity is 0.
  Sequence faulty = Clean();
  const int j = JointColumn(faulty, "LF_KFE");
  const Timestamp t_from = faulty.imu.front().t_ns + FromSeconds(10.0);
  double q_frozen = std::numeric_limits<double>::quiet_NaN();
  for (JointState& s : faulty.joints.samples) {
    if (s.t_ns < t_from) continue;
    if (std::isnan(q_frozen)) q_frozen = s.q[j];
    s.q[j] = q_frozen;
    if (s.dq.size() > 0) s.dq[j] = 0.0;
  }
  ExpectGracefulLegFault(faulty, LegOf(faulty, "LF_FOOT"), 1.5, 2000);
}

// LF_KFE's encoder jumps by 0.3 rad at 15 s and keeps the offset (a lost count, a slipped
// magnet); with `spike` the velocity channel shows the jump as one spike of 0.3 rad over one
// sample (a drive that differences its encoder), else it stays smooth.
Sequence WithEncoderJump(bool spike) {
  Sequence faulty = Clean();
  const int j = JointColumn(faulty, "LF_KFE");
  const Timestamp t_from = faulty.imu.front().t_ns + FromSeconds(15.0);
  bool first = true;
  for (size_t k = 1; k < faulty.joints.samples.size(); ++k) {
    JointState& s = faulty.joints.samples[k];
    if (s.t_ns < t_from) continue;
    s.q[j] += 0.3;
    if (first && spike && s.dq.size() > 0) {
      s.dq[j] += 0.3 / DeltaSeconds(faulty.joints.samples[k - 1].t_ns, s.t_ns);
    }
    first = false;
  }
  return faulty;
}

TEST(SensorFaults, JumpingJointEncoderIsDetectedRemovedAndReported) {
  for (const bool spike : {true, false}) {
    SCOPED_TRACE(spike ? "with a velocity spike" : "smooth velocity");
    const Sequence faulty = WithEncoderJump(spike);
    const int j = JointColumn(faulty, "LF_KFE");
    for (const char* preset : {"FG-IK", "EKF-IK"}) {
      SCOPED_TRACE(preset);
      const RunResult bad = RunEstimator(faulty, Preset(preset));
      ASSERT_TRUE(AllFinite(bad));
      ASSERT_EQ(bad.encoder_jumps.size(), 1u);
      EXPECT_EQ(bad.encoder_jumps[0].joint, j);
      EXPECT_NEAR(bad.encoder_jumps[0].jump, 0.3, 0.01);
      EXPECT_NEAR(DeltaSeconds(faulty.imu.front().t_ns, bad.encoder_jumps[0].t_ns), 15.0, 0.01);
      EXPECT_EQ(bad.statistics.Get("leg_encoder_jumps"), 1.0);
      const bool reported = std::any_of(bad.statistics.events.begin(), bad.statistics.events.end(),
                                        [](const std::string& e) {
                                          return e.find("encoder jump") != std::string::npos &&
                                                 e.find("LF_KFE") != std::string::npos;
                                        });
      EXPECT_TRUE(reported);
      // Removed, the jump costs (almost) nothing: within 10 % + 2 mm of the clean run (before
      // the check it cost 2x (FG-IK) and 6x (EKF-IK)).
      const double ape_bad = ApeOf(faulty, bad.final_G);
      std::cout << preset << (spike ? " (spike)" : " (smooth)") << ": APE clean "
                << CleanApe(preset) << " m, with the jump " << ape_bad << " m\n";
      EXPECT_LE(ape_bad, 1.1 * CleanApe(preset) + 0.002);
    }
  }
}

TEST(SensorFaults, NoEncoderJumpIsFoundInTheCleanSequence) {
  for (const char* preset : {"FG-IK", "EKF-IK"}) {
    const RunResult ok = RunEstimator(Clean(), Preset(preset));
    EXPECT_TRUE(ok.encoder_jumps.empty()) << preset;
    EXPECT_EQ(ok.statistics.Get("leg_encoder_jumps"), 0.0) << preset;
  }
}

bool HasEvent(const RunResult& r, const std::string& a, const std::string& b) {
  return std::any_of(r.statistics.events.begin(), r.statistics.events.end(),
                     [&](const std::string& e) {
                       return e.find(a) != std::string::npos && e.find(b) != std::string::npos;
                     });
}

TEST(SensorFaults, UnderReportingJointVelocitiesAreReportedWithTheKeyThatAvoidsThem) {
  // LF_HFE's drive reports 93 % of its true velocity (what the iCub's hip pitch drives do,
  // docs/legs.md "Joint velocity check").
  Sequence faulty = Clean();
  const int j = JointColumn(faulty, "LF_HFE");
  for (JointState& s : faulty.joints.samples) s.dq[j] *= 0.93;
  for (const char* preset : {"FG-IK", "EKF-IK"}) {
    SCOPED_TRACE(preset);
    const RunResult bad = RunEstimator(faulty, Preset(preset));
    ASSERT_TRUE(AllFinite(bad));
    EXPECT_EQ(bad.statistics.Get("leg_dq_joints_disagreeing"), 1.0);
    EXPECT_NEAR(bad.statistics.Get("leg_dq_worst_gain"), 0.93, 0.01);
    EXPECT_TRUE(HasEvent(bad, "LF_HFE", "leg_velocity_source: kinematic_difference"));
    // With the key set, dq is not used: the check is still reported, but no warning.
    EstimatorConfig fixed = Preset(preset);
    fixed.leg_odometry.source = LegOdometryOptions::VelocitySource::kKinematicDifference;
    const RunResult ok = RunEstimator(faulty, fixed);
    EXPECT_EQ(ok.statistics.Get("leg_dq_joints_disagreeing"), 1.0);
    EXPECT_FALSE(HasEvent(ok, "LF_HFE", "leg_velocity_source"));
    std::cout << preset << ": APE clean " << CleanApe(preset) << " m, dq of LF_HFE x0.93 "
              << ApeOf(faulty, bad.final_G) << " m, the same with kinematic differences "
              << ApeOf(faulty, ok.final_G) << " m\n";
  }
}

TEST(SensorFaults, TheCleanSequencesJointVelocitiesAgree) {
  const RunResult ok = RunEstimator(Clean(), Preset("FG-IK"));
  EXPECT_EQ(ok.statistics.Get("leg_dq_joints_judged"), 12.0);
  EXPECT_EQ(ok.statistics.Get("leg_dq_joints_disagreeing"), 0.0);
  EXPECT_NEAR(ok.statistics.Get("leg_dq_worst_gain"), 1.0, 0.01);
  EXPECT_FALSE(HasEvent(ok, "joint velocities disagree", ""));
}

// ---- model files ----

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A model `<name>.onnx` in a temp folder made from the tiny test network's bytes, with the
// tiny network's model.yaml beside it as `<name>.yaml`. Returns the ONNX path.
std::string WriteModel(const std::string& name, const std::string& onnx_bytes) {
  const fs::path dir = testing::TempDir("sensor_fault_" + name);
  WriteBytes((dir / (name + ".onnx")).string(), onnx_bytes);
  fs::copy_file(testing::SourcePath("test/learning/fixtures/tiny.yaml"), dir / (name + ".yaml"),
                fs::copy_options::overwrite_existing);
  return (dir / (name + ".onnx")).string();
}

std::string TinyOnnx() {
  return ReadBytes(testing::SourcePath("test/learning/fixtures/tiny.onnx"));
}

// The tiny network with its displacement-head bias (TensorProto name, then raw_data: 3 floats)
// set to NaN: every output of the displacement head is NaN, the shapes are unchanged.
std::string NanOutputOnnx() {
  std::string bytes = TinyOnnx();
  const std::string tag = std::string("\x42\x16") + "displacement_head.bias" + "\x4a\x0c";
  const size_t at = bytes.find(tag);
  EXPECT_NE(at, std::string::npos) << "tiny.onnx layout changed";
  if (at == std::string::npos) return bytes;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int k = 0; k < 3; ++k) {
    std::memcpy(&bytes[at + tag.size() + 4 * k], &nan, sizeof(float));
  }
  return bytes;
}

EstimatorConfig WithModel(const std::string& preset, const std::string& model) {
  EstimatorConfig c = Preset(preset);
  c.model_path = model;
  return c;
}

// A corrupt model is an InputError naming the file before any estimate is made (vikd_run prints
// it and exits 1), for both estimator families.
void ExpectModelError(const std::string& model, const std::string& what) {
  for (const char* preset : {"FG-IKD", "EKF-IKD"}) {
    SCOPED_TRACE(preset);
    try {
      RunEstimator(Clean(), WithModel(preset, model));
      ADD_FAILURE() << "expected an InputError for " << model;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), model) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
}

TEST(SensorFaults, TruncatedModelFileIsAClearError) {
  const std::string bytes = TinyOnnx();
  ExpectModelError(WriteModel("truncated", bytes.substr(0, bytes.size() / 2)),
                   "not a valid ONNX model");
}

TEST(SensorFaults, GarbageModelFileIsAClearError) {
  std::mt19937 rng(3);
  std::string garbage(4096, '\0');
  for (char& c : garbage) c = static_cast<char>(rng() & 0xff);
  ExpectModelError(WriteModel("garbage", garbage), "not a valid ONNX model");
}

TEST(SensorFaults, ModelWithAnUnknownOperatorIsAClearError) {
  // Well-formed protobuf with the declared signature, but an operator OpenCV does not know.
  std::string bytes = TinyOnnx();
  const std::string conv = std::string("\x22\x04") + "Conv";
  size_t at = bytes.find(conv);
  ASSERT_NE(at, std::string::npos);
  bytes.replace(at + 2, 4, "Cxnv");
  ExpectModelError(WriteModel("unknown_op", bytes), "OpenCV dnn cannot import");
}

TEST(SensorFaults, ModelThatOutputsNanIsSkippedAndCounted) {
  const std::string model = WriteModel("nan_output", NanOutputOnnx());
  // FG-IKD: every inference is skipped (counted), no displacement factor is added, and the
  // estimate is the leg-inertial one.
  const RunResult r = RunEstimator(Clean(), WithModel("FG-IKD", model));
  ASSERT_TRUE(AllFinite(r));
  EXPECT_GT(r.statistics.Get("plugins/displacement.skipped_inference"), 100);
  EXPECT_EQ(r.statistics.Get("plugins/displacement.factors_added"), 0);
  EXPECT_EQ(r.statistics.Get("plugins/displacement.gated"), 0);
  EXPECT_TRUE(r.displacement_records.empty());
  EXPECT_NEAR(ApeOf(Clean(), r.final_G), CleanApe("FG-IK"), 0.05 * CleanApe("FG-IK"));
  // EKF-IKD: the same, through the filter's displacement updater.
  const RunResult f = RunEstimator(Clean(), WithModel("EKF-IKD", model));
  ASSERT_TRUE(AllFinite(f));
  EXPECT_GT(f.statistics.Get("updaters/displacement.skipped_inference"), 100);
  EXPECT_EQ(f.statistics.Get("updaters/displacement.updates"), 0);
  EXPECT_EQ(f.statistics.Get("updaters/displacement.updates_rejected"), 0);
  EXPECT_NEAR(ApeOf(Clean(), f.final_G), CleanApe("EKF-IK"), 0.05 * CleanApe("EKF-IK"));
}

// ---- a forced solver failure ----

// r = 0 on the node's pose, but Evaluate fails (a numerical failure) for the nodes in
// [first, last]: both solvers fail on those updates.
class FailingCost : public ceres::SizedCostFunction<1, 7> {
 public:
  bool Evaluate(double const* const*, double*, double**) const override { return false; }
};

class FailingSolvePlugin : public FactorPlugin {
 public:
  FailingSolvePlugin(int64_t first, int64_t last) : first_(first), last_(last) {}
  std::string name() const override { return "failing_solve"; }
  void OnNodeAdded(Node& node, SmootherContext& context) override {
    if (fired_ >= last_ - first_ + 1 || ++seen_ < first_) return;
    ++fired_;
    context.problem().AddFactor(std::make_unique<FailingCost>(), nullptr, {node.pose},
                                "forced_failure");
  }

 private:
  int64_t first_, last_;
  int64_t seen_ = 0;   // nodes seen, across resets
  int64_t fired_ = 0;  // failing factors added
};

// FG-IK fed by hand (the runner builds its own plugins): leg odometry as RunEstimator computes
// it for probability contacts, then IMU and legs in time order, optionally with the plugin.
struct SmootherRun {
  std::vector<PoseSample> final_G;
  EstimatorStatistics statistics;
};

SmootherRun RunFgIk(const Sequence& seq, std::unique_ptr<FactorPlugin> plugin) {
  const EstimatorConfig c = Preset("FG-IK");
  const Calibration& calib = seq.calibration;
  const RobotModel robot =
      RobotModel::FromUrdfFile(calib.robot.urdf, calib.robot.base_frame, calib.robot.feet);
  LegOdometryRunOptions lo;
  lo.odometry = c.leg_odometry;
  lo.odometry.noise.joint_position = calib.joints.position_noise;
  lo.odometry.noise.joint_velocity = calib.joints.velocity_noise;
  lo.contact.source = ContactOptions::Source::kProbability;
  lo.contact.probability_threshold = calib.contacts.threshold;
  const std::vector<LegVelocityMeasurement> legs =
      RunLegOdometry(robot, calib.imu.T_B_I, LegLogsOf(seq), lo).measurements;
  FixedLagSmoother smoother(c.smoother, ImuParamsOf(calib.imu, c));
  if (plugin) smoother.AddPlugin(std::move(plugin));
  size_t leg_i = 0;
  for (const ImuSample& s : seq.imu) {
    while (leg_i < legs.size() && legs[leg_i].t_ns <= s.t_ns)
      smoother.AddLegVelocity(legs[leg_i++]);
    smoother.AddImu(s);
  }
  smoother.Finish();
  SmootherRun run;
  const Eigen::Isometry3d T_I_G = ImuToGroundTruthFrame(calib);
  for (const NavState& s : smoother.final_trajectory()) {
    Eigen::Isometry3d T_W_I = Eigen::Isometry3d::Identity();
    T_W_I.linear() = s.q_W_I.normalized().toRotationMatrix();
    T_W_I.translation() = s.p_W_I;
    const Eigen::Isometry3d T_W_G = T_W_I * T_I_G;
    run.final_G.push_back({s.t_ns, T_W_G.translation(), Eigen::Quaterniond(T_W_G.linear())});
  }
  run.statistics = smoother.Statistics();
  return run;
}

TEST(SensorFaults, ForcedSolverFailureReinitializesFromTheLastGoodState) {
  // Three consecutive updates around 15 s fail (node rate 20 Hz: nodes 300..302).
  const SmootherRun ok = RunFgIk(Clean(), nullptr);
  const SmootherRun bad = RunFgIk(Clean(), std::make_unique<FailingSolvePlugin>(300, 302));
  ASSERT_TRUE(AllFinite(bad.final_G));
  EXPECT_EQ(ok.statistics.Get("failed_solves"), 0);
  EXPECT_EQ(ok.statistics.Get("reinitializations"), 0);
  // metrics.json: failed_solves and reinitializations, and an event naming the failure.
  EXPECT_EQ(bad.statistics.Get("failed_solves"), 3);
  EXPECT_EQ(bad.statistics.Get("reinitializations"), 3);
  bool logged = false;
  for (const std::string& e : bad.statistics.events) {
    logged = logged || e.find("solver failure") != std::string::npos;
  }
  EXPECT_TRUE(logged);
  // The window restarts from the last good state: the trajectory goes on without a gap larger
  // than the failed updates, and the error stays close to the clean run's.
  for (size_t k = 1; k < bad.final_G.size(); ++k) {
    EXPECT_LE(DeltaSeconds(bad.final_G[k - 1].t_ns, bad.final_G[k].t_ns), 0.25) << k;
  }
  const double ape_ok = ApeOf(Clean(), ok.final_G);
  const double ape_bad = ApeOf(Clean(), bad.final_G);
  std::cout << "FG-IK: APE clean " << ape_ok << " m, with 3 failed solves " << ape_bad << " m\n";
  EXPECT_LE(ape_bad, 1.5 * ape_ok + 0.01) << "clean APE " << ape_ok;
}

}  // namespace
}  // namespace vikd
