// vikd_soak: one long sequence through one preset, with resident memory sampled every minute
// of sequence time and the update-time distribution per ten minutes (docs/robustness.md
// "Soak"). A thin CLI over vikd::RunSoak (runner/soak.h); scripts/run_soak.sh makes the
// one-hour sequence and calls it.
//
//   vikd_soak --sequence=DIR --estimator=FG-IKD --out=DIR [--config=YAML] [--model=ONNX]
//             [--memory_sample_s=60] [--update_bucket_s=600] [--max_rss_growth=0.05]
//             [--max_p99_ratio=1.25]
//
// Writes OUT/soak.json and OUT/soak.md and prints soak.md. Exit status: 0 when memory and p99
// stayed within the bounds, 1 when either grew past them, 2 for bad flags or input.
#include <gflags/gflags.h>
#include <glog/logging.h>

#include <cstdlib>
#include <fstream>
#include <iostream>

#include "app_flags.h"
#include "vikd/core/error.h"
#include "vikd/io/sequence.h"
#include "vikd/runner/batch.h"
#include "vikd/runner/soak.h"

DEFINE_string(sequence, "", "Sequence directory");
DEFINE_string(estimator, "FG-IKD", "Preset (FG-IK, FG-IKD, EKF-IK, ...)");
DEFINE_string(out, "", "Output directory (soak.json, soak.md)");
DEFINE_string(config, "", "Optional estimator configuration YAML");
DEFINE_string(model, "", "ONNX model of the learned displacement (default: the shipped one)");
DEFINE_double(memory_sample_s, 60.0, "Sample resident memory every this much sequence time [s]");
DEFINE_double(update_bucket_s, 600.0, "Update-time quantiles per bucket of this length [s]");
DEFINE_double(max_rss_growth, 0.05, "Fail when RSS grows by more than this after 60 s");
DEFINE_double(max_p99_ratio, 1.25,
              "Fail when the last bucket's p99 exceeds the first's by this factor");

int main(int argc, char** argv) {
  vikd::app::UseEstimatorProcessSettings();  // as vikd_run: what a user runs
  gflags::SetUsageMessage(
      "one long sequence through one preset, memory and update times over time\n"
      "  vikd_soak --sequence=DIR --estimator=FG-IKD --out=DIR [--config=YAML] [--model=ONNX]");
  if (vikd::app::ParseFlags(&argc, &argv, __FILE__)) return 0;
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  if (FLAGS_sequence.empty() || FLAGS_out.empty()) {
    std::cerr << "vikd_soak: --sequence and --out are required\n";
    return 2;
  }
  vikd::SoakOptions options;
  options.memory_sample_s = FLAGS_memory_sample_s;
  options.update_bucket_s = FLAGS_update_bucket_s;
  options.max_rss_growth = FLAGS_max_rss_growth;
  options.max_p99_ratio = FLAGS_max_p99_ratio;
  vikd::BatchOptions batch;
  batch.presets = {FLAGS_estimator};
  batch.config_path = FLAGS_config;
  batch.model_path = FLAGS_model;
  try {
    const vikd::EstimatorConfig config = vikd::MakeBatchConfigs(batch).at(FLAGS_estimator);
    const vikd::Sequence sequence = vikd::ReadSequence(FLAGS_sequence);
    const vikd::SoakResult result = vikd::RunSoak(sequence, config, options);
    vikd::WriteSoakReport(result, options, FLAGS_out);
    std::ifstream md(FLAGS_out + "/soak.md");
    std::cout << md.rdbuf();
    return result.memory_flat && result.p99_flat ? 0 : 1;
  } catch (const vikd::InputError& e) {
    std::cerr << "vikd_soak: " << e.what() << "\n";
    return 2;
  }
}
