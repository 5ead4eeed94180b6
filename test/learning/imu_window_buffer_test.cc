#include "vikd/learning/imu_window_buffer.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vikd/core/error.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

constexpr double kG = 9.81;
constexpr Timestamp kT0 = 5'000'000'000;  // an arbitrary clock origin [ns]

Eigen::Quaterniond QuatOf(const Eigen::Matrix3d& R) { return Eigen::Quaterniond(R); }

// Fills `buffer` with `rate_hz` samples over [kT0, kT0 + duration_s] from per-time functions.
template <typename Gyro, typename Accel, typename Orientation>
void Fill(ImuWindowBuffer* buffer, double rate_hz, double duration_s, Gyro gyro, Accel accel,
          Orientation q_of_t) {
  const int n = static_cast<int>(std::llround(duration_s * rate_hz));
  for (int k = 0; k <= n; ++k) {
    ImuSample s;
    s.t_ns = kT0 + std::llround(k * 1e9 / rate_hz);
    const double t = DeltaSeconds(kT0, s.t_ns);
    s.gyro = gyro(t);
    s.accel = accel(t);
    ASSERT_TRUE(buffer->AddSample(s, q_of_t(t)));
  }
}

Eigen::Vector3d Channel(const ImuWindow& w, int first, int k) {
  return Eigen::Vector3d(w.at(first, k), w.at(first + 1, k), w.at(first + 2, k));
}

TEST(ImuWindowBuffer, OptionsValidation) {
  ImuWindowOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.samples = 1;
  EXPECT_FALSE(o.IsValid(&why));
  o = ImuWindowOptions();
  o.buffer_s = 0.5;  // shorter than the window
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("buffer_s"), std::string::npos);
  EXPECT_THROW(ImuWindowBuffer{o}, InputError);
}

// Known answer: a constant body rate about the IMU x axis, starting at a known yaw and tilt,
// and a constant world acceleration. H_iᵀ R(t_k) ω = H_iᵀ R_i ω for every k because
// Exp(tω)·ω = ω; the specific force rotated back to W is a_W − g_W at every k.
TEST(ImuWindowBuffer, ConstantBodyRateKnownAnswer) {
  const double yaw0 = 0.7;
  const Eigen::Matrix3d R0 = so3::Rz(yaw0) * so3::Exp(Eigen::Vector3d(0.1, -0.2, 0.0));
  const Eigen::Vector3d omega(0.3, 0.0, 0.0);
  const Eigen::Vector3d a_W(0.4, -0.2, 0.1);
  const Eigen::Vector3d b_g(0.01, -0.02, 0.005), b_a(0.1, 0.05, -0.2);
  auto R_of = [&](double t) -> Eigen::Matrix3d {
    return R0 * so3::Exp(Eigen::Vector3d(t * omega));
  };
  ImuWindowBuffer buffer;
  Fill(
      &buffer, 400.0, 1.5, [&](double) { return Eigen::Vector3d(omega + b_g); },
      [&](double t) {
        return Eigen::Vector3d(R_of(t).transpose() * (a_W + Eigen::Vector3d(0, 0, kG)) + b_a);
      },
      [&](double t) { return QuatOf(R_of(t)); });

  const Timestamp t_end = kT0 + 1'250'000'000;  // on a 400 Hz sample
  ImuWindow w;
  std::string why;
  ASSERT_TRUE(buffer.BuildWindow(t_end, b_g, b_a, &w, &why)) << why;
  EXPECT_EQ(w.samples, 400);
  EXPECT_EQ(w.t_end_ns, t_end);
  EXPECT_EQ(w.t_start_ns, t_end - 1'000'000'000);
  const Eigen::Matrix3d R_i = R_of(0.25);
  EXPECT_NEAR(w.yaw, so3::Yaw(R_i), 1e-12);
  EXPECT_TRUE(w.H.isApprox(so3::Rz(so3::Yaw(R_i)), 1e-12));
  const Eigen::Vector3d expected_w = w.H.transpose() * R_i * omega;
  const Eigen::Vector3d expected_a = w.H.transpose() * (a_W + Eigen::Vector3d(0, 0, kG));
  for (int k = 0; k < 400; k += 37) {
    EXPECT_NEAR((Channel(w, 0, k) - expected_w).norm(), 0.0, 1e-6) << "k " << k;
    EXPECT_NEAR((Channel(w, 3, k) - expected_a).norm(), 0.0, 1e-5) << "k " << k;
  }
  // Gravity is not subtracted: the z channel of the specific force is ≈ g.
  EXPECT_NEAR(w.at(5, 0), 0.1 + kG, 1e-5);
}

// Window sample times: t_k = t_j − (N−1−k)Δ. With identity orientation and gyro_x(t) = t the
// x channel is the sample time itself; a 200 Hz IMU is linearly interpolated (exact here).
TEST(ImuWindowBuffer, SampleTimesAndLinearInterpolation) {
  for (double rate : {400.0, 200.0, 1000.0}) {
    ImuWindowBuffer buffer;
    Fill(
        &buffer, rate, 1.6, [](double t) { return Eigen::Vector3d(t, 2.0 * t, -t); },
        [](double t) { return Eigen::Vector3d(0.0, 0.5 * t, kG); },
        [](double) { return Eigen::Quaterniond::Identity(); });
    const Timestamp t_end = kT0 + 1'500'000'000;
    ImuWindow w;
    ASSERT_TRUE(buffer.BuildWindow(t_end, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &w));
    for (int k : {0, 1, 199, 398, 399}) {
      const double t_k = 1.5 - (399 - k) * 0.0025;
      EXPECT_NEAR(w.at(0, k), t_k, 1e-6) << "rate " << rate << " k " << k;
      EXPECT_NEAR(w.at(1, k), 2.0 * t_k, 1e-6);
      EXPECT_NEAR(w.at(2, k), -t_k, 1e-6);
      EXPECT_NEAR(w.at(4, k), 0.5 * t_k, 1e-6);
      EXPECT_NEAR(w.at(5, k), kG, 1e-6);
    }
  }
}

// Orientations are slerped: a constant yaw rate r sampled at 100 Hz. With ω_I = (1, 0, 0) the
// gyro channel is (cos r(t_k − t_i), sin r(t_k − t_i), 0) exactly, since slerp follows the
// geodesic of a constant-rate rotation.
TEST(ImuWindowBuffer, OrientationSlerpAndHeadingOfWindowStart) {
  const double r = 0.8, yaw0 = -2.5;
  ImuWindowBuffer buffer;
  Fill(
      &buffer, 100.0, 2.0, [](double) { return Eigen::Vector3d(1.0, 0.0, 0.0); },
      [](double) { return Eigen::Vector3d(0.0, 0.0, kG); },
      [&](double t) { return QuatOf(so3::Rz(yaw0 + r * t)); });
  const Timestamp t_end = kT0 + 1'803'000'000;  // not on a sample, t_i = 0.803 s
  ImuWindow w;
  ASSERT_TRUE(buffer.BuildWindow(t_end, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &w));
  double expected_yaw = yaw0 + r * 0.803;
  expected_yaw = std::atan2(std::sin(expected_yaw), std::cos(expected_yaw));
  EXPECT_NEAR(w.yaw, expected_yaw, 1e-9);
  for (int k = 0; k < 400; k += 57) {
    const double dt = 1.0 - (399 - k) * 0.0025;  // t_k − t_i
    EXPECT_NEAR(w.at(0, k), std::cos(r * dt), 1e-6) << k;
    EXPECT_NEAR(w.at(1, k), std::sin(r * dt), 1e-6) << k;
    EXPECT_NEAR(w.at(2, k), 0.0, 1e-6) << k;
  }
}

// With context_s the input starts context_s before t_i, still aligned with H_i: the heading
// and the displacement interval are those of the window, the last N columns are the window
// without context, and the first ones continue the same rotation backwards in time.
TEST(ImuWindowBuffer, ContextExtendsTheInputBeforeTheWindowStart) {
  const double r = 0.8, yaw0 = -2.5;
  ImuWindowOptions o;
  o.context_s = 0.5;
  EXPECT_EQ(o.context_samples(), 200);
  ImuWindowBuffer with_context(o);
  ImuWindowBuffer plain;
  for (ImuWindowBuffer* b : {&with_context, &plain}) {
    Fill(
        b, 100.0, 2.0, [](double) { return Eigen::Vector3d(1.0, 0.0, 0.0); },
        [](double) { return Eigen::Vector3d(0.0, 0.0, kG); },
        [&](double t) { return QuatOf(so3::Rz(yaw0 + r * t)); });
  }
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  ImuWindow w, w0;
  std::string why;
  // [t_i − 0.5 s, t_j] = [0.3, 1.803] s is covered; t_j = 1.4 s would need samples before 0.
  EXPECT_FALSE(with_context.BuildWindow(kT0 + 1'400'000'000, zero, zero, &w, &why));
  EXPECT_NE(why.find("does not cover"), std::string::npos) << why;
  const Timestamp t_end = kT0 + 1'803'000'000;
  ASSERT_TRUE(with_context.BuildWindow(t_end, zero, zero, &w, &why)) << why;
  ASSERT_TRUE(plain.BuildWindow(t_end, zero, zero, &w0, &why)) << why;
  EXPECT_EQ(w.samples, 600);
  EXPECT_EQ(w.context_samples, 200);
  EXPECT_EQ(w.data.size(), 6u * 600);
  EXPECT_EQ(w.t_start_ns, w0.t_start_ns);
  EXPECT_DOUBLE_EQ(w.yaw, w0.yaw);
  for (int c = 0; c < 6; ++c) {
    for (int k = 0; k < 400; k += 19) EXPECT_EQ(w.at(c, 200 + k), w0.at(c, k)) << c << " " << k;
  }
  for (int k = 0; k < 600; k += 41) {
    const double dt = 1.0 - (599 - k) * 0.0025;  // t_k − t_i, negative in the context
    EXPECT_NEAR(w.at(0, k), std::cos(r * dt), 1e-6) << k;
    EXPECT_NEAR(w.at(1, k), std::sin(r * dt), 1e-6) << k;
  }
  ImuWindowOptions bad;
  bad.context_s = 0.001;  // not a multiple of 2.5 ms
  EXPECT_FALSE(bad.IsValid(&why));
  bad.context_s = -0.5;
  EXPECT_FALSE(bad.IsValid(&why));
  bad.context_s = 1.5;  // buffer_s 2 < window_s + context_s
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("buffer_s"), std::string::npos);
}

TEST(ImuWindowBuffer, RejectsBadSamplesAndTrimsHistory) {
  ImuWindowOptions o;
  o.buffer_s = 1.5;
  ImuWindowBuffer buffer(o);
  ImuSample s;
  s.t_ns = kT0;
  EXPECT_TRUE(buffer.AddSample(s, Eigen::Quaterniond::Identity()));
  EXPECT_FALSE(buffer.AddSample(s, Eigen::Quaterniond::Identity()));  // duplicate time
  s.t_ns = kT0 - 1;
  EXPECT_FALSE(buffer.AddSample(s, Eigen::Quaterniond::Identity()));  // backwards
  s.t_ns = kT0 + 2'500'000;
  s.gyro.x() = std::nan("");
  EXPECT_FALSE(buffer.AddSample(s, Eigen::Quaterniond::Identity()));
  s.gyro.x() = 0.0;
  EXPECT_FALSE(buffer.AddSample(s, Eigen::Quaterniond(0, 0, 0, 0)));
  EXPECT_EQ(buffer.size(), 1u);
  // A non-unit quaternion is normalised.
  EXPECT_TRUE(buffer.AddSample(s, Eigen::Quaterniond(2.0, 0, 0, 0)));

  for (int k = 2; k <= 1600; ++k) {  // 4 s at 400 Hz
    s.t_ns = kT0 + Timestamp{k} * 2'500'000;
    ASSERT_TRUE(buffer.AddSample(s, Eigen::Quaterniond::Identity()));
  }
  EXPECT_GE(buffer.oldest_ns(), buffer.newest_ns() - 1'500'000'000 - 2'500'000);
  EXPECT_LE(buffer.oldest_ns(), buffer.newest_ns() - 1'500'000'000);
  ImuWindow w;
  std::string why;
  EXPECT_FALSE(buffer.BuildWindow(buffer.newest_ns() + 1, Eigen::Vector3d::Zero(),
                                  Eigen::Vector3d::Zero(), &w, &why));
  EXPECT_NE(why.find("does not cover"), std::string::npos) << why;
  EXPECT_FALSE(buffer.BuildWindow(buffer.oldest_ns() + 999'000'000, Eigen::Vector3d::Zero(),
                                  Eigen::Vector3d::Zero(), &w, &why));
  EXPECT_TRUE(buffer.BuildWindow(buffer.newest_ns(), Eigen::Vector3d::Zero(),
                                 Eigen::Vector3d::Zero(), &w, &why))
      << why;
  EXPECT_FALSE(buffer.BuildWindow(buffer.newest_ns(), Eigen::Vector3d::Constant(NAN),
                                  Eigen::Vector3d::Zero(), &w, &why));
  EXPECT_FALSE(ImuWindowBuffer().BuildWindow(kT0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                             &w, &why));
}

TEST(ImuWindowBuffer, RejectsWindowsOverGaps) {
  ImuWindowBuffer buffer;
  ImuSample s;
  for (int k = 0; k <= 800; ++k) {
    if (k > 300 && k < 320) continue;  // 50 ms dropout
    s.t_ns = kT0 + Timestamp{k} * 2'500'000;
    ASSERT_TRUE(buffer.AddSample(s, Eigen::Quaterniond::Identity()));
  }
  ImuWindow w;
  std::string why;
  EXPECT_FALSE(buffer.BuildWindow(kT0 + Timestamp{500} * 2'500'000, Eigen::Vector3d::Zero(),
                                  Eigen::Vector3d::Zero(), &w, &why));
  EXPECT_NE(why.find("gap"), std::string::npos) << why;
  EXPECT_TRUE(buffer.BuildWindow(kT0 + Timestamp{800} * 2'500'000, Eigen::Vector3d::Zero(),
                                 Eigen::Vector3d::Zero(), &w, &why))
      << why;
}

TEST(ImuWindowBuffer, UpdateOrientationsChangesTheAlignment) {
  ImuWindowBuffer buffer;
  Fill(
      &buffer, 400.0, 1.2, [](double) { return Eigen::Vector3d(1.0, 0.0, 0.0); },
      [](double) { return Eigen::Vector3d(0.0, 0.0, kG); },
      [](double) { return Eigen::Quaterniond::Identity(); });
  // The smoother decides the robot was pitched by 0.2 rad the whole time.
  const Eigen::Matrix3d Ry = so3::Exp(Eigen::Vector3d(0.0, 0.2, 0.0));
  buffer.UpdateOrientations(kT0, [&](Timestamp) { return Eigen::Quaterniond(Ry); });
  ImuWindow w;
  ASSERT_TRUE(buffer.BuildWindow(kT0 + 1'100'000'000, Eigen::Vector3d::Zero(),
                                 Eigen::Vector3d::Zero(), &w));
  EXPECT_NEAR(w.yaw, 0.0, 1e-12);
  EXPECT_NEAR((Channel(w, 0, 10) - Ry.col(0)).norm(), 0.0, 1e-6);
}

}  // namespace
}  // namespace vikd
