// The batch runner behind vikd_run: presets × sequences, with every output file of a run
// (docs/formats.md "Run outputs"): trajectories, metrics.json, rpe.csv, states.csv,
// displacements.csv, plots, and the summary tables summary.md / summary.json.
#pragma once

#include <iosfwd>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/estimator_runner.h"
#include "vikd/runner/progress.h"

namespace vikd {

struct BatchOptions {
  std::vector<std::string> sequences;  // sequence directories
  std::vector<std::string> presets;    // KnownPresets() names
  std::string out_dir;
  std::string config_path;  // optional estimator configuration YAML
  std::string model_path;   // empty: the shipped model (FindResource)
  std::string init;         // "", "stationary" or "groundtruth"
  double rpe_delta_m = 5.0;
  bool plots = true;
  std::string python;  // interpreter with matplotlib; empty: no plots
  /// Runs (sequence × preset) in parallel on this many threads; each run is single-threaded and
  /// gives the same outputs as in a serial run. With jobs > 1 all sequences are read first.
  int jobs = 1;
  /// Progress on `log` while runs go: serial, one line per run; with jobs > 1, one aggregate
  /// line (runs done, ETA). Drawn only for kOn: an std::ostream cannot say whether it is a
  /// terminal, so the program resolves kAuto (ResolveProgressMode) and RunBatch treats kAuto as
  /// kOff.
  ProgressMode progress = ProgressMode::kAuto;
  /// The command that started the batch, for report.md (empty: not recorded).
  std::string command_line;
  bool IsValid(std::string* why) const;
};

/// One cell of the summary table.
struct BatchCell {
  bool ok = false;
  bool has_metrics = false;
  std::string error;
  evaluation::ErrorStatistics ape, rpe;
  double realtime_factor = 0;
  double update_median_ms = 0;
  /// The run's metrics.json (null for a run that failed before it wrote one), for report.md.
  evaluation::Json metrics;
};

struct BatchSummary {
  std::vector<std::string> sequences;      // names, in run order (unreadable ones left out)
  std::vector<std::string> sequence_dirs;  // the directory of each of `sequences`
  /// Sequences that could not be read: directory and error.
  std::vector<std::pair<std::string, std::string>> unreadable;
  /// [sequence]: the plot files written under OUT/<sequence>/ (empty without plots).
  std::map<std::string, std::vector<std::string>> plots;
  std::vector<std::string> presets;
  std::map<std::string, std::map<std::string, BatchCell>> cells;  // [sequence][preset]
  bool all_ok = true;  // every sequence read and every preset ran
  std::string markdown;
};

/// The configuration of each preset: MakePreset, then the YAML file, the --init override and
/// the model path. Throws InputError (unknown preset, bad config file, missing model).
std::map<std::string, EstimatorConfig> MakeBatchConfigs(const BatchOptions& options);

/// metrics.json of one run (docs/formats.md "metrics.json"). `evaluation` may be null (no
/// ground truth); `evaluation_error` is set when evaluating failed.
evaluation::Json MetricsJson(const std::string& sequence, const std::string& preset,
                             const RunResult& result,
                             const evaluation::EvaluationResult* evaluation, double rpe_delta_m,
                             const std::string& evaluation_error);

/// Runs every preset on every sequence, writing OUT/<sequence>/<preset>/... and
/// OUT/summary.{md,json} and OUT/report.md (runner/report.h). Progress and per-run errors go to
/// `log`; a run that fails is a "failed" cell, never a crash. Throws InputError for invalid options
/// or configs.
BatchSummary RunBatch(const BatchOptions& options, std::ostream& log);

}  // namespace vikd
