// vikd_simulate: writes a simulated quadruped sequence (docs/formats.md) for one of the
// paper's scenarios. See docs/simulator.md.
//
//   vikd_simulate --scenario=slippery --duration_s=30 --seed=1 --out=/tmp/slippery_30s
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "app_flags.h"
#include "vikd/core/error.h"
#include "vikd/io/sequence.h"
#include "vikd/runner/progress.h"
#include "vikd/runner/resources.h"
#include "vikd/simulation/renderer.h"
#include "vikd/simulation/simulator.h"

DEFINE_string(scenario, "flat", "flat | slippery | soft | obstacle | mine");
DEFINE_double(duration_s, 120.0,
              "sequence length [s] (default 120; 600 for --scenario=mine unless given)");
DEFINE_int64(seed, 1, "random seed (0 .. 4294967295); the same seed gives identical files");
DEFINE_string(out, "", "output sequence directory (required)");
DEFINE_string(robot, "", "robot URDF (default: the shipped data/robots/anymal_c_class.urdf)");
DEFINE_string(gait, "trot", "trot | walk");
DEFINE_bool(camera, true, "simulate camera 0 feature tracks (features.csv)");
DEFINE_bool(render_images, false,
            "render camera 0's images (cam0/, one PNG per frame) from the true camera pose instead "
            "of writing simulated feature tracks (features.csv); docs/simulator.md \"Rendered "
            "images\"");
DEFINE_double(image_noise, 1.0, "--render_images: sensor noise sigma [grey levels]");
DEFINE_int32(pillars, 0,
             "round floor-to-ceiling pillars in the lab room, kept clear of the walked path: seen "
             "by the camera only (rendered and occluding; docs/simulator.md \"Pillars\")");
DEFINE_bool(noise, true, "sensor noise, biases, vibration, delays and outliers (false: exact)");
DEFINE_bool(vibration, true, "touchdown vibration in the accelerometer and gyroscope");
DEFINE_bool(torques, false, "write quasi-static joint torques (tau_ columns of joints.csv)");
DEFINE_string(name, "", "sequence name (default <scenario>_<duration>s_seed<seed>)");
DEFINE_bool(overwrite, false, "replace the sequence files of an existing output directory");
DEFINE_string(base_frame, "base", "URDF base link");
DEFINE_string(feet, "LF_FOOT,RF_FOOT,LH_FOOT,RH_FOOT", "comma-separated URDF foot frames");
DEFINE_string(imu_frame, "imu_link", "URDF link of the IMU (empty: base origin)");
DEFINE_string(camera_frame, "depth_camera_front_color_optical_frame", "URDF link of camera 0");
DEFINE_double(step_frequency_base_spread_hz, 0.3,
              "spread of the per-sequence cadence at zero speed f0 in [min, min + spread] Hz "
              "(GaitOptions; docs/simulator.md \"Speed dependence\"); applied only when given");
DEFINE_double(step_frequency_wander_hz, 0.15,
              "random wander of the cadence, uniform in +-this [Hz] (GaitOptions); applied only "
              "when given");
DEFINE_double(gait_signature_variation, 1.0,
              "scale in [0, 1] of the random variation of the gait's inertial signature (cadence, "
              "bob, braking, surge; docs/simulator.md): 1 the shipped randomization, 0 one robot "
              "with one controller");
DEFINE_double(joint_offset_rad, 0.0,
              "sigma [rad] of a constant per-joint encoder calibration offset drawn per sequence "
              "(JointSimOptions::encoder_offset_rad; docs/simulator.md); 0: none");
DEFINE_double(foot_radius_m, 0.0,
              "radius [m] of rounded feet that roll over the ground in stance, so that the "
              "measured foot centre moves (JointSimOptions::foot_radius_m; docs/simulator.md); "
              "0: point feet");
DEFINE_double(slip_speed_scale, 1.0,
              "multiplies the slip peak-speed range of slippery patches and mine dust "
              "(TerrainOptions min/max_slip_speed_mps; a slip moves the foot by v_p T/2); "
              "applied only when given");
DEFINE_double(sink_scale, 1.0,
              "multiplies the sink-depth range of soft patches (and with it the soil shear, "
              "soft_shear_ratio x depth); applied only when given");
DEFINE_double(board_slip_rate_hz, 0.0,
              "board slips: the whole robot slides with all stance feet on slippery patches, "
              "at this rate while walking there (TerrainOptions board_slip_*; "
              "docs/simulator.md \"Board slips\"); 0 disables");
DEFINE_double(board_slip_speed_scale, 1.0,
              "multiplies the board-slip peak-speed range (min/max_board_slip_speed_mps); applied "
              "only when given");
DEFINE_string(progress, "auto",
              "progress on stderr (percent of sequence time, real-time factor, ETA): auto (only "
              "when stderr is a terminal) | on | off");

namespace {

// IK misses above this are a foot out of reach, not round-off (the defaults: 1e-9 m).
constexpr double kMaxIkErrorM = 1e-3;

namespace fs = std::filesystem;

const char* const kSequenceFiles[] = {"sequence.yaml",   "calibration.yaml", "imu.csv",
                                      "joints.csv",      "contacts.csv",     "features.csv",
                                      "groundtruth.csv", "terrain.csv",      "events.csv"};

int Fail(const std::string& message, int code = 1) {
  std::cerr << "vikd_simulate: " << message << "\n";
  return code;
}

// The command line recorded in sequence.yaml, read before gflags consumes the arguments. The
// output location is left out so that the same seed gives the same files wherever they are
// written.
std::string RecordedCommandLine(int argc, char** argv) {
  std::string command_line = "vikd_simulate";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--out" || arg == "-out") {
      ++i;  // "--out DIR": skip the value too
      continue;
    }
    if (arg.rfind("--out=", 0) == 0 || arg.rfind("-out=", 0) == 0 ||
        arg.rfind("--overwrite", 0) == 0 || arg.rfind("-overwrite", 0) == 0) {
      continue;
    }
    command_line += " " + arg;
  }
  return command_line;
}

// Parses --scenario and --gait into *options, resolves the duration and checks the other flags
// (filling in the shipped robot); returns 0, or the exit code after printing the message.
int CheckFlags(vikd::sim::SimulatorOptions* options, double* duration_s) {
  if (!vikd::sim::ParseScenario(FLAGS_scenario, &options->scenario.scenario)) {
    return Fail(
        "--scenario: expected flat, slippery, soft, obstacle or mine, got '" + FLAGS_scenario + "'",
        2);
  }
  if (!vikd::sim::ParseGait(FLAGS_gait, &options->scenario.gait.type)) {
    return Fail("--gait: expected trot or walk, got '" + FLAGS_gait + "'", 2);
  }
  double duration = FLAGS_duration_s;
  if (options->scenario.scenario == vikd::sim::Scenario::kMine &&
      gflags::GetCommandLineFlagInfoOrDie("duration_s").is_default) {
    duration = 600.0;
  }
  if (!std::isfinite(duration) || duration < 1.0 || duration > 86400.0) {
    return Fail(
        "--duration_s: expected a duration in [1, 86400] s, got " + std::to_string(duration), 2);
  }
  vikd::ProgressMode progress;
  if (!vikd::ParseProgressMode(FLAGS_progress, &progress)) {
    return Fail("--progress: expected auto, on or off, got '" + FLAGS_progress + "'", 2);
  }
  if (FLAGS_seed < 0 || FLAGS_seed > 4294967295LL) {
    return Fail("--seed: expected 0 .. 4294967295, got " + std::to_string(FLAGS_seed), 2);
  }
  if (FLAGS_out.empty()) return Fail("--out: expected an output directory", 2);
  if (FLAGS_robot.empty()) FLAGS_robot = vikd::FindResource("robots/anymal_c_class.urdf");
  if (!fs::is_regular_file(FLAGS_robot)) {
    return Fail("--robot: no such URDF file: '" + FLAGS_robot + "' (set VIKD_DATA_DIR?)", 2);
  }
  if (FLAGS_render_images && !FLAGS_camera) {
    return Fail("--render_images needs the camera (--camera=true)", 2);
  }
  vikd::sim::RenderOptions render;
  render.image_noise = FLAGS_image_noise;
  if (std::string why; !render.IsValid(&why)) return Fail("--image_noise: " + why, 2);
  if (FLAGS_pillars != 0 && options->scenario.scenario == vikd::sim::Scenario::kMine) {
    return Fail("--pillars: the mine's tunnels have no pillars (lab scenarios only)", 2);
  }
  *duration_s = duration;
  return 0;
}

// Fills the rest of *options from the checked flags.
void ApplyFlags(double duration_s, const std::string& command_line,
                vikd::sim::SimulatorOptions* options) {
  options->scenario.duration_s = duration_s;
  options->scenario.seed = static_cast<uint32_t>(FLAGS_seed);
  options->urdf = FLAGS_robot;
  options->base_frame = FLAGS_base_frame;
  options->feet = vikd::app::SplitList(FLAGS_feet);
  options->imu_frame = FLAGS_imu_frame;
  options->camera_frame = FLAGS_camera_frame;
  options->name = FLAGS_name;
  options->command_line = command_line;
  options->keep_sample_truth = false;
  if (!FLAGS_noise) {
    const bool camera = options->sensors.camera.enabled;
    options->sensors = vikd::sim::SensorOptions::NoiseFree();
    options->sensors.camera.enabled = camera;
  }
  options->sensors.camera.enabled = FLAGS_camera;
  if (!FLAGS_vibration) options->sensors.imu.touchdown_vibration = false;
  options->sensors.joints.torques = FLAGS_torques;
  options->sensors.joints.encoder_offset_rad = FLAGS_joint_offset_rad;
  options->sensors.joints.foot_radius_m = FLAGS_foot_radius_m;
  options->sensors.camera.room_pillars = FLAGS_pillars;
  // Gait overrides: only flags given on the command line change GaitOptions, so the defaults
  // stay those of the library (and the files byte-identical to a run without the flags).
  auto given = [](const char* flag) {
    return !gflags::GetCommandLineFlagInfoOrDie(flag).is_default;
  };
  if (given("step_frequency_base_spread_hz")) {
    options->scenario.gait.step_frequency_base_spread_hz = FLAGS_step_frequency_base_spread_hz;
  }
  if (given("step_frequency_wander_hz")) {
    options->scenario.gait.step_frequency_wander_hz = FLAGS_step_frequency_wander_hz;
  }
  if (given("gait_signature_variation")) {
    options->scenario.gait.signature_variation = FLAGS_gait_signature_variation;
  }
  // Terrain severity (docs/simulator.md "Severity"): how badly leg odometry fails there.
  vikd::sim::TerrainOptions& terrain = options->scenario.terrain;
  if (given("slip_speed_scale")) {
    terrain.min_slip_speed_mps *= FLAGS_slip_speed_scale;
    terrain.max_slip_speed_mps *= FLAGS_slip_speed_scale;
  }
  if (given("sink_scale")) {
    terrain.min_sink_m *= FLAGS_sink_scale;
    terrain.max_sink_m *= FLAGS_sink_scale;
  }
  if (given("board_slip_rate_hz")) terrain.board_slip_rate_hz = FLAGS_board_slip_rate_hz;
  if (given("board_slip_speed_scale")) {
    terrain.min_board_slip_speed_mps *= FLAGS_board_slip_speed_scale;
    terrain.max_board_slip_speed_mps *= FLAGS_board_slip_speed_scale;
  }
}

// Readies --out for the sequence files; returns 0, or the exit code after printing the message.
int PrepareOutputDirectory() {
  // Never mix the files of two runs: refuse a non-empty directory unless --overwrite.
  std::error_code ec;
  if (fs::exists(FLAGS_out, ec)) {
    if (!fs::is_directory(FLAGS_out, ec)) {
      return Fail("--out: " + FLAGS_out + " exists and is not a directory", 2);
    }
    if (!fs::is_empty(FLAGS_out, ec)) {
      if (!FLAGS_overwrite) {
        return Fail("--out: " + FLAGS_out +
                        " is not empty; pass --overwrite=true to replace its sequence files",
                    2);
      }
      for (const char* f : kSequenceFiles) fs::remove(fs::path(FLAGS_out) / f, ec);
      fs::remove_all(fs::path(FLAGS_out) / "cam0", ec);
    }
  }
  return 0;
}

// --render_images: camera 0's images into --out/cam0/data/, in place of the simulated tracks.
void RenderImages(const vikd::sim::SimulatorOptions& options,
                  const vikd::ProgressLine::Options& line_options,
                  vikd::sim::SimulationResult* result) {
  vikd::sim::RenderOptions render;
  render.image_noise = FLAGS_image_noise;
  vikd::ProgressLine line(&std::cerr, "vikd_simulate: rendering", line_options);
  const double duration_s = options.scenario.duration_s;
  result->sequence.images = vikd::sim::RenderSequenceImages(
      *result, options, render, (fs::path(FLAGS_out) / "cam0" / "data").string(),
      [&line, duration_s](double f) { line.Update(f, f * duration_s); });
  line.Clear();
  // The simulated tracks are replaced: sequence.yaml names the images instead.
  vikd::SequenceInfo& info = result->sequence.info;
  const std::string tracks = ", " + std::to_string(result->truth.stats.num_features) + " features";
  if (const size_t at = info.description.find(tracks); at != std::string::npos) {
    info.description.replace(
        at, tracks.size(),
        ", " + std::to_string(result->sequence.images.size()) + " rendered camera images");
  }
  info.tags.push_back("rendered");
  result->sequence.features.clear();
  result->truth.features.clear();
}

// Whether to draw the progress line: --progress, with auto resolved against stderr.
bool ShowProgress() {
  vikd::ProgressMode mode = vikd::ProgressMode::kAuto;
  vikd::ParseProgressMode(FLAGS_progress, &mode);  // CheckFlags rejected other values
  return vikd::ResolveProgressMode(mode, fileno(stderr)) == vikd::ProgressMode::kOn;
}

// Prints the one-line summary of a written sequence, and a warning for IK misses.
void PrintSummary(const vikd::sim::SimulationResult& result) {
  const vikd::sim::SimulationStats& s = result.truth.stats;
  char camera[128];
  if (!result.sequence.images.empty()) {
    std::snprintf(camera, sizeof(camera), "%zu images rendered", result.sequence.images.size());
  } else {
    std::snprintf(camera, sizeof(camera), "%lld features in %lld tracks",
                  static_cast<long long>(s.num_features), static_cast<long long>(s.num_tracks));
  }
  if (s.num_pillars > 0) {
    const size_t n = std::strlen(camera);
    std::snprintf(camera + n, sizeof(camera) - n, " (%d pillars)", s.num_pillars);
  }
  std::printf(
      "wrote %s: '%s', %.1f s, %zu IMU samples, %.1f m walked (max %.2f m/s), %d stances, "
      "%d slips, %d sinks, %d standstills, ground %.2f..%.2f m, %s, %.1f s blackout, IK "
      "failures %d (max error %.1e m); simulated in %.2f s\n",
      FLAGS_out.c_str(), result.sequence.info.name.c_str(), result.sequence.info.duration_s,
      result.sequence.imu.size(), s.distance_m, s.max_speed_mps, s.num_stances, s.num_slips,
      s.num_sinks, s.num_stands, s.min_height_m, s.max_height_m, camera, s.blackout_s,
      s.ik_failures, s.max_ik_error_m, s.wall_time_s);
  if (s.ik_failures > 0) {
    std::fprintf(stderr,
                 "vikd_simulate: warning: %d samples missed the IK tolerance (worst %.2e m); "
                 "the kinematics of those samples are not exact\n",
                 s.ik_failures, s.max_ik_error_m);
  }
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(
      "writes a simulated quadruped sequence\n"
      "  vikd_simulate --scenario=flat|slippery|soft|obstacle|mine --duration_s=120 --seed=1 "
      "--out=DIR [--robot=URDF] [--gait=trot|walk] [--camera=true]");
  const std::string command_line = RecordedCommandLine(argc, argv);
  if (vikd::app::ParseFlags(&argc, &argv, __FILE__)) return 0;
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  if (argc > 1) return Fail(std::string("unexpected argument '") + argv[1] + "'", 2);

  vikd::sim::SimulatorOptions options;
  double duration_s = 0.0;
  if (const int code = CheckFlags(&options, &duration_s); code != 0) return code;
  ApplyFlags(duration_s, command_line, &options);
  std::string why;
  if (!options.IsValid(&why)) return Fail("invalid options: " + why, 2);
  if (const int code = PrepareOutputDirectory(); code != 0) return code;

  vikd::ProgressLine::Options line_options;
  line_options.enabled = ShowProgress();
  vikd::ProgressLine line(&std::cerr, "vikd_simulate:", line_options);
  options.progress = [&line, duration_s](double f) { line.Update(f, f * duration_s); };
  try {
    vikd::sim::SimulationResult result = vikd::sim::Simulate(options);
    line.Clear();
    // A foot out of its leg's reach (a slip or sink too large for the leg) leaves the leg
    // stretched and singular: its joint angles and velocities would not be physical.
    const vikd::sim::SimulationStats& st = result.truth.stats;
    if (st.max_ik_error_m > kMaxIkErrorM) {
      char msg[320];
      std::snprintf(msg, sizeof(msg),
                    "foot %s left its leg's workspace at t = %.3f s (IK missed by up to %.3f m "
                    "at %d samples): the joint data would not be physical, so nothing was "
                    "written; lower --slip_speed_scale / --sink_scale",
                    st.first_ik_failure_foot.c_str(), st.first_ik_failure_s, st.max_ik_error_m,
                    st.ik_failures);
      return Fail(msg, 1);
    }
    if (FLAGS_render_images) RenderImages(options, line_options, &result);
    vikd::WriteSequence(result.sequence, FLAGS_out);
    PrintSummary(result);
  } catch (const vikd::InputError& e) {
    line.Clear();
    return Fail(e.what());
  } catch (const std::exception& e) {
    line.Clear();
    return Fail(std::string("failed: ") + e.what());
  }
  return 0;
}
