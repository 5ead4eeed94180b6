// The batch runner behind vikd_run: output files, metrics.json through the JSON library, failed
// runs as marked rows, configuration errors before any run.
#include "vikd/runner/batch.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/runner/presets.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;
using evaluation::Json;
using ::testing::HasSubstr;

Json ReadJson(const fs::path& path) {
  std::ifstream f(path);
  EXPECT_TRUE(f.good()) << path;
  return Json::parse(f);
}

TEST(MetricsJson, StatisticsNestByGroupAndKeepIntegers) {
  RunResult r;
  r.duration_s = 30.0;
  r.processing_s = 1.2345678;
  r.statistics.update_ms = {1.0, 2.0, 3.0};
  r.statistics.Add("timing/gn_layout_s", 0.083831412345);
  r.statistics.Add("nodes", 590);
  r.statistics.Add("plugins/displacement.gated", 2);
  r.statistics.events.push_back("a \"quoted\" event");
  const Json j = Json::parse(MetricsJson("seq", "FG-IK", r, nullptr, 5.0, "").dump());
  EXPECT_EQ(j["sequence"], "seq");
  EXPECT_EQ(j["timing"]["gn_layout_s"].get<double>(), 0.0838314);  // 6 significant digits
  EXPECT_TRUE(j["nodes"].is_number_integer());
  EXPECT_EQ(j["nodes"], 590);
  EXPECT_EQ(j["plugins"]["displacement.gated"], 2);
  EXPECT_EQ(j["update_ms"]["median"], 2);
  EXPECT_EQ(j["update_ms"]["n"], 3);
  EXPECT_EQ(j["events"][0], "a \"quoted\" event");
  EXPECT_FALSE(j.contains("ape"));
  const Json e = MetricsJson("seq", "FG-IK", r, nullptr, 5.0, "too short");
  EXPECT_EQ(e["evaluation_error"], "too short");
}

TEST(RunBatch, ShippedSampleWritesEveryOutputAndAFailedRowForABadSequence) {
  const fs::path out = testing::TempDir("runner_batch");
  BatchOptions o;
  o.sequences = {testing::SourcePath("data/sequences/slippery_30s"), (out / "missing").string()};
  o.presets = {"FG-IK"};
  o.out_dir = (out / "run").string();
  o.plots = false;
  std::ostringstream log;
  const BatchSummary s = RunBatch(o, log);
  EXPECT_FALSE(s.all_ok);  // the missing sequence
  EXPECT_THAT(log.str(), HasSubstr("missing"));
  ASSERT_EQ(s.sequences.size(), 1u);
  const fs::path run = out / "run" / s.sequences[0] / "FG-IK";
  for (const char* f : {"trajectory.tum", "trajectory_online.tum", "trajectory_imu_rate.tum",
                        "trajectory_aligned.tum", "rpe.csv", "states.csv", "metrics.json"}) {
    EXPECT_TRUE(fs::exists(run / f)) << f;
  }
  const Json m = ReadJson(run / "metrics.json");
  EXPECT_EQ(m["preset"], "FG-IK");
  EXPECT_GT(m["ape"]["n"].get<int>(), 100);
  EXPECT_LT(m["ape"]["rmse"].get<double>(), 0.1);
  EXPECT_GT(m["nodes"].get<int>(), 500);
  EXPECT_EQ(m["reinitializations"], 0);
  EXPECT_TRUE(m["timing"].contains("gn_iterations"));
  const Json summary = ReadJson(out / "run" / "summary.json");
  ASSERT_EQ(summary["results"].size(), 1u);
  EXPECT_EQ(summary["results"][0]["ok"], true);
  EXPECT_EQ(summary["results"][0]["ape"]["rmse"], m["ape"]["rmse"]);
  EXPECT_THAT(s.markdown, HasSubstr("| " + s.sequences[0] + " |"));
}

TEST(RunBatch, FilterAndSmootherPresetsRunSideBySide) {
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("EKF-IK", &c, &why)) << why;
  EXPECT_EQ(c.family, EstimatorConfig::Family::kFilter);
  ASSERT_TRUE(MakePreset("EKF-IKD", &c, &why)) << why;
  EXPECT_TRUE(c.use_displacement && c.smoother.use_leg_odometry);
  ASSERT_TRUE(MakePreset("EKF-ID", &c, &why)) << why;
  EXPECT_TRUE(c.use_displacement && !c.smoother.use_leg_odometry);
  ASSERT_TRUE(MakePreset("FG-VIK", &c, &why)) << why;
  EXPECT_TRUE(c.use_vision && !c.use_displacement && c.smoother.use_leg_odometry);
  ASSERT_TRUE(MakePreset("FG-VIKD", &c, &why)) << why;
  EXPECT_TRUE(c.use_vision && c.use_displacement);
  const fs::path out = testing::TempDir("runner_batch_ekf");
  BatchOptions o;
  o.sequences = {testing::SourcePath("data/sequences/slippery_30s")};
  o.presets = {"FG-IK", "EKF-IK", "EKF-IKD", "EKF-ID"};
  o.out_dir = out.string();
  o.plots = false;
  std::ostringstream log;
  const BatchSummary s = RunBatch(o, log);
  ASSERT_TRUE(s.all_ok) << log.str();
  const Json m = ReadJson(out / s.sequences[0] / "EKF-IK" / "metrics.json");
  EXPECT_LT(m["ape"]["rmse"].get<double>(), 0.05);
  EXPECT_GT(m["leg_updates"].get<int>(), 10000);
  EXPECT_TRUE(m["leg_updates_rejected"].is_number_integer());
  EXPECT_GT(m["consistency"]["samples"].get<int>(), 500);
  EXPECT_THAT(s.markdown, HasSubstr("EKF-IK APE"));
  // The learned-displacement filters write their measurements like FG-IKD does.
  for (const char* preset : {"EKF-IKD", "EKF-ID"}) {
    const Json d = ReadJson(out / s.sequences[0] / preset / "metrics.json");
    EXPECT_GT(d["updaters"]["displacement.updates"].get<int>(), 400) << preset;
    EXPECT_EQ(d["max_clones"], 21) << preset;
    EXPECT_TRUE(fs::exists(out / s.sequences[0] / preset / "displacements.csv")) << preset;
  }
  EXPECT_EQ(ReadJson(out / s.sequences[0] / "EKF-ID" / "metrics.json")["leg_updates"], 0);
}

std::string ReadText(const fs::path& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(RunBatch, ParallelRunsGiveTheSerialOutputs) {
  const fs::path out = testing::TempDir("runner_batch_jobs");
  BatchOptions o;
  o.sequences = {testing::SourcePath("data/sequences/slippery_30s"), (out / "missing").string()};
  o.presets = {"FG-IK", "EKF-IK", "FG-IKD"};
  o.plots = false;
  std::ostringstream log1, log3;
  o.out_dir = (out / "serial").string();
  const BatchSummary serial = RunBatch(o, log1);
  o.out_dir = (out / "parallel").string();
  o.jobs = 3;
  const BatchSummary parallel = RunBatch(o, log3);
  EXPECT_FALSE(parallel.all_ok);  // the missing sequence, as in the serial run
  ASSERT_EQ(parallel.sequences, serial.sequences);
  for (const auto& preset : o.presets) {
    const fs::path a = out / "serial" / serial.sequences[0] / preset;
    const fs::path b = out / "parallel" / serial.sequences[0] / preset;
    for (const char* f : {"trajectory.tum", "trajectory_imu_rate.tum", "states.csv", "rpe.csv"}) {
      const std::string text = ReadText(a / f);
      EXPECT_FALSE(text.empty()) << preset << " " << f;
      EXPECT_EQ(text, ReadText(b / f)) << preset << " " << f;
    }
    EXPECT_TRUE(parallel.cells.at(serial.sequences[0]).at(preset).ok);
  }
  EXPECT_THAT(log3.str(), HasSubstr("EKF-IK: APE rmse"));
}

// Two sequences with one name (the same folder twice here) get a row and a folder each, in
// serial and in parallel runs, instead of writing over each other.
TEST(RunBatch, SequencesWithOneNameKeepTheirOwnResults) {
  const fs::path out = testing::TempDir("runner_batch_names");
  BatchOptions o;
  const std::string dir = testing::SourcePath("data/sequences/slippery_30s");
  o.sequences = {dir, dir};
  o.presets = {"FG-IK"};
  o.plots = false;
  for (int jobs : {1, 2}) {
    o.jobs = jobs;
    o.out_dir = (out / std::to_string(jobs)).string();
    std::ostringstream log;
    const BatchSummary s = RunBatch(o, log);
    EXPECT_TRUE(s.all_ok) << log.str();
    ASSERT_EQ(s.sequences.size(), 2u);
    EXPECT_EQ(s.sequences[1], s.sequences[0] + "_2");
    for (const auto& name : s.sequences) {
      EXPECT_FALSE(ReadText(out / std::to_string(jobs) / name / "FG-IK" / "trajectory.tum").empty())
          << name;
      EXPECT_TRUE(s.cells.at(name).at("FG-IK").ok) << name;
    }
    EXPECT_THAT(log.str(), HasSubstr("of an earlier sequence"));
  }
}

TEST(RunBatch, ConfigurationErrorsThrowBeforeAnyRun) {
  const fs::path out = testing::TempDir("runner_batch_errors");
  BatchOptions o;
  o.sequences = {testing::SourcePath("data/sequences/slippery_30s")};
  o.presets = {"FG-XYZ"};
  o.out_dir = (out / "run").string();
  std::ostringstream log;
  EXPECT_THROW(RunBatch(o, log), InputError);
  EXPECT_FALSE(fs::exists(out / "run"));
  o.presets = {"FG-IKD"};
  o.model_path = (out / "no_such_model.onnx").string();
  EXPECT_THAT([&] { RunBatch(o, log); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("needs the displacement model")));
  o.model_path.clear();
  o.init = "sideways";
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("--init"));
}

}  // namespace
}  // namespace vikd
