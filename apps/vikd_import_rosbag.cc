// vikd_import_rosbag: turns a ROS 1 recording (one or several bags) into a vikd sequence
// directory (docs/formats.md "ROS bag import"), without a ROS installation.
//
//   vikd_import_rosbag --bag=run_0.bag,run_1.bag
//                      --config=data/config/rosbag_quadruped.yaml --out=/tmp/run
//
// Prints a per-stream summary (messages, rows, duplicates dropped, placeholders to fill in).
// Exit code 0 on success; 1 with the "file: what" message on bad input.
#include <gflags/gflags.h>

#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "app_flags.h"
#include "vikd/core/error.h"
#include "vikd/rosbag/importer.h"
#include "vikd/rosbag/topic_config.h"

DEFINE_string(bag, "", "ROS 1 bag(s) of one recording, comma-separated (required)");
DEFINE_string(config, "", "topic config YAML (required; docs/formats.md \"ROS bag import\")");
DEFINE_string(out, "", "output sequence directory (required)");
DEFINE_string(urdf, "", "use this URDF instead of the config's robot.urdf");
DEFINE_bool(overwrite, false, "write into an output directory that is not empty");
DEFINE_bool(verify, true, "read the result back with the sequence reader");
DEFINE_bool(progress, true, "show progress (percent of bag time, ETA) when stderr is a terminal");

namespace {

int Run() {
  if (FLAGS_bag.empty() || FLAGS_config.empty() || FLAGS_out.empty()) {
    std::fprintf(stderr, "vikd_import_rosbag: --bag, --config and --out are required\n");
    return 1;
  }
  vikd::TopicConfigLoadOptions load;
  load.urdf_override = FLAGS_urdf;
  const vikd::RosbagTopicConfig config = vikd::LoadRosbagTopicConfig(FLAGS_config, load);
  vikd::RosbagImportOptions options;
  options.overwrite = FLAGS_overwrite;
  options.verify = FLAGS_verify;
  vikd::TerminalProgress progress("vikd_import_rosbag:");
  if (FLAGS_progress) options.progress = progress.Callback();
  const vikd::RosbagImportReport report =
      vikd::ImportRosbag(vikd::app::SplitList(FLAGS_bag), config, FLAGS_out, options);
  progress.Finish();
  std::printf("%s", report.Text().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage(
      "imports ROS 1 bags into a vikd sequence directory\n"
      "  vikd_import_rosbag --bag=FILE[,FILE2...] --config=TOPICS.yaml --out=DIR");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  try {
    return Run();
  } catch (const vikd::InputError& e) {
    std::fprintf(stderr, "vikd_import_rosbag: invalid input: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vikd_import_rosbag: error: %s\n", e.what());
  }
  return 1;
}
