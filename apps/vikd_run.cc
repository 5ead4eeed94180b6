// vikd_run: runs estimator presets over logged sequences and writes trajectories, metrics,
// plots and a sequences × presets summary table (DESIGN §8).
//
//   vikd_run --sequence=DIR[,DIR...] --estimators=FG-IK,FG-IKD --out=DIR [--config=YAML]
//            [--model=ONNX] [--plots=true] [--rpe_delta_m=5] [--init=stationary|groundtruth]
#include <gflags/gflags.h>
#include <glog/logging.h>
#include <malloc.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

#include "vikd/core/error.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/evaluation/trajectory.h"
#include "vikd/io/sequence.h"
#include "vikd/runner/presets.h"

DEFINE_string(sequence, "", "Sequence directory, or a comma-separated list");
DEFINE_string(estimators, "FG-IK", "Comma-separated presets (FG-IK, FG-IKD, ...)");
DEFINE_string(out, "", "Output directory");
DEFINE_string(config, "", "Optional estimator configuration YAML (see docs/estimation.md)");
DEFINE_string(model, "", "ONNX model of the learned displacement (default: the shipped one)");
DEFINE_bool(plots, true, "Write PNG plots (needs Debian's python3-matplotlib)");
DEFINE_double(rpe_delta_m, 5.0, "RPE distance [m]");
DEFINE_string(init, "", "Override initialization: stationary | groundtruth");
DEFINE_string(python, VIKD_PYTHON, "Python interpreter with matplotlib for the plots");

namespace fs = std::filesystem;
namespace ev = vikd::evaluation;
using vikd::evaluation::JsonString;

namespace {

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

std::string DefaultModel() {
  const std::string in_source = std::string(VIKD_SOURCE_DIR) + "/data/models/displacement.onnx";
  return in_source;
}

struct Quantiles {
  double median = 0, p90 = 0, p95 = 0, p99 = 0, max = 0;
};

Quantiles ComputeQuantiles(std::vector<double> v) {
  Quantiles q;
  if (v.empty()) return q;
  std::sort(v.begin(), v.end());
  auto at = [&](double f) {
    return v[std::min(v.size() - 1, static_cast<size_t>(f * (v.size() - 1) + 0.5))];
  };
  q.median = at(0.5);
  q.p90 = at(0.9);
  q.p95 = at(0.95);
  q.p99 = at(0.99);
  q.max = v.back();
  return q;
}

std::string Num(double v, int precision = 6, const char* missing = "null") {
  if (!std::isfinite(v)) return missing;
  std::ostringstream os;
  os << std::setprecision(precision) << v;
  return os.str();
}

struct Cell {
  bool ok = false;
  bool has_metrics = false;
  std::string error;
  ev::ErrorStatistics ape, rpe;
  double realtime_factor = 0;
  double update_median_ms = 0;
};

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw vikd::InputError(path.string(), 0, "", "cannot write file");
  f << text;
}

}  // namespace

int main(int argc, char** argv) {
  // CHOLMOD (SuiteSparse) starts its own OpenMP threads whatever Ceres' num_threads says, and
  // glibc hands memory back to the OS after every solve; both cost more than the solve itself
  // on a window this small (docs/RESULTS.md). Single-threaded, no trimming.
  setenv("OMP_NUM_THREADS", "1", 0);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_MMAP_THRESHOLD, 64 * 1024 * 1024);
  gflags::SetUsageMessage(
      "vikd_run --sequence=DIR[,DIR...] --estimators=FG-IK,FG-IKD --out=DIR [--config=YAML] "
      "[--model=ONNX]");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  if (FLAGS_sequence.empty() || FLAGS_out.empty()) {
    std::cerr << "vikd_run: --sequence and --out are required\n";
    return 2;
  }
  const auto sequences = Split(FLAGS_sequence);
  const auto presets = Split(FLAGS_estimators);
  std::map<std::string, vikd::EstimatorConfig> configs;
  for (const auto& name : presets) {
    vikd::EstimatorConfig cfg;
    std::string why;
    if (!vikd::MakePreset(name, &cfg, &why)) {
      std::cerr << "vikd_run: " << why << "\n";
      return 2;
    }
    try {
      if (!FLAGS_config.empty()) vikd::ApplyConfigYaml(FLAGS_config, &cfg);
    } catch (const vikd::InputError& e) {
      std::cerr << "vikd_run: " << e.what() << "\n";
      return 2;
    }
    if (FLAGS_init == "groundtruth") {
      cfg.smoother.init.mode = vikd::InitOptions::Mode::kGroundTruth;
    } else if (FLAGS_init == "stationary") {
      cfg.smoother.init.mode = vikd::InitOptions::Mode::kStationary;
    } else if (!FLAGS_init.empty()) {
      std::cerr << "vikd_run: --init must be stationary or groundtruth, got '" << FLAGS_init
                << "'\n";
      return 2;
    }
    if (cfg.use_displacement) {
      cfg.model_path = FLAGS_model.empty() ? DefaultModel() : FLAGS_model;
      if (!fs::exists(cfg.model_path)) {
        std::cerr << "vikd_run: preset " << name << " needs the displacement model, but '"
                  << cfg.model_path << "' does not exist (pass --model=FILE)\n";
        return 2;
      }
    }
    configs[name] = cfg;
  }

  fs::create_directories(FLAGS_out);
  std::map<std::string, std::map<std::string, Cell>> table;
  std::vector<std::string> seq_names;
  bool all_ok = true;
  for (const auto& dir : sequences) {
    vikd::Sequence seq;
    try {
      seq = vikd::ReadSequence(dir);
    } catch (const vikd::InputError& e) {
      std::cerr << "vikd_run: " << e.what() << "\n";
      all_ok = false;
      continue;
    }
    const std::string seq_name =
        seq.info.name.empty() ? fs::path(dir).filename().string() : seq.info.name;
    seq_names.push_back(seq_name);
    const fs::path seq_out = fs::path(FLAGS_out) / seq_name;
    fs::create_directories(seq_out);
    ev::Trajectory gt;
    if (seq.HasGroundTruth()) {
      gt = ev::TrajectoryFromGroundTruth(seq.groundtruth, seq.dir + "/groundtruth.csv");
      ev::WriteTumTrajectory(gt, (seq_out / "groundtruth.tum").string());
    }
    std::vector<std::string> plot_args;
    for (const auto& name : presets) {
      Cell& cell = table[seq_name][name];
      const fs::path out = seq_out / name;
      fs::create_directories(out);
      std::cerr << "[" << seq_name << "] " << name << ": running\n";
      vikd::RunResult result;
      try {
        int last_decile = -1;
        result = vikd::RunEstimator(seq, configs[name], [&](double f) {
          const int decile = static_cast<int>(10 * f);
          if (decile == last_decile) return;
          last_decile = decile;
          std::cerr << "\r[" << seq_name << "] " << name << ": " << std::setw(3) << 10 * decile
                    << " %" << std::flush;
        });
        std::cerr << "\n";
      } catch (const vikd::InputError& e) {
        std::cerr << "\nvikd_run: [" << seq_name << "] " << name << ": " << e.what() << "\n";
        cell.error = e.what();
        all_ok = false;
        continue;
      }
      const ev::Trajectory est = ev::TrajectoryFromPoses(result.final_G, name);
      ev::WriteTumTrajectory(est, (out / "trajectory.tum").string());
      ev::WriteTumTrajectory(ev::TrajectoryFromPoses(result.online_G, name + " online"),
                             (out / "trajectory_online.tum").string());
      ev::WriteTumTrajectory(ev::TrajectoryFromPoses(result.high_rate_G, name + " high rate"),
                             (out / "trajectory_imu_rate.tum").string());
      const Quantiles q = ComputeQuantiles(result.stats.update_ms);
      cell.ok = true;
      cell.realtime_factor = result.duration_s / std::max(result.processing_s, 1e-9);
      cell.update_median_ms = q.median;
      std::ostringstream js;
      js << "{\n  \"sequence\": " << JsonString(seq_name) << ",\n  \"preset\": " << JsonString(name)
         << ",\n";
      if (seq.HasGroundTruth()) {
        ev::EvaluationOptions eo;
        eo.rpe_delta_m = FLAGS_rpe_delta_m;
        try {
          const ev::EvaluationResult r = ev::Evaluate(gt, est, eo);
          cell.has_metrics = true;
          cell.ape = r.ape;
          cell.rpe = r.rpe;
          js << "  \"ape\": " << ev::ToJson(r.ape) << ",\n  \"rpe\": " << ev::ToJson(r.rpe)
             << ",\n  \"rpe_delta_m\": " << Num(FLAGS_rpe_delta_m) << ",\n";
          ev::WriteRpeCsv(r.rpe_pairs, (out / "rpe.csv").string());
          ev::WriteTumTrajectory(r.estimate_aligned, (out / "trajectory_aligned.tum").string());
          plot_args.push_back(name + "=" + (out / "trajectory_aligned.tum").string());
        } catch (const vikd::InputError& e) {
          js << "  \"evaluation_error\": " << JsonString(e.what()) << ",\n";
        }
      }
      js << "  \"duration_s\": " << Num(result.duration_s)
         << ",\n  \"processing_s\": " << Num(result.processing_s)
         << ",\n  \"realtime_factor\": " << Num(cell.realtime_factor)
         << ",\n  \"update_ms\": {\"median\": " << Num(q.median) << ", \"p90\": " << Num(q.p90)
         << ", \"p95\": " << Num(q.p95) << ", \"p99\": " << Num(q.p99)
         << ", \"max\": " << Num(q.max) << ", \"n\": " << result.stats.update_ms.size()
         << "},\n  \"timing\": {\"solve_ms_median\": "
         << Num(ComputeQuantiles(result.stats.solve_ms).median) << ", \"marginalize_ms_median\": "
         << Num(ComputeQuantiles(result.stats.marginalize_ms).median)
         << ", \"ceres_preprocessor_s\": " << Num(result.stats.ceres_preprocessor_s)
         << ", \"ceres_linear_solver_s\": " << Num(result.stats.ceres_linear_solver_s)
         << ", \"ceres_jacobian_s\": " << Num(result.stats.ceres_jacobian_s)
         << ", \"ceres_residual_s\": " << Num(result.stats.ceres_residual_s)
         << ", \"ceres_minimizer_s\": " << Num(result.stats.ceres_minimizer_s)
         << ", \"ceres_iterations\": " << result.stats.ceres_iterations
         << ", \"gn_layout_s\": " << Num(result.stats.gn_layout_s)
         << ", \"gn_linearize_s\": " << Num(result.stats.gn_linearize_s)
         << ", \"gn_analyze_s\": " << Num(result.stats.gn_analyze_s)
         << ", \"gn_factorize_s\": " << Num(result.stats.gn_factorize_s)
         << ", \"gn_step_s\": " << Num(result.stats.gn_step_s)
         << ", \"gn_iterations\": " << result.stats.gn_iterations
         << ", \"gn_rejected_steps\": " << result.stats.gn_rejected_steps
         << ", \"gn_analyses\": " << result.stats.gn_analyses
         << ", \"gauss_newton_fallbacks\": " << result.stats.gauss_newton_fallbacks
         << ", \"marginalization_cholesky\": " << result.stats.marginalization_cholesky << "}"
         << ",\n  \"nodes\": " << result.stats.nodes
         << ",\n  \"reinitializations\": " << result.stats.reinitializations
         << ",\n  \"failed_solves\": " << result.stats.failed_solves
         << ",\n  \"leg_factors\": " << result.stats.leg_factors
         << ",\n  \"leg_intervals_without_legs\": " << result.stats.leg_intervals_without_legs
         << ",\n  \"leg_slip_rejection_rate\": "
         << Num(result.leg_stats.leg_samples_evaluated > 0
                    ? static_cast<double>(result.leg_stats.leg_samples_rejected) /
                          result.leg_stats.leg_samples_evaluated
                    : 0.0)
         << ",\n  \"plugins\": {";
      for (size_t i = 0; i < result.plugin_counters.size(); ++i) {
        js << (i ? ", " : "") << JsonString(result.plugin_counters[i].first) << ": "
           << Num(result.plugin_counters[i].second);
      }
      js << "},\n  \"events\": [";
      for (size_t i = 0; i < result.stats.events.size(); ++i) {
        js << (i ? ", " : "") << JsonString(result.stats.events[i]);
      }
      js << "]\n}\n";
      WriteFile(out / "metrics.json", js.str());
      vikd::WriteNavStatesCsv(result.final_I, (out / "states.csv").string());
      if (!result.displacement_records.empty()) {
        vikd::WriteDisplacementRecordsCsv(result.displacement_records,
                                          (out / "displacements.csv").string());
      }
      std::cerr << "[" << seq_name << "] " << name << ": APE rmse "
                << (cell.has_metrics ? Num(cell.ape.rmse, 4, "n/a") : "n/a") << " m, RPE rmse "
                << (cell.has_metrics ? Num(cell.rpe.rmse, 4, "n/a") : "n/a") << " m, "
                << Num(cell.realtime_factor, 3) << "x real time\n";
    }
    if (FLAGS_plots && seq.HasGroundTruth() && !plot_args.empty() && !FLAGS_python.empty()) {
      std::ostringstream cmd;
      cmd << FLAGS_python << " " << VIKD_SOURCE_DIR << "/apps/plot_results.py --out "
          << seq_out.string() << " --reference " << (seq_out / "groundtruth.tum").string()
          << " --title " << seq_name;
      for (const auto& a : plot_args) cmd << " --estimate " << a;
      if (!seq.terrain.empty()) {
        cmd << " --terrain " << seq.dir << "/terrain.csv";
      }
      for (const auto& name : presets) {
        if (fs::exists(seq_out / name / "rpe.csv")) {
          cmd << " --rpe " << name << "=" << (seq_out / name / "rpe.csv").string();
        }
      }
      cmd << " > " << (seq_out / "plots.log").string() << " 2>&1";
      if (std::system(cmd.str().c_str()) != 0) {
        std::cerr << "vikd_run: plotting failed, see " << (seq_out / "plots.log").string() << "\n";
      }
    }
  }

  // Summary table, sequences × presets (like the paper's Tables 1-3).
  std::ostringstream md, js;
  md << "| sequence |";
  for (const auto& p : presets) md << " " << p << " APE [m] |";
  for (const auto& p : presets) md << " " << p << " RPE " << Num(FLAGS_rpe_delta_m) << " m [m] |";
  for (const auto& p : presets) md << " " << p << " RTF |";
  md << "\n|---|";
  for (size_t i = 0; i < 3 * presets.size(); ++i) md << "---|";
  md << "\n";
  js << "{\n  \"rpe_delta_m\": " << Num(FLAGS_rpe_delta_m) << ",\n  \"results\": [";
  bool first = true;
  for (const auto& s : seq_names) {
    md << "| " << s << " |";
    for (const auto& p : presets) {
      const Cell& c = table[s][p];
      md << " " << (c.has_metrics ? Num(c.ape.rmse, 3, "n/a") : (c.ok ? "n/a" : "failed")) << " |";
    }
    for (const auto& p : presets) {
      const Cell& c = table[s][p];
      md << " " << (c.has_metrics ? Num(c.rpe.rmse, 3, "n/a") : (c.ok ? "n/a" : "failed")) << " |";
    }
    for (const auto& p : presets) {
      const Cell& c = table[s][p];
      md << " " << (c.ok ? Num(c.realtime_factor, 3) : "failed") << " |";
      js << (first ? "\n" : ",\n") << "    {\"sequence\": " << JsonString(s)
         << ", \"preset\": " << JsonString(p) << ", \"ok\": " << (c.ok ? "true" : "false");
      if (c.has_metrics) {
        js << ", \"ape\": " << ev::ToJson(c.ape) << ", \"rpe\": " << ev::ToJson(c.rpe);
      }
      if (!c.error.empty()) js << ", \"error\": " << JsonString(c.error);
      js << ", \"realtime_factor\": " << Num(c.realtime_factor)
         << ", \"update_ms_median\": " << Num(c.update_median_ms) << "}";
      first = false;
    }
    md << "\n";
  }
  js << "\n  ]\n}\n";
  WriteFile(fs::path(FLAGS_out) / "summary.md", md.str());
  WriteFile(fs::path(FLAGS_out) / "summary.json", js.str());
  std::cout << md.str();
  return all_ok ? 0 : 1;
}
