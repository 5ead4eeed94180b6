#include "vikd/simulation/bspline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace vikd::sim {
namespace {

QuinticBSpline RandomSpline(std::mt19937* rng, int n = 40, double dt = 0.05) {
  std::normal_distribution<double> nd(0.0, 1.0);
  std::vector<double> c(n);
  for (double& x : c) x = nd(*rng);
  return QuinticBSpline(-0.3, dt, c);
}

TEST(Jet2Test, ProductAndTrigMatchCentralDifferences) {
  // f(t) = (1 + t²)·cos(3t + t³) at t = 0.7.
  auto f = [](double t) { return (1.0 + t * t) * std::cos(3.0 * t + t * t * t); };
  const double t = 0.7, h = 1e-4;
  const Jet2 a(1.0 + t * t, 2.0 * t, 2.0);
  const Jet2 g(3.0 * t + t * t * t, 3.0 + 3.0 * t * t, 6.0 * t);
  const Jet2 r = a * Cos(g);
  EXPECT_NEAR(r.v, f(t), 1e-14);
  EXPECT_NEAR(r.d1, (f(t + h) - f(t - h)) / (2 * h), 1e-6);
  EXPECT_NEAR(r.d2, (f(t + h) - 2 * f(t) + f(t - h)) / (h * h), 1e-4);
  const Jet2 s = Sin(g);
  auto fs = [](double t) { return std::sin(3.0 * t + t * t * t); };
  EXPECT_NEAR(s.d1, (fs(t + h) - fs(t - h)) / (2 * h), 1e-6);
  EXPECT_NEAR(s.d2, (fs(t + h) - 2 * fs(t) + fs(t - h)) / (h * h), 1e-4);
}

TEST(QuinticBSplineTest, ReproducesConstantsAndLinesExactly) {
  QuinticBSpline constant(0.0, 0.1, std::vector<double>(12, 2.5));
  QuinticBSpline line(0.0, 0.1, [] {
    std::vector<double> c;
    for (int k = 0; k < 12; ++k) c.push_back(1.0 + 0.3 * k);
    return c;
  }());
  for (double t = 0.0; t <= constant.t_end(); t += 0.0137) {
    const Jet2 c = constant.Evaluate(t);
    EXPECT_NEAR(c.v, 2.5, 1e-13);
    EXPECT_NEAR(c.d1, 0.0, 1e-11);
    EXPECT_NEAR(c.d2, 0.0, 1e-9);
    // A line through the control points at their times t0 + (k − 2)·dt.
    const Jet2 l = line.Evaluate(t);
    const double k = t / 0.1 + 2.0;
    EXPECT_NEAR(l.v, 1.0 + 0.3 * k, 1e-12);
    EXPECT_NEAR(l.d1, 3.0, 1e-10);
    EXPECT_NEAR(l.d2, 0.0, 1e-8);
    EXPECT_NEAR(line.ControlTime(5), 0.3, 1e-15);
  }
}

TEST(QuinticBSplineTest, DerivativesMatchCentralDifferences) {
  std::mt19937 rng(1);
  const QuinticBSpline s = RandomSpline(&rng);
  std::uniform_real_distribution<double> ut(s.t_begin() + 0.01, s.t_end() - 0.01);
  const double h = 1e-5;
  for (int i = 0; i < 200; ++i) {
    const double t = ut(rng);
    const Jet2 j = s.Evaluate(t);
    EXPECT_NEAR(j.d1, (s.Value(t + h) - s.Value(t - h)) / (2 * h), 1e-6 * (1 + std::abs(j.d1)));
    EXPECT_NEAR(j.d2, (s.Evaluate(t + h).d1 - s.Evaluate(t - h).d1) / (2 * h),
                1e-5 * (1 + std::abs(j.d2)));
    EXPECT_NEAR(s.ThirdDerivative(t), (s.Evaluate(t + h).d2 - s.Evaluate(t - h).d2) / (2 * h),
                1e-4 * (1 + std::abs(s.ThirdDerivative(t))));
  }
}

TEST(QuinticBSplineTest, IsC3ContinuousAcrossKnots) {
  std::mt19937 rng(2);
  const QuinticBSpline s = RandomSpline(&rng);
  const double eps = 1e-9;
  for (int k = 1; k < 30; ++k) {
    const double t = s.t_begin() + k * s.dt();
    const Jet2 a = s.Evaluate(t - eps), b = s.Evaluate(t + eps);
    EXPECT_NEAR(a.v, b.v, 1e-7);
    EXPECT_NEAR(a.d1, b.d1, 1e-5);
    EXPECT_NEAR(a.d2, b.d2, 1e-3);
    EXPECT_NEAR(s.ThirdDerivative(t - eps), s.ThirdDerivative(t + eps),
                1e-1 * (1 + std::abs(s.ThirdDerivative(t))));
  }
}

TEST(QuinticBSplineTest, SixEqualControlPointsGiveAnExactStandstill) {
  std::vector<double> c = {0, 0.5, 1.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 3.0, 4.0, 5.0};
  const QuinticBSpline s(0.0, 0.1, c);
  // Segment i uses c_i..c_{i+5}: segment 3 (t ∈ [0.3, 0.4]) sees only the 2.0s.
  for (double t = 0.305; t < 0.395; t += 0.01) {
    const Jet2 j = s.Evaluate(t);
    EXPECT_EQ(j.v, 2.0);
    EXPECT_EQ(j.d1, 0.0);
    EXPECT_EQ(j.d2, 0.0);
  }
  EXPECT_GT(s.Evaluate(0.45).d1, 0.0);
}

}  // namespace
}  // namespace vikd::sim
