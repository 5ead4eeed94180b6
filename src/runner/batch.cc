#include "vikd/runner/batch.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <memory>
#include <mutex>
#include <ostream>
#include <sstream>
#include <thread>

#include "vikd/core/error.h"
#include "vikd/core/quantiles.h"
#include "vikd/evaluation/trajectory.h"
#include "vikd/io/sequence.h"
#include "vikd/runner/presets.h"
#include "vikd/runner/progress.h"
#include "vikd/runner/report.h"
#include "vikd/runner/resources.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
namespace ev = evaluation;
using Json = ev::Json;

// A number with `precision` significant digits, as text (tables, logs); `missing` if not finite.
std::string Num(double v, int precision = 6, const char* missing = "null") {
  if (!std::isfinite(v)) return missing;
  std::ostringstream os;
  os << std::setprecision(precision) << v;
  return os.str();
}

// A statistic as JSON: integers as integers, other numbers to 6 significant digits (run
// statistics are not worth more, and stable digits keep files comparable), null if not finite.
Json StatNumber(double v) {
  if (!std::isfinite(v)) return nullptr;
  if (v == std::floor(v) && std::abs(v) < 1e15) return static_cast<int64_t>(v);
  return std::stod(Num(v));
}

// Sets j[a][b]...[name] for a path "a/b/name", creating the objects on the way.
void SetPath(Json* j, const std::string& path, Json value) {
  Json* node = j;
  size_t start = 0;
  for (size_t slash = path.find('/'); slash != std::string::npos;
       start = slash + 1, slash = path.find('/', start)) {
    node = &(*node)[path.substr(start, slash - start)];
  }
  (*node)[path.substr(start)] = std::move(value);
}

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw InputError(path.string(), 0, "", "cannot write file");
  f << text;
  if (!f) throw InputError(path.string(), 0, "", "write failed");
}

}  // namespace

bool BatchOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  if (sequences.empty()) return fail("--sequence is required");
  if (presets.empty()) return fail("--estimators is empty");
  if (out_dir.empty()) return fail("--out is required");
  if (!(rpe_delta_m > 0) || !std::isfinite(rpe_delta_m)) return fail("rpe_delta_m must be > 0");
  if (jobs < 1) return fail("--jobs must be >= 1");
  if (!init.empty() && init != "stationary" && init != "groundtruth") {
    return fail("--init must be stationary or groundtruth, got '" + init + "'");
  }
  return true;
}

std::map<std::string, EstimatorConfig> MakeBatchConfigs(const BatchOptions& options) {
  std::map<std::string, EstimatorConfig> configs;
  for (const auto& name : options.presets) {
    EstimatorConfig cfg;
    std::string why;
    if (!MakePreset(name, &cfg, &why)) throw InputError("--estimators", 0, "", why);
    if (!options.config_path.empty()) ApplyConfigYaml(options.config_path, &cfg);
    if (options.init == "groundtruth") {
      cfg.smoother.init.mode = InitOptions::Mode::kGroundTruth;
    } else if (options.init == "stationary") {
      cfg.smoother.init.mode = InitOptions::Mode::kStationary;
    }
    if (cfg.use_displacement) {
      cfg.model_path = options.model_path.empty() ? DefaultModelPath() : options.model_path;
      if (cfg.model_path.empty() || !fs::exists(cfg.model_path)) {
        throw InputError(
            options.model_path.empty() ? "models/displacement.onnx" : options.model_path, 0, "",
            "preset " + name +
                " needs the displacement model, which does not exist (pass "
                "--model=FILE or set VIKD_DATA_DIR)");
      }
    }
    configs[name] = cfg;
  }
  return configs;
}

Json MetricsJson(const std::string& sequence, const std::string& preset, const RunResult& result,
                 const ev::EvaluationResult* evaluation, double rpe_delta_m,
                 const std::string& evaluation_error) {
  Json j = Json::object();
  j["sequence"] = sequence;
  j["preset"] = preset;
  if (evaluation != nullptr) {
    j["ape"] = ev::ToJson(evaluation->ape);
    j["rpe"] = ev::ToJson(evaluation->rpe);
    j["rpe_delta_m"] = StatNumber(rpe_delta_m);
  } else if (!evaluation_error.empty()) {
    j["evaluation_error"] = evaluation_error;
  }
  const EstimatorStatistics& st = result.statistics;
  j["duration_s"] = StatNumber(result.duration_s);
  j["processing_s"] = StatNumber(result.processing_s);
  j["realtime_factor"] = StatNumber(result.duration_s / std::max(result.processing_s, 1e-9));
  const Quantiles q = ComputeQuantiles(st.update_ms);
  j["update_ms"] = {{"median", StatNumber(q.median)}, {"p90", StatNumber(q.p90)},
                    {"p95", StatNumber(q.p95)},       {"p99", StatNumber(q.p99)},
                    {"max", StatNumber(q.max)},       {"n", q.n}};
  for (const auto& [name, value] : st.values) SetPath(&j, name, StatNumber(value));
  const LegOdometryStats& legs = result.leg_stats;
  j["leg_slip_rejection_rate"] =
      StatNumber(legs.leg_samples_evaluated > 0
                     ? static_cast<double>(legs.leg_samples_rejected) / legs.leg_samples_evaluated
                     : 0.0);
  if (!j.contains("plugins")) j["plugins"] = Json::object();
  j["events"] = st.events;
  return j;
}

namespace {

// Everything one run writes into `out`, and its summary cell. Returns the aligned trajectory
// for the plots ("" without ground truth).
std::string WriteRunFiles(const fs::path& out, const std::string& seq_name,
                          const std::string& preset, const RunResult& result,
                          const ev::Trajectory* gt, double rpe_delta_m, BatchCell* cell) {
  const ev::Trajectory est = ev::TrajectoryFromPoses(result.final_G, preset);
  ev::WriteTumTrajectory(est, (out / "trajectory.tum").string());
  ev::WriteTumTrajectory(ev::TrajectoryFromPoses(result.online_G, preset + " online"),
                         (out / "trajectory_online.tum").string());
  ev::WriteTumTrajectory(ev::TrajectoryFromPoses(result.high_rate_G, preset + " high rate"),
                         (out / "trajectory_imu_rate.tum").string());
  cell->ok = true;
  cell->realtime_factor = result.duration_s / std::max(result.processing_s, 1e-9);
  cell->update_median_ms = ComputeQuantiles(result.statistics.update_ms).median;
  std::string aligned, evaluation_error;
  ev::EvaluationResult r;
  if (gt != nullptr) {
    ev::EvaluationOptions eo;
    eo.rpe_delta_m = rpe_delta_m;
    try {
      r = ev::Evaluate(*gt, est, eo);
      cell->has_metrics = true;
      cell->ape = r.ape;
      cell->rpe = r.rpe;
      ev::WriteRpeCsv(r.rpe_pairs, (out / "rpe.csv").string());
      aligned = (out / "trajectory_aligned.tum").string();
      ev::WriteTumTrajectory(r.estimate_aligned, aligned);
    } catch (const InputError& e) {
      evaluation_error = e.what();
    }
  }
  cell->metrics = MetricsJson(seq_name, preset, result, cell->has_metrics ? &r : nullptr,
                              rpe_delta_m, evaluation_error);
  WriteFile(out / "metrics.json", cell->metrics.dump(2) + "\n");
  WriteNavStatesCsv(result.final_I, (out / "states.csv").string());
  if (!result.displacement_records.empty()) {
    WriteDisplacementRecordsCsv(result.displacement_records, (out / "displacements.csv").string());
  }
  return aligned;
}

// Sequence time of a sequence (its IMU span), for progress and ETA.
double SequenceSeconds(const Sequence& seq) {
  return seq.imu.size() < 2 ? 0.0 : DeltaSeconds(seq.imu.front().t_ns, seq.imu.back().t_ns);
}

// How one run reports progress: its own line on the log (serial runs), and/or the fraction
// done to a callback (the aggregate line of parallel runs).
struct RunProgress {
  bool line = false;
  ProgressCallback fraction;
};

// Runs one preset on one sequence into `out`. A run that throws InputError is a failed cell.
std::string RunOne(const Sequence& seq, const std::string& seq_name, const std::string& preset,
                   const EstimatorConfig& config, const ev::Trajectory* gt, const fs::path& out,
                   double rpe_delta_m, const RunProgress& progress, std::ostream& log,
                   BatchCell* cell) {
  fs::create_directories(out);
  log << "[" << seq_name << "] " << preset << ": running";
  if (config.use_displacement) log << " (model " << config.model_path << ")";
  log << "\n";
  ProgressLine::Options line_options;
  line_options.enabled = progress.line;
  ProgressLine line(&log, "[" + seq_name + "] " + preset + ":", line_options);
  const double duration_s = SequenceSeconds(seq);
  RunResult result;
  try {
    result = RunEstimator(seq, config, [&](double f) {
      line.Update(f, f * duration_s);
      if (progress.fraction) progress.fraction(f);
    });
    line.Clear();
  } catch (const InputError& e) {
    line.Clear();
    log << "vikd_run: [" << seq_name << "] " << preset << ": " << e.what() << "\n";
    cell->error = e.what();
    return "";
  }
  const std::string aligned = WriteRunFiles(out, seq_name, preset, result, gt, rpe_delta_m, cell);
  log << "[" << seq_name << "] " << preset << ": APE rmse "
      << (cell->has_metrics ? Num(cell->ape.rmse, 4, "n/a") : "n/a") << " m, RPE rmse "
      << (cell->has_metrics ? Num(cell->rpe.rmse, 4, "n/a") : "n/a") << " m, "
      << Num(cell->realtime_factor, 3) << "x real time\n";
  return aligned;
}

// The PNG files plot_results.py writes into a sequence's folder (its docstring), in the order
// report.md shows them.
const char* const kPlotFiles[] = {"xyz_vs_time.png", "trajectory_xy.png", "rpe_vs_distance.png"};

// The plots of one sequence (plot_results.py) and the files it wrote; a failure is reported,
// not fatal.
void RunPlots(const Sequence& seq, const std::string& seq_name, const fs::path& seq_out,
              const std::vector<std::pair<std::string, std::string>>& aligned,
              const BatchOptions& options, std::ostream& log, std::vector<std::string>* written) {
  const std::string script = FindResource("plot_results.py");
  if (script.empty()) {
    log << "vikd_run: plot_results.py not found (set VIKD_DATA_DIR); no plots\n";
    return;
  }
  std::ostringstream cmd;
  cmd << options.python << " " << script << " --out " << seq_out.string() << " --reference "
      << (seq_out / "groundtruth.tum").string() << " --title " << seq_name;
  for (const auto& [preset, path] : aligned) cmd << " --estimate " << preset << "=" << path;
  if (!seq.terrain.empty()) cmd << " --terrain " << seq.dir << "/terrain.csv";
  for (const auto& preset : options.presets) {
    if (fs::exists(seq_out / preset / "rpe.csv")) {
      cmd << " --rpe " << preset << "=" << (seq_out / preset / "rpe.csv").string();
    }
  }
  cmd << " > " << (seq_out / "plots.log").string() << " 2>&1";
  log << "[" << seq_name << "] plots (" << script << ")\n";
  // Files of an earlier run into the same folder must not pass for this run's plots.
  std::error_code ec;
  for (const char* name : kPlotFiles) fs::remove(seq_out / name, ec);
  if (std::system(cmd.str().c_str()) != 0) {
    log << "vikd_run: plotting failed, see " << (seq_out / "plots.log").string() << "\n";
  }
  for (const char* name : kPlotFiles) {
    if (fs::exists(seq_out / name)) written->push_back(name);
  }
}

// Runs every preset on one sequence directory; false when the sequence cannot be read.
// One sequence read for a batch, with its output folder and ground truth.
struct BatchSequence {
  Sequence seq;
  std::string name;
  fs::path out;
  ev::Trajectory gt;
  std::vector<std::string> aligned;  // per preset: the aligned trajectory, "" without
  std::string error;                 // why the sequence could not be read
};

// Adds a read sequence to the summary, with an empty cell per preset; records an unreadable one.
void AddSequence(const std::string& dir, const BatchSequence& b, bool readable,
                 const BatchOptions& options, BatchSummary* summary) {
  if (!readable) {
    summary->all_ok = false;
    summary->unreadable.emplace_back(dir, b.error);
    return;
  }
  summary->sequences.push_back(b.name);
  summary->sequence_dirs.push_back(dir);
  for (const auto& preset : options.presets) summary->cells[b.name][preset];
}

// The sequence's name, or name_2, name_3, ... when an earlier sequence of the batch has it
// (two simulations with the same seed in different folders): each gets its own row and folder.
std::string UniqueName(const std::string& name, const std::string& dir, const BatchSummary& summary,
                       std::ostream& log) {
  if (summary.cells.count(name) == 0) return name;
  std::string unique;
  for (int k = 2; unique.empty() || summary.cells.count(unique) > 0; ++k) {
    unique = name + "_" + std::to_string(k);
  }
  log << "vikd_run: " << dir << " has the name '" << name << "' of an earlier sequence; its "
      << "results are '" << unique << "'\n";
  return unique;
}

// Reads a sequence, creates its output folder and writes groundtruth.tum; false (logged) when
// the sequence cannot be read.
bool LoadSequence(const std::string& dir, const BatchOptions& options, const BatchSummary& summary,
                  std::ostream& log, BatchSequence* b) {
  try {
    b->seq = ReadSequence(dir);
  } catch (const InputError& e) {
    log << "vikd_run: " << e.what() << "\n";
    b->error = e.what();
    return false;
  }
  b->name =
      UniqueName(b->seq.info.name.empty() ? fs::path(dir).filename().string() : b->seq.info.name,
                 dir, summary, log);
  b->out = fs::path(options.out_dir) / b->name;
  fs::create_directories(b->out);
  if (b->seq.HasGroundTruth()) {
    b->gt = ev::TrajectoryFromGroundTruth(b->seq.groundtruth, b->seq.dir + "/groundtruth.csv");
    ev::WriteTumTrajectory(b->gt, (b->out / "groundtruth.tum").string());
  }
  b->aligned.assign(options.presets.size(), "");
  return true;
}

// Runs preset `k` of `options` on `b` (its cell must exist in `summary`).
void RunTask(BatchSequence* b, size_t k, const BatchOptions& options,
             const std::map<std::string, EstimatorConfig>& configs, const RunProgress& progress,
             std::ostream& log, BatchSummary* summary) {
  const std::string& preset = options.presets[k];
  BatchCell* cell = &summary->cells.at(b->name).at(preset);
  b->aligned[k] = RunOne(b->seq, b->name, preset, configs.at(preset),
                         b->seq.HasGroundTruth() ? &b->gt : nullptr, b->out / preset,
                         options.rpe_delta_m, progress, log, cell);
}

// The plots of a sequence once all its presets ran.
void FinishSequence(const BatchSequence& b, const BatchOptions& options, std::ostream& log,
                    BatchSummary* summary) {
  std::vector<std::pair<std::string, std::string>> aligned;
  for (size_t k = 0; k < options.presets.size(); ++k) {
    if (!summary->cells.at(b.name).at(options.presets[k]).ok) summary->all_ok = false;
    if (!b.aligned[k].empty()) aligned.emplace_back(options.presets[k], b.aligned[k]);
  }
  if (options.plots && b.seq.HasGroundTruth() && !aligned.empty() && !options.python.empty()) {
    RunPlots(b.seq, b.name, b.out, aligned, options, log, &summary->plots[b.name]);
  }
}

// Serial: one sequence in memory at a time, with a progress line per run.
void RunSerially(const BatchOptions& options, const std::map<std::string, EstimatorConfig>& configs,
                 std::ostream& log, BatchSummary* summary) {
  RunProgress progress;
  progress.line = options.progress == ProgressMode::kOn;
  for (const auto& dir : options.sequences) {
    BatchSequence b;
    const bool readable = LoadSequence(dir, options, *summary, log, &b);
    AddSequence(dir, b, readable, options, summary);
    if (!readable) continue;
    for (size_t k = 0; k < options.presets.size(); ++k) {
      RunTask(&b, k, options, configs, progress, log, summary);
    }
    FinishSequence(b, options, log, summary);
  }
}

// The aggregate progress of parallel runs: runs done of all, and the sequence time processed
// (which weighs long sequences by their length in the ETA). Thread-safe.
class AggregateProgress {
 public:
  AggregateProgress(std::ostream* log, bool enabled, std::vector<double> task_seconds)
      : line_(log, "vikd_run:", Options(enabled)), task_s_(std::move(task_seconds)) {
    fraction_.assign(task_s_.size(), 0.0);
    for (double s : task_s_) total_s_ += s;
  }
  // Task `t` is `f` done.
  void Update(size_t t, double f) {
    std::lock_guard<std::mutex> lock(mutex_);
    done_s_ += (f - fraction_[t]) * task_s_[t];
    fraction_[t] = f;
    Draw();
  }
  // Task `t` ended: its log lines are printed in place of the line, which is then redrawn.
  void Finish(size_t t, const std::string& lines, std::ostream* log) {
    std::lock_guard<std::mutex> lock(mutex_);
    done_s_ += (1.0 - fraction_[t]) * task_s_[t];
    fraction_[t] = 1.0;
    ++runs_done_;
    line_.Clear();
    *log << lines << std::flush;
    if (runs_done_ < static_cast<int>(task_s_.size())) Draw();
  }
  void Clear() {
    std::lock_guard<std::mutex> lock(mutex_);
    line_.Clear();
  }

 private:
  static ProgressLine::Options Options(bool enabled) {
    ProgressLine::Options o;
    o.enabled = enabled;
    return o;
  }
  void Draw() {
    const double f =
        total_s_ > 0 ? done_s_ / total_s_ : static_cast<double>(runs_done_) / task_s_.size();
    line_.UpdateRuns(runs_done_, static_cast<int>(task_s_.size()), f, done_s_);
  }

  std::mutex mutex_;
  ProgressLine line_;
  std::vector<double> task_s_, fraction_;
  double total_s_ = 0, done_s_ = 0;
  int runs_done_ = 0;
};

// Parallel: all sequences read first, then sequences × presets on `jobs` threads, each run
// single-threaded and independent (the same outputs as a serial run); each run's log lines are
// printed together when it ends, under one aggregate progress line.
void RunInParallel(const BatchOptions& options,
                   const std::map<std::string, EstimatorConfig>& configs, std::ostream& log,
                   BatchSummary* summary) {
  std::vector<std::unique_ptr<BatchSequence>> seqs;
  for (const auto& dir : options.sequences) {
    auto b = std::make_unique<BatchSequence>();
    const bool readable = LoadSequence(dir, options, *summary, log, b.get());
    AddSequence(dir, *b, readable, options, summary);
    if (readable) seqs.push_back(std::move(b));
  }
  const size_t n_presets = options.presets.size();
  const size_t n_tasks = seqs.size() * n_presets;
  std::vector<double> task_s(n_tasks);
  for (size_t t = 0; t < n_tasks; ++t) task_s[t] = SequenceSeconds(seqs[t / n_presets]->seq);
  AggregateProgress aggregate(&log, options.progress == ProgressMode::kOn, std::move(task_s));
  std::atomic<size_t> next{0};
  std::mutex failure_mutex;
  std::exception_ptr failure;
  auto worker = [&]() {
    for (size_t t = next++; t < n_tasks; t = next++) {
      std::ostringstream buffer;
      RunProgress progress;
      progress.fraction = [&aggregate, t](double f) { aggregate.Update(t, f); };
      try {
        RunTask(seqs[t / n_presets].get(), t % n_presets, options, configs, progress, buffer,
                summary);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
      }
      aggregate.Finish(t, buffer.str(), &log);
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < std::min<int>(options.jobs, static_cast<int>(n_tasks)); ++j) {
    threads.emplace_back(worker);
  }
  for (std::thread& t : threads) t.join();
  aggregate.Clear();
  if (failure) std::rethrow_exception(failure);
  for (const auto& b : seqs) FinishSequence(*b, options, log, summary);
}

// summary.md: sequences × presets (APE, RPE, real-time factor), like the paper's tables.
std::string SummaryMarkdown(const BatchSummary& s, double rpe_delta_m) {
  std::ostringstream md;
  md << "| sequence |";
  for (const auto& p : s.presets) md << " " << p << " APE [m] |";
  for (const auto& p : s.presets) md << " " << p << " RPE " << Num(rpe_delta_m) << " m [m] |";
  for (const auto& p : s.presets) md << " " << p << " RTF |";
  md << "\n|---|";
  for (size_t i = 0; i < 3 * s.presets.size(); ++i) md << "---|";
  md << "\n";
  auto metric = [](const BatchCell& c, double v) {
    return c.has_metrics ? Num(v, 3, "n/a") : (c.ok ? "n/a" : "failed");
  };
  for (const auto& seq : s.sequences) {
    const auto& row = s.cells.at(seq);
    md << "| " << seq << " |";
    for (const auto& p : s.presets) md << " " << metric(row.at(p), row.at(p).ape.rmse) << " |";
    for (const auto& p : s.presets) md << " " << metric(row.at(p), row.at(p).rpe.rmse) << " |";
    for (const auto& p : s.presets) {
      md << " " << (row.at(p).ok ? Num(row.at(p).realtime_factor, 3) : "failed") << " |";
    }
    md << "\n";
  }
  return md.str();
}

Json SummaryJson(const BatchSummary& s, double rpe_delta_m) {
  Json results = Json::array();
  for (const auto& seq : s.sequences) {
    for (const auto& p : s.presets) {
      const BatchCell& c = s.cells.at(seq).at(p);
      Json row = {{"sequence", seq}, {"preset", p}, {"ok", c.ok}};
      if (c.has_metrics) {
        row["ape"] = ev::ToJson(c.ape);
        row["rpe"] = ev::ToJson(c.rpe);
      }
      if (!c.error.empty()) row["error"] = c.error;
      row["realtime_factor"] = StatNumber(c.realtime_factor);
      row["update_ms_median"] = StatNumber(c.update_median_ms);
      results.push_back(std::move(row));
    }
  }
  return {{"rpe_delta_m", StatNumber(rpe_delta_m)}, {"results", std::move(results)}};
}

}  // namespace

BatchSummary RunBatch(const BatchOptions& options, std::ostream& log) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("vikd_run options", 0, "", why);
  const std::map<std::string, EstimatorConfig> configs = MakeBatchConfigs(options);
  fs::create_directories(options.out_dir);
  BatchSummary summary;
  summary.presets = options.presets;
  if (options.jobs > 1) {
    RunInParallel(options, configs, log, &summary);
  } else {
    RunSerially(options, configs, log, &summary);
  }
  summary.markdown = SummaryMarkdown(summary, options.rpe_delta_m);
  WriteFile(fs::path(options.out_dir) / "summary.md", summary.markdown);
  WriteFile(fs::path(options.out_dir) / "summary.json",
            SummaryJson(summary, options.rpe_delta_m).dump(2) + "\n");
  ReportInfo info = CurrentReportInfo();
  for (const auto& [name, config] : configs) {
    if (config.use_displacement) info.model_path = config.model_path;
  }
  WriteFile(fs::path(options.out_dir) / "report.md", RenderReport(summary, options, info));
  return summary;
}

}  // namespace vikd
