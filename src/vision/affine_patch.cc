#include "vikd/vision/affine_patch.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace vikd {
namespace {

// Bilinear sample of a CV_32F image; false outside [0, cols − 1) × [0, rows − 1).
inline bool Sample(const cv::Mat& image, double x, double y, double* value) {
  if (!(x >= 0.0 && y >= 0.0 && x < image.cols - 1 && y < image.rows - 1)) return false;
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const double ax = x - ix, ay = y - iy;
  const float* r0 = image.ptr<float>(iy) + ix;
  const float* r1 = image.ptr<float>(iy + 1) + ix;
  *value = (r0[0] * (1 - ax) + r0[1] * ax) * (1 - ay) + (r1[0] * (1 - ax) + r1[1] * ax) * ay;
  return true;
}

}  // namespace

bool SamplePatch(const cv::Mat& image, const Eigen::Vector2d& uv, int half,
                 std::vector<float>* patch) {
  const int side = 2 * half + 1;
  patch->resize(static_cast<size_t>(side) * side);
  for (int r = -half; r <= half; ++r) {
    for (int c = -half; c <= half; ++c) {
      double v = 0.0;
      if (!Sample(image, uv.x() + c, uv.y() + r, &v)) return false;
      (*patch)[static_cast<size_t>(r + half) * side + (c + half)] = static_cast<float>(v);
    }
  }
  return true;
}

bool AlignAffinePatch(const cv::Mat& image, const cv::Mat& gx, const cv::Mat& gy,
                      const std::vector<float>& reference, int half, int max_iterations,
                      double min_step_px, double a_prior_weight, AffineAlignment* alignment) {
  using Vector8d = Eigen::Matrix<double, 8, 1>;
  using Matrix8d = Eigen::Matrix<double, 8, 8>;
  const int side = 2 * half + 1;
  AffineAlignment& a = *alignment;
  a.converged = false;
  const Eigen::Matrix2d A_start = a.A;
  for (a.iterations = 1; a.iterations <= max_iterations; ++a.iterations) {
    Matrix8d H = Matrix8d::Zero();
    Vector8d b = Vector8d::Zero();
    double sum_sq = 0.0;
    for (int r = -half; r <= half; ++r) {
      for (int c = -half; c <= half; ++c) {
        const Eigen::Vector2d x(c, r);
        const Eigen::Vector2d w = a.A * x + a.t;
        double value, dx, dy;
        if (!Sample(image, w.x(), w.y(), &value) || !Sample(gx, w.x(), w.y(), &dx) ||
            !Sample(gy, w.x(), w.y(), &dy)) {
          return false;
        }
        const double residual =
            a.gain * value + a.bias - reference[static_cast<size_t>(r + half) * side + c + half];
        Vector8d J;
        J << a.gain * dx * x.x(), a.gain * dx * x.y(), a.gain * dy * x.x(), a.gain * dy * x.y(),
            a.gain * dx, a.gain * dy, value, 1.0;
        H.selfadjointView<Eigen::Lower>().rankUpdate(J);
        b -= J * residual;
        sum_sq += residual * residual;
      }
    }
    a.rms = std::sqrt(sum_sq / (side * side));
    // Prior on A: a weak pull towards the starting warp, in proportion to the data's own
    // curvature in A. Without it, a patch textured mainly in one direction lets A run off along
    // the shear it cannot see.
    if (a_prior_weight > 0.0) {
      const double lambda = a_prior_weight * H.topLeftCorner<4, 4>().diagonal().mean();
      const Eigen::Vector4d dA(a.A(0, 0) - A_start(0, 0), a.A(0, 1) - A_start(0, 1),
                               a.A(1, 0) - A_start(1, 0), a.A(1, 1) - A_start(1, 1));
      H.topLeftCorner<4, 4>().diagonal().array() += lambda;
      b.head<4>() -= lambda * dA;
    }
    const Eigen::LDLT<Matrix8d> ldlt(H.selfadjointView<Eigen::Lower>());
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
    const Vector8d step = ldlt.solve(b);
    if (!step.allFinite()) return false;
    a.A(0, 0) += step[0];
    a.A(0, 1) += step[1];
    a.A(1, 0) += step[2];
    a.A(1, 1) += step[3];
    a.t += step.segment<2>(4);
    a.gain += step[6];
    a.bias += step[7];
    // The centre's move, plus what the A step moves the patch's corners by.
    const double moved = step.segment<2>(4).norm() + half * step.head<4>().cwiseAbs().maxCoeff();
    if (moved < min_step_px) {
      a.converged = true;
      return true;
    }
  }
  return true;
}

}  // namespace vikd
