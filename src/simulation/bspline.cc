#include "vikd/simulation/bspline.h"

#include <glog/logging.h>

#include <algorithm>
#include <utility>

namespace vikd {
namespace sim {
namespace {

// 120 · M of the uniform quintic B-spline, rows = powers of u (Qin 2000, general matrix form):
// s(u) = Σ_i u^i Σ_j M[i][j] c_{seg+j} / 120.
constexpr double kM[6][6] = {{1, 26, 66, 26, 1, 0},    {-5, -50, 0, 50, 5, 0},
                             {10, 20, -60, 20, 10, 0}, {-10, 20, 0, -20, 10, 0},
                             {5, -20, 30, -20, 5, 0},  {-1, 5, -10, 10, -5, 1}};

}  // namespace

QuinticBSpline::QuinticBSpline(double t0, double dt, std::vector<double> control_points)
    : t0_(t0), dt_(dt), c_(std::move(control_points)) {
  CHECK_GT(dt_, 0.0);
  CHECK_GE(static_cast<int>(c_.size()), kOrder);
}

void QuinticBSpline::Locate(double t, int* i, double* u) const {
  const int n_seg = static_cast<int>(c_.size()) - 5;
  double s = (t - t0_) / dt_;
  s = std::clamp(s, 0.0, static_cast<double>(n_seg));
  int seg = static_cast<int>(s);
  if (seg >= n_seg) seg = n_seg - 1;
  *i = seg;
  *u = s - seg;
}

Jet2 QuinticBSpline::Evaluate(double t) const {
  CHECK(!c_.empty());
  int i;
  double u;
  Locate(t, &i, &u);
  // Equal control points: exactly constant (a standstill must give exactly zero rates).
  bool flat = true;
  for (int j = 1; j < 6 && flat; ++j) flat = c_[i + j] == c_[i];
  if (flat) return Jet2(c_[i], 0.0, 0.0);
  // Polynomial coefficients a_p = Σ_j M[p][j] c_{i+j} / 120, then Horner for value and derivatives.
  double a[6];
  for (int p = 0; p < 6; ++p) {
    double sum = 0.0;
    for (int j = 0; j < 6; ++j) sum += kM[p][j] * c_[i + j];
    a[p] = sum / 120.0;
  }
  const double v = a[0] + u * (a[1] + u * (a[2] + u * (a[3] + u * (a[4] + u * a[5]))));
  const double d1 = a[1] + u * (2 * a[2] + u * (3 * a[3] + u * (4 * a[4] + u * 5 * a[5])));
  const double d2 = 2 * a[2] + u * (6 * a[3] + u * (12 * a[4] + u * 20 * a[5]));
  return Jet2(v, d1 / dt_, d2 / (dt_ * dt_));
}

double QuinticBSpline::ThirdDerivative(double t) const {
  int i;
  double u;
  Locate(t, &i, &u);
  double a[6];
  for (int p = 3; p < 6; ++p) {
    double sum = 0.0;
    for (int j = 0; j < 6; ++j) sum += kM[p][j] * c_[i + j];
    a[p] = sum / 120.0;
  }
  return (6 * a[3] + u * (24 * a[4] + u * 60 * a[5])) / (dt_ * dt_ * dt_);
}

}  // namespace sim
}  // namespace vikd
