// SmootherContext::OrientationsAt, the one-pass query the displacement plugin aligns its IMU
// window with, must return exactly what OrientationAt returns time by time (bit for bit: the
// learned factor's outputs may not depend on which one a plugin calls), and leave the entries
// it cannot answer untouched.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "vikd/estimation/fixed_lag_smoother.h"

namespace vikd {
namespace {

// 3 s of turning in place (varying yaw and roll rates), 200 Hz IMU, 10 Hz nodes, 1 s lag.
std::unique_ptr<FixedLagSmoother> Turning(std::vector<Timestamp>* sample_times) {
  SmootherOptions o;
  o.lag_s = 1.0;
  o.node_rate_hz = 10.0;
  o.use_leg_odometry = false;
  o.init.mode = InitOptions::Mode::kGroundTruth;
  ImuNoiseParams imu;
  auto smoother = std::make_unique<FixedLagSmoother>(o, imu);
  const Timestamp dt = FromSeconds(1.0 / 200.0);
  for (int k = 0; k <= 600; ++k) {
    ImuSample s;
    s.t_ns = 1000000000 + k * dt;
    const double t = 0.005 * k;
    s.gyro = Eigen::Vector3d(0.2 * std::sin(3.0 * t), 0.05, 0.6 * std::cos(1.3 * t));
    s.accel = Eigen::Vector3d(0, 0, imu.gravity_magnitude);
    smoother->AddImu(s);
    sample_times->push_back(s.t_ns);
    if (k == 0) {
      NavState x0;
      x0.t_ns = s.t_ns;
      smoother->InitializeFromState(x0);
    }
  }
  return smoother;
}

TEST(OrientationsAt, EqualsOrientationAtBitForBitAndSkipsWhatItCannotAnswer) {
  std::vector<Timestamp> samples;
  const std::unique_ptr<FixedLagSmoother> smoother = Turning(&samples);
  const NodeWindow& nodes = smoother->nodes();
  ASSERT_GE(nodes.size(), 5);
  // Sample times across several nodes, times between samples, a repeated time, a node time,
  // one before the window and one after the newest sample.
  std::vector<Timestamp> times = {nodes.at(0).t_ns - FromSeconds(0.3)};
  for (Timestamp t : samples) {
    if (t < nodes.at(0).t_ns - FromSeconds(0.01)) continue;
    times.push_back(t);
    if (times.size() % 7 == 0) times.push_back(t + FromSeconds(0.0021));
    if (times.size() % 50 == 0) times.push_back(times.back());
  }
  times.push_back(nodes.at(2).t_ns);
  std::sort(times.begin(), times.end());
  times.push_back(samples.back() + FromSeconds(0.5));

  const Eigen::Quaterniond marker(0.5, 0.5, 0.5, 0.5);
  std::vector<Eigen::Quaterniond> batch(times.size(), marker);
  smoother->OrientationsAt(times, &batch);
  int answered = 0;
  for (size_t k = 0; k < times.size(); ++k) {
    Eigen::Quaterniond one = marker;
    const bool ok = smoother->OrientationAt(times[k], &one);
    answered += ok ? 1 : 0;
    if (!ok) {
      EXPECT_EQ(batch[k].coeffs(), marker.coeffs()) << "entry " << k << " was overwritten";
      continue;
    }
    for (int c = 0; c < 4; ++c) {
      EXPECT_EQ(batch[k].coeffs()[c], one.coeffs()[c]) << "time " << k << " coefficient " << c;
    }
  }
  // Everything from the oldest node on, the time after the newest sample included.
  const auto in_window =
      std::count_if(times.begin(), times.end(), [&](Timestamp t) { return t >= nodes.at(0).t_ns; });
  EXPECT_EQ(answered, in_window);
  EXPECT_LT(answered, static_cast<int>(times.size()));
  // The orientations do turn, so equal values are not trivially equal.
  EXPECT_GT(batch[times.size() / 2].angularDistance(batch[1]), 0.1);
}

}  // namespace
}  // namespace vikd
