// report.md (runner/report.h): written by RunBatch beside the summary, with what was run, the
// summary table, the key metrics per run and every failure's error text; and the progress
// display of RunBatch (nothing but the log lines when off, one line per run or one aggregate
// line when on).
#include "vikd/runner/report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test_paths.h"
#include "vikd/runner/batch.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using evaluation::Json;
using ::testing::ContainsRegex;
using ::testing::HasSubstr;
using ::testing::Not;

std::string ReadText(const fs::path& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Replaces the one occurrence of `from` in the file at `path`.
void ReplaceInFile(const fs::path& path, const std::string& from, const std::string& to) {
  std::string text = ReadText(path);
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << path << ": " << from;
  text.replace(at, from.size(), to);
  std::ofstream(path) << text;
}

// The shipped sample without its ground truth and under another name: a ground-truth
// initialization fails on it.
std::string SampleWithoutGroundTruth(const fs::path& dir) {
  fs::copy(testing::SourcePath("data/sequences/slippery_30s"), dir, fs::copy_options::recursive);
  fs::remove(dir / "groundtruth.csv");
  ReplaceInFile(dir / "sequence.yaml", "name: \"slippery_30s_seed1\"", "name: \"no_truth\"");
  // The URDF path is relative to the calibration file, and the copy lives elsewhere.
  ReplaceInFile(dir / "calibration.yaml", "\"../../robots/anymal_c_class.urdf\"",
                "\"" + testing::SourcePath("data/robots/anymal_c_class.urdf") + "\"");
  return dir.string();
}

TEST(Report, RunBatchWritesTheReportWithTableMetricsAndFailures) {
  const fs::path out = testing::TempDir("runner_report");
  BatchOptions o;
  o.sequences = {testing::SourcePath("data/sequences/slippery_30s"),
                 SampleWithoutGroundTruth(out / "no_truth"), (out / "missing").string()};
  o.presets = {"FG-IK", "EKF-IK"};
  o.out_dir = (out / "run").string();
  o.plots = false;
  o.init = "groundtruth";
  o.progress = ProgressMode::kOff;
  o.command_line = "vikd_run --estimators=FG-IK,EKF-IK";
  std::ostringstream log;
  const BatchSummary s = RunBatch(o, log);
  EXPECT_FALSE(s.all_ok);
  ASSERT_EQ(s.sequences.size(), 2u);
  ASSERT_TRUE(fs::exists(out / "run" / "report.md"));
  const std::string report = ReadText(out / "run" / "report.md");
  EXPECT_THAT(report, HasSubstr("vikd_run --estimators=FG-IK,EKF-IK"));
  EXPECT_THAT(report, HasSubstr("- presets: FG-IK, EKF-IK"));
  EXPECT_THAT(report, HasSubstr("- vikd: "));
  EXPECT_THAT(report, HasSubstr("- model: none"));
  // The summary table (summary.md) with the sample's row.
  EXPECT_THAT(report, HasSubstr(s.markdown));
  EXPECT_THAT(report, HasSubstr("| slippery_30s_seed1 |"));
  // Key metrics per preset, the filter's NEES, links to metrics.json; no plots, so no images.
  for (const char* name : {"APE rmse [m]", "RPE rmse [m]", "RTF", "update median [ms]",
                           "update p99 [ms]", "NEES position (3)", "NEES yaw (1)"}) {
    EXPECT_THAT(report, HasSubstr(name)) << name;
  }
  EXPECT_THAT(report, HasSubstr("[metrics.json](slippery_30s_seed1/FG-IK/metrics.json)"));
  EXPECT_THAT(report, HasSubstr("[metrics.json](slippery_30s_seed1/EKF-IK/metrics.json)"));
  EXPECT_THAT(report, Not(HasSubstr("![")));
  // Failures with their error text: the run that needs ground truth, the unreadable sequence.
  const BatchCell& failed = s.cells.at("no_truth").at("FG-IK");
  ASSERT_FALSE(failed.ok);
  ASSERT_FALSE(failed.error.empty());
  EXPECT_THAT(report, HasSubstr("## Failures"));
  EXPECT_THAT(report, HasSubstr("- no_truth / FG-IK: " + failed.error));
  ASSERT_EQ(s.unreadable.size(), 1u);
  EXPECT_THAT(report, HasSubstr("`" + (out / "missing").string() +
                                "` could not be read: " + s.unreadable[0].second));
  // Progress off: the log has its lines and nothing redrawn.
  EXPECT_THAT(log.str(), Not(HasSubstr("\r")));
  EXPECT_THAT(log.str(), Not(HasSubstr("ETA")));
  std::istringstream lines(log.str());
  for (std::string line; std::getline(lines, line);) {
    EXPECT_TRUE(line.rfind("[", 0) == 0 || line.rfind("vikd_run: ", 0) == 0) << line;
  }
}

TEST(Report, PlotsCountersAndEventsOfASyntheticSummary) {
  BatchOptions o;
  o.presets = {"EKF-IKD", "FG-IKD"};
  o.plots = true;
  BatchSummary s;
  s.presets = o.presets;
  s.sequences = {"seq a"};
  s.sequence_dirs = {"/data/seq a"};
  s.plots["seq a"] = {"xyz_vs_time.png", "trajectory_xy.png"};
  BatchCell& ekf = s.cells["seq a"]["EKF-IKD"];
  ekf.ok = true;
  ekf.has_metrics = true;
  ekf.ape.rmse = 0.123456;
  ekf.rpe.rmse = 0.05;
  ekf.realtime_factor = 812.25;
  ekf.metrics = Json::parse(R"({"update_ms": {"median": 0.0051, "p99": 0.0081},
      "consistency": {"samples": 10, "nees_position_mean": 2.81, "nees_yaw_mean": 0.9},
      "updaters": {"displacement.updates": 412, "displacement.rejected": 3},
      "plugins": {}, "events": ["reset at 12.0 s"]})");
  BatchCell& fg = s.cells["seq a"]["FG-IKD"];
  fg.error = "model has the wrong input shape";
  ReportInfo info;
  info.date = "2024-01-02 03:04:05 UTC";
  info.version = "9.9.9";
  info.git_commit = "abc123";
  info.model_path = "/m/displacement.onnx";
  const std::string r = RenderReport(s, o, info);
  EXPECT_THAT(r, HasSubstr("- date: 2024-01-02 03:04:05 UTC"));
  EXPECT_THAT(r, HasSubstr("- vikd: 9.9.9 (commit abc123)"));
  EXPECT_THAT(r, HasSubstr("- model: `/m/displacement.onnx`"));
  EXPECT_THAT(r, HasSubstr("- result: 1 of 2 runs failed"));
  EXPECT_THAT(r, HasSubstr("![xyz_vs_time.png](<seq a/xyz_vs_time.png>)"));
  EXPECT_THAT(r, HasSubstr("![trajectory_xy.png](<seq a/trajectory_xy.png>)"));
  EXPECT_THAT(r, Not(HasSubstr("rpe_vs_distance.png")));
  EXPECT_THAT(r, HasSubstr("| EKF-IKD | 0.1235 | 0.05 | 812 | 0.0051 | 0.0081 | 2.81 | 0.9 | "
                           "[metrics.json](<seq a/EKF-IKD/metrics.json>) |"));
  EXPECT_THAT(r, HasSubstr("| FG-IKD | failed (see Failures) |"));
  EXPECT_THAT(r, HasSubstr("- EKF-IKD updaters: `displacement.updates` 412, "
                           "`displacement.rejected` 3"));
  EXPECT_THAT(r, HasSubstr("- EKF-IKD events: reset at 12.0 s"));
  EXPECT_THAT(r, HasSubstr("- seq a / FG-IKD: model has the wrong input shape"));
}

TEST(RunBatchProgress, OneLinePerRunWhenOnAndSerial) {
  const fs::path out = testing::TempDir("runner_progress_serial");
  BatchOptions o;
  o.sequences = {testing::SourcePath("data/sequences/slippery_30s")};
  o.presets = {"EKF-IK"};
  o.out_dir = out.string();
  o.plots = false;
  o.progress = ProgressMode::kOn;
  std::ostringstream log;
  ASSERT_TRUE(RunBatch(o, log).all_ok) << log.str();
  EXPECT_THAT(log.str(), HasSubstr("\r[slippery_30s_seed1] EKF-IK:"));
  EXPECT_THAT(log.str(), HasSubstr("x real time  ETA "));
  // The line is erased before the run's result is logged.
  EXPECT_THAT(log.str(), HasSubstr("\r[slippery_30s_seed1] EKF-IK: APE rmse"));
}

TEST(RunBatchProgress, OneAggregateLineWithJobs) {
  const fs::path out = testing::TempDir("runner_progress_jobs");
  BatchOptions o;
  o.sequences = {testing::SourcePath("data/sequences/slippery_30s")};
  o.presets = {"EKF-IK", "FG-IK"};
  o.out_dir = out.string();
  o.plots = false;
  o.jobs = 2;
  o.progress = ProgressMode::kOn;
  std::ostringstream log;
  ASSERT_TRUE(RunBatch(o, log).all_ok) << log.str();
  EXPECT_THAT(log.str(), HasSubstr("\rvikd_run: [0/2 runs]"));
  EXPECT_THAT(log.str(), HasSubstr("\rvikd_run: [1/2 runs]"));
  // No per-run progress lines, only the aggregate one.
  EXPECT_THAT(log.str(), Not(ContainsRegex("\\] (EKF|FG)-IK: +[0-9]+ %")));
  EXPECT_THAT(log.str(), HasSubstr("EKF-IK: APE rmse"));
  EXPECT_THAT(log.str(), HasSubstr("FG-IK: APE rmse"));
}

}  // namespace
}  // namespace vikd
