// Smooth scalar signals with exact time derivatives: the building blocks of the simulated base
// trajectory, so the simulated IMU is the exact derivative of the ground truth.
#pragma once

#include <cmath>
#include <vector>

namespace vikd {
namespace sim {

/// A scalar signal with its first and second time derivatives at one instant. Arithmetic applies
/// the product and chain rules, so compositions (amplitude × cos(phase), rotations) keep exact
/// derivatives.
struct Jet2 {
  double v = 0.0;   // value
  double d1 = 0.0;  // d/dt
  double d2 = 0.0;  // d²/dt²

  Jet2() = default;
  Jet2(double value, double first, double second) : v(value), d1(first), d2(second) {}
  static Jet2 Constant(double c) { return Jet2(c, 0.0, 0.0); }

  Jet2& operator+=(const Jet2& o) {
    v += o.v;
    d1 += o.d1;
    d2 += o.d2;
    return *this;
  }
};

inline Jet2 operator+(Jet2 a, const Jet2& b) { return a += b; }
inline Jet2 operator-(const Jet2& a, const Jet2& b) {
  return Jet2(a.v - b.v, a.d1 - b.d1, a.d2 - b.d2);
}
inline Jet2 operator*(double s, const Jet2& a) { return Jet2(s * a.v, s * a.d1, s * a.d2); }
inline Jet2 operator*(const Jet2& a, const Jet2& b) {
  return Jet2(a.v * b.v, a.d1 * b.v + a.v * b.d1, a.d2 * b.v + 2.0 * a.d1 * b.d1 + a.v * b.d2);
}
inline Jet2 Sin(const Jet2& g) {
  const double s = std::sin(g.v), c = std::cos(g.v);
  return Jet2(s, c * g.d1, -s * g.d1 * g.d1 + c * g.d2);
}
inline Jet2 Cos(const Jet2& g) {
  const double s = std::sin(g.v), c = std::cos(g.v);
  return Jet2(c, -s * g.d1, -c * g.d1 * g.d1 - s * g.d2);
}

/// Uniform quintic B-spline of one scalar: C4-continuous, so value, velocity, acceleration and
/// jerk are continuous everywhere. Control point c_k sits at time t0 + (k − 2)·dt (the centre of
/// its basis function's support), so a spline built from samples s(t0 + (k − 2)·dt) follows s
/// with a smoothing of about ±1.5·dt. Six equal consecutive control points give an exactly
/// constant stretch (exact standstill). Valid on [t0, t0 + (n − 5)·dt]; outside, t is clamped.
class QuinticBSpline {
 public:
  static constexpr int kOrder = 6;  // degree 5

  QuinticBSpline() = default;
  /// `control_points` needs at least 6 entries.
  QuinticBSpline(double t0, double dt, std::vector<double> control_points);

  /// Time of control point k.
  double ControlTime(int k) const { return t0_ + (k - 2) * dt_; }
  double t_begin() const { return t0_; }
  double t_end() const { return t0_ + (static_cast<int>(c_.size()) - 5) * dt_; }
  double dt() const { return dt_; }
  const std::vector<double>& control_points() const { return c_; }
  bool empty() const { return c_.empty(); }

  /// Value and first two derivatives at t (clamped to the valid range).
  Jet2 Evaluate(double t) const;
  double Value(double t) const { return Evaluate(t).v; }
  /// Third derivative (jerk), for smoothness checks.
  double ThirdDerivative(double t) const;

 private:
  // Segment index and local parameter u ∈ [0, 1] of t.
  void Locate(double t, int* i, double* u) const;

  double t0_ = 0.0, dt_ = 1.0;
  std::vector<double> c_;
};

}  // namespace sim
}  // namespace vikd
