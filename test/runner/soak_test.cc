// The soak harness (runner/soak.h): update-time buckets, memory sampling at the requested
// sequence-time interval, the verdicts, the report files, and its input checks.
#include "vikd/runner/soak.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/presets.h"

namespace vikd {
namespace {

constexpr Timestamp kSecond = 1000000000;

TEST(Soak, BucketsUpdateTimesBySequenceTime) {
  // Updates every 0.5 s for 25 s, bucket 10 s: 20 + 20 + 10 updates; the third bucket's times
  // are 1..10 ms, so its nearest-rank median (index round(4.5) = 5) is 6 and its max 10.
  std::vector<Timestamp> t;
  std::vector<double> ms;
  for (int i = 0; i < 50; ++i) {
    t.push_back(7 * kSecond + i * kSecond / 2);
    ms.push_back(i < 40 ? 1.0 : static_cast<double>(i - 39));
  }
  const std::vector<SoakUpdateBucket> b = BucketUpdateTimes(t, ms, 10.0);
  ASSERT_EQ(b.size(), 3u);
  EXPECT_EQ(b[0].updates, 20);
  EXPECT_EQ(b[1].updates, 20);
  EXPECT_EQ(b[2].updates, 10);
  EXPECT_DOUBLE_EQ(b[0].start_s, 0.0);
  EXPECT_DOUBLE_EQ(b[2].start_s, 20.0);
  EXPECT_DOUBLE_EQ(b[2].end_s, 30.0);
  EXPECT_DOUBLE_EQ(b[0].median_ms, 1.0);
  EXPECT_DOUBLE_EQ(b[2].median_ms, 6.0);
  EXPECT_DOUBLE_EQ(b[2].max_ms, 10.0);
  EXPECT_TRUE(BucketUpdateTimes({}, {}, 10.0).empty());
}

TEST(Soak, OptionsAreChecked) {
  SoakOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.memory_sample_s = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("memory_sample_s"), std::string::npos);
  o = SoakOptions{};
  o.max_p99_ratio = 0.9;
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(Soak, SamplesMemoryJudgesAndWritesReport) {
  const Sequence seq = ReadSequence(testing::SourcePath("data/sequences/slippery_30s"));
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IK", &c, &why)) << why;
  SoakOptions o;
  o.memory_sample_s = 5.0;
  o.update_bucket_s = 10.0;
  o.reference_s = 10.0;
  const SoakResult r = RunSoak(seq, c, o);
  // One sample at the start, then one at the first progress tick (1 % = 0.3 s of this
  // sequence) at or after each multiple of 5 s.
  ASSERT_GE(r.memory.size(), 6u);
  EXPECT_DOUBLE_EQ(r.memory.front().sequence_s, 0.0);
  for (size_t i = 1; i < r.memory.size(); ++i) {
    EXPECT_GE(r.memory[i].sequence_s, 5.0 * static_cast<double>(i) - 1e-6) << i;
    EXPECT_LT(r.memory[i].sequence_s, 5.0 * static_cast<double>(i) + 0.31) << i;
    EXPECT_GT(r.memory[i].rss_bytes, 0);
  }
  const EstimatorStatistics& st = r.run.statistics;
  ASSERT_EQ(st.update_t_ns.size(), st.update_ms.size());
  for (size_t i = 1; i < st.update_t_ns.size(); ++i) {
    ASSERT_GT(st.update_t_ns[i], st.update_t_ns[i - 1]) << i;
  }
  // Updates at 20 Hz after the start: every bucket is full except the first and the last.
  ASSERT_GE(r.buckets.size(), 3u);
  EXPECT_NEAR(static_cast<double>(r.buckets[1].updates), 200.0, 2.0);
  EXPECT_GT(r.buckets[1].p99_ms, 0.0);
  EXPECT_GE(r.buckets[1].p99_ms, r.buckets[1].median_ms);
  EXPECT_GT(r.outputs_bytes, 0.0);
  EXPECT_GT(r.rss_reference_bytes, 0.0);
  EXPECT_EQ(r.memory_flat, r.rss_growth <= o.max_rss_growth);
  EXPECT_EQ(r.p99_flat, r.p99_ratio <= o.max_p99_ratio);
  EXPECT_GE(r.p99_ratio, 0.0);

  const std::string dir = testing::TempDir("soak_report");
  WriteSoakReport(r, o, dir);
  std::ifstream f(dir + "/soak.json");
  const evaluation::Json j = evaluation::Json::parse(f);
  EXPECT_EQ(j["memory"].size(), r.memory.size());
  EXPECT_EQ(j["update_buckets"].size(), r.buckets.size());
  EXPECT_EQ(j["memory_flat"].get<bool>(), r.memory_flat);
  EXPECT_TRUE(std::filesystem::exists(dir + "/soak.md"));
}

TEST(Soak, RejectsASequenceShorterThanTwoBuckets) {
  const Sequence seq = ReadSequence(testing::SourcePath("data/sequences/slippery_30s"));
  EstimatorConfig c;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-IK", &c, &why)) << why;
  SoakOptions o;  // 600 s buckets
  EXPECT_THROW(RunSoak(seq, c, o), InputError);
  o.update_bucket_s = -1.0;
  EXPECT_THROW(RunSoak(seq, c, o), InputError);
}

}  // namespace
}  // namespace vikd
