// vikd_run: runs estimator presets over logged sequences and writes trajectories, metrics,
// plots and a sequences × presets summary table (docs/formats.md "Run outputs"). A thin CLI
// over vikd::RunBatch (runner/batch.h).
//
//   vikd_run --sequence=DIR[,DIR...] --estimators=FG-IK,FG-IKD --out=DIR [--config=YAML]
//            [--model=ONNX] [--plots=true] [--rpe_delta_m=5] [--init=stationary|groundtruth]
//            [--jobs=N] [--progress=auto|on|off]
//
// Writes OUT/report.md (what was run, the summary, plots and key metrics per sequence) beside
// OUT/summary.{md,json}.
//
// Exit status: 0 when every run succeeded, 1 when a sequence or run failed (the summary marks
// it), 2 for bad flags or configuration.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "app_flags.h"
#include "vikd/core/error.h"
#include "vikd/runner/batch.h"
#include "vikd/runner/progress.h"

DEFINE_string(sequence, "", "Sequence directory, or a comma-separated list");
DEFINE_string(estimators, "FG-IK", "Comma-separated presets (FG-IK, FG-IKD, ...)");
DEFINE_string(out, "", "Output directory");
DEFINE_string(config, "", "Optional estimator configuration YAML (see docs/estimation.md)");
DEFINE_string(model, "", "ONNX model of the learned displacement (default: the shipped one)");
DEFINE_bool(plots, true, "Write PNG plots (needs Debian's python3-matplotlib)");
DEFINE_double(rpe_delta_m, 5.0, "RPE distance [m]");
DEFINE_string(init, "", "Override initialization: stationary | groundtruth");
DEFINE_string(python, VIKD_PYTHON, "Python interpreter with matplotlib for the plots");
DEFINE_int32(jobs, 1, "Runs (sequence x preset) in parallel on this many threads");
DEFINE_string(progress, "auto",
              "Progress on stderr (percent of sequence time, real-time factor, ETA; one "
              "aggregate line with --jobs > 1): auto (only when stderr is a terminal) | on | off");

int main(int argc, char** argv) {
  vikd::app::UseEstimatorProcessSettings();
  gflags::SetUsageMessage(
      "runs estimator presets over sequences; writes OUT/report.md, summary.{md,json} and per "
      "run files\n"
      "  vikd_run --sequence=DIR[,DIR...] --estimators=FG-IK,FG-IKD --out=DIR [--config=YAML] "
      "[--model=ONNX] [--jobs=N] [--progress=auto|on|off]");
  const std::string command_line = vikd::app::CommandLine(argc, argv);
  if (vikd::app::ParseFlags(&argc, &argv, __FILE__)) return 0;
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;

  vikd::BatchOptions options;
  options.sequences = vikd::app::SplitList(FLAGS_sequence);
  options.presets = vikd::app::SplitList(FLAGS_estimators);
  options.out_dir = FLAGS_out;
  options.config_path = FLAGS_config;
  options.model_path = FLAGS_model;
  options.init = FLAGS_init;
  options.rpe_delta_m = FLAGS_rpe_delta_m;
  options.plots = FLAGS_plots;
  options.python = FLAGS_python;
  options.jobs = FLAGS_jobs;
  options.command_line = command_line;
  if (!vikd::ParseProgressMode(FLAGS_progress, &options.progress)) {
    std::cerr << "vikd_run: --progress must be auto, on or off, got '" << FLAGS_progress << "'\n";
    return 2;
  }
  options.progress = vikd::ResolveProgressMode(options.progress, fileno(stderr));
  std::string why;
  if (!options.IsValid(&why)) {
    std::cerr << "vikd_run: " << why << "\n";
    return 2;
  }
  vikd::BatchSummary summary;
  try {
    summary = vikd::RunBatch(options, std::cerr);  // configuration errors throw before any run
  } catch (const vikd::InputError& e) {
    std::cerr << "vikd_run: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {  // e.g. the output folder cannot be created
    std::cerr << "vikd_run: " << e.what() << "\n";
    return 1;
  }
  std::cout << summary.markdown;
  return summary.all_ok ? 0 : 1;
}
