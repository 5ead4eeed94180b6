// Faults injected into a sequence held in memory (as the simulator or the bag importer would
// hand it over, without the file readers' checks): a non-finite IMU sample, a duplicated one and
// an out-of-order one must be dropped and counted by the runner for every estimator family, with
// finite outputs and an estimate close to the clean run's. The estimators' own guard (a library
// user feeding them directly) is tested in test/filter and here through a direct feed.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "test_paths.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/io/sequence.h"
#include "vikd/runner/presets.h"

namespace vikd {
namespace {

namespace ev = evaluation;

double Ape(const Sequence& seq, const RunResult& r) {
  return ev::Evaluate(ev::TrajectoryFromGroundTruth(seq.groundtruth, "groundtruth"),
                      ev::TrajectoryFromPoses(r.final_G, "estimate"), ev::EvaluationOptions())
      .ape.rmse;
}

bool AllFinite(const RunResult& r) {
  for (const PoseSample& p : r.final_G) {
    if (!p.p.allFinite() || !p.q.coeffs().allFinite()) return false;
  }
  for (const PoseSample& p : r.high_rate_G) {
    if (!p.p.allFinite() || !p.q.coeffs().allFinite()) return false;
  }
  return !r.final_G.empty();
}

TEST(FaultInjection, BadImuSamplesAreDroppedAndCountedByEveryEstimator) {
  const Sequence clean = ReadSequence(testing::SourcePath("data/sequences/slippery_30s"));
  Sequence faulty = clean;
  std::vector<ImuSample>& imu = faulty.imu;
  ASSERT_GT(imu.size(), 6000u);
  imu[3000].gyro.x() = std::numeric_limits<double>::quiet_NaN();  // a corrupt value
  imu.insert(imu.begin() + 4000, imu[4000]);                      // a duplicate
  imu.insert(imu.begin() + 5000, imu[4990]);                      // out of order
  for (const char* preset : {"FG-IK", "EKF-IK"}) {
    EstimatorConfig c;
    std::string why;
    ASSERT_TRUE(MakePreset(preset, &c, &why)) << why;
    const RunResult ok = RunEstimator(clean, c);
    const RunResult bad = RunEstimator(faulty, c);
    EXPECT_EQ(ok.statistics.Get("input_imu_samples_rejected"), 0) << preset;
    EXPECT_EQ(bad.statistics.Get("input_imu_samples_rejected"), 3) << preset;
    ASSERT_TRUE(AllFinite(bad)) << preset;
    // One missing sample in 12000 changes the estimate by far less than its error.
    EXPECT_NEAR(Ape(faulty, bad), Ape(clean, ok), 0.2 * Ape(clean, ok)) << preset;
  }
}

// Fed directly (no runner), both estimator families drop the same samples themselves.
TEST(FaultInjection, EstimatorsDropUnusableImuSamplesThemselves) {
  const Sequence seq = ReadSequence(testing::SourcePath("data/sequences/slippery_30s"));
  for (const char* preset : {"FG-IK", "EKF-IK"}) {
    EstimatorConfig c;
    std::string why;
    ASSERT_TRUE(MakePreset(preset, &c, &why)) << why;
    c.smoother.use_leg_odometry = false;
    std::unique_ptr<Estimator> e;
    if (c.family == EstimatorConfig::Family::kFilter) {
      e = std::make_unique<ErrorStateEkf>(FilterOptionsOf(c), ImuParamsOf(seq.calibration.imu, c));
    } else {
      e = std::make_unique<FixedLagSmoother>(c.smoother, ImuParamsOf(seq.calibration.imu, c));
    }
    for (size_t k = 0; k < 2000; ++k) {
      e->AddImu(seq.imu[k]);
      if (k == 1500) e->AddImu(seq.imu[k]);      // duplicate
      if (k == 1600) e->AddImu(seq.imu[k - 5]);  // out of order
      if (k == 1700) {
        ImuSample bad = seq.imu[k];
        bad.accel.z() = std::numeric_limits<double>::infinity();
        e->AddImu(bad);
      }
    }
    e->Finish();
    EXPECT_EQ(e->Statistics().Get("imu_samples_rejected"), 3) << preset;
    ASSERT_FALSE(e->final_trajectory().empty()) << preset;
    EXPECT_TRUE(e->final_trajectory().back().p_W_I.allFinite()) << preset;
  }
}

}  // namespace
}  // namespace vikd
