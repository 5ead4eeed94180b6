// Determinism: the same input gives bit-identical outputs across runs, for every implemented
// preset (trajectories at node and IMU rate, and every learned-displacement record).
#include <gtest/gtest.h>

#include <cstring>

#include "test_paths.h"
#include "vikd/io/sequence.h"
#include "vikd/runner/presets.h"

namespace vikd {
namespace {

bool SamePoses(const std::vector<PoseSample>& a, const std::vector<PoseSample>& b) {
  if (a.size() != b.size()) return false;
  for (size_t k = 0; k < a.size(); ++k) {
    if (a[k].t_ns != b[k].t_ns || std::memcmp(a[k].p.data(), b[k].p.data(), 24) != 0 ||
        std::memcmp(a[k].q.coeffs().data(), b[k].q.coeffs().data(), 32) != 0) {
      return false;
    }
  }
  return true;
}

bool SameRecords(const std::vector<DisplacementRecord>& a,
                 const std::vector<DisplacementRecord>& b) {
  if (a.size() != b.size()) return false;
  for (size_t k = 0; k < a.size(); ++k) {
    if (a[k].t_end_ns != b[k].t_end_ns || a[k].d != b[k].d || a[k].sigma != b[k].sigma ||
        a[k].predicted != b[k].predicted || a[k].accepted != b[k].accepted) {
      return false;
    }
  }
  return true;
}

TEST(Determinism, EveryPresetGivesBitIdenticalOutputsTwice) {
  const Sequence seq = ReadSequence(testing::SourcePath("data/sequences/slippery_30s"));
  int ran = 0;
  for (const std::string& preset : KnownPresets()) {
    EstimatorConfig c;
    std::string why;
    ASSERT_TRUE(MakePreset(preset, &c, &why)) << why;
    c.model_path = testing::SourcePath("data/models/displacement.onnx");
    const RunResult a = RunEstimator(seq, c);
    const RunResult b = RunEstimator(seq, c);
    EXPECT_GT(a.final_G.size(), 500u) << preset;
    EXPECT_TRUE(SamePoses(a.final_G, b.final_G)) << preset;
    EXPECT_TRUE(SamePoses(a.online_G, b.online_G)) << preset;
    EXPECT_TRUE(SamePoses(a.high_rate_G, b.high_rate_G)) << preset;
    EXPECT_TRUE(SameRecords(a.displacement_records, b.displacement_records)) << preset;
    EXPECT_EQ(a.displacement_records.empty(), !c.use_displacement) << preset;
    ++ran;
  }
  EXPECT_EQ(ran, 7);  // all presets, FG-VIK and FG-VIKD on the sequence's features.csv
}

}  // namespace
}  // namespace vikd
