// ROS 1 bag import without a ROS installation (Debian's rosbag_storage and message packages):
// turns one recording, in one or several bags, into a vikd sequence directory
// (docs/formats.md "ROS bag import") that vikd_run reads as it is.
//
//   const RosbagTopicConfig config = LoadRosbagTopicConfig("data/config/rosbag_quadruped.yaml");
//   const RosbagImportReport report = ImportRosbag({"run_0.bag", "run_1.bag"}, config, "out/run");
//   std::cout << report.Text();
//
// Samples of all bags are merged by time; exact duplicates (same stamp, same content, e.g. the
// overlap of split bags) are dropped and counted, two different messages with the same stamp
// are an error. Every error is an InputError naming the bag and the topic.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/rosbag/topic_config.h"

namespace vikd {

struct RosbagImportOptions {
  /// Allow writing into a folder that is not empty (files of the same name are replaced).
  bool overwrite = false;
  /// Read the result back with ReadSequence, so that an importable bag is a valid sequence.
  bool verify = true;
  /// Called with the fraction [0, 1] of bag time processed (all bags together).
  std::function<void(double fraction)> progress;
  bool IsValid(std::string* why) const;
};

struct RosbagStreamReport {
  std::string stream;      // "imu", "joints", "contacts", "groundtruth", "cam0"
  std::string topics;      // comma-separated
  int64_t messages = 0;    // messages read from the bags
  int64_t samples = 0;     // rows written
  int64_t duplicates = 0;  // exact duplicates dropped
  int64_t dropped = 0;     // other drops (force contacts: stamps not shared by every foot)
  Timestamp t_first_ns = 0;
  Timestamp t_last_ns = 0;
};

struct RosbagImportReport {
  std::string out_dir;
  std::vector<RosbagStreamReport> streams;
  /// calibration.yaml fields written as placeholders (marked "FILL IN" in the file).
  std::vector<std::string> fill_in;
  std::vector<std::string> warnings;
  /// A readable summary (streams, duplicates, placeholders, warnings).
  std::string Text() const;
};

/// Imports `bags` into `out_dir` (created). Throws InputError for a bag that does not open, a
/// topic that is missing, has another message type or is empty (naming topic and bag), bad
/// message contents, and, with `verify`, a result that ReadSequence rejects.
RosbagImportReport ImportRosbag(const std::vector<std::string>& bags,
                                const RosbagTopicConfig& config, const std::string& out_dir,
                                const RosbagImportOptions& options = {});

/// A one-line progress display on stderr (percent of bag time, ETA), drawn only when stderr is a
/// terminal, at most every 0.2 s. Pass Callback() as RosbagImportOptions::progress.
class TerminalProgress {
 public:
  explicit TerminalProgress(std::string label = "import");
  ~TerminalProgress();  // ends the line
  TerminalProgress(const TerminalProgress&) = delete;
  TerminalProgress& operator=(const TerminalProgress&) = delete;

  bool enabled() const { return enabled_; }
  void Update(double fraction);
  void Finish();
  std::function<void(double)> Callback();

 private:
  std::string label_;
  bool enabled_ = false;
  bool drawn_ = false;
  double start_s_ = 0.0;
  double last_draw_s_ = -1.0;
};

}  // namespace vikd
