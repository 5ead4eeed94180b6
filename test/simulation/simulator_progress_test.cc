// SimulatorOptions::progress (vikd_simulate --progress): called with a non-decreasing fraction
// that ends at 1, and the simulated sequence is the same with and without it.
#include <gtest/gtest.h>

#include <vector>

#include "test_paths.h"
#include "vikd/simulation/simulator.h"

namespace vikd::sim {
namespace {

SimulatorOptions ShortSlippery() {
  SimulatorOptions o;
  o.urdf = vikd::testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = Scenario::kSlippery;
  o.scenario.duration_s = 4.0;
  o.scenario.seed = 3;
  o.keep_sample_truth = false;
  return o;
}

TEST(SimulatorProgress, FractionsRiseToOneAndTheResultIsUnchanged) {
  SimulatorOptions o = ShortSlippery();
  const SimulationResult plain = Simulate(o);
  std::vector<double> fractions;
  o.progress = [&](double f) { fractions.push_back(f); };
  const SimulationResult watched = Simulate(o);
  ASSERT_GT(fractions.size(), 100u);  // both loops, about every 1 %
  EXPECT_EQ(fractions.front(), 0.0);
  EXPECT_EQ(fractions.back(), 1.0);
  for (size_t i = 1; i < fractions.size(); ++i) {
    EXPECT_GE(fractions[i], fractions[i - 1]) << i;
    EXPECT_LE(fractions[i], 1.0);
  }
  ASSERT_EQ(plain.sequence.imu.size(), watched.sequence.imu.size());
  for (size_t k = 0; k < plain.sequence.imu.size(); k += 97) {
    EXPECT_EQ(plain.sequence.imu[k].accel, watched.sequence.imu[k].accel) << k;
    EXPECT_EQ(plain.sequence.imu[k].gyro, watched.sequence.imu[k].gyro) << k;
  }
  EXPECT_EQ(plain.sequence.features.size(), watched.sequence.features.size());
}

}  // namespace
}  // namespace vikd::sim
