// Pinhole camera with radial-tangential (plumb bob / OpenCV "radtan", Kalibr "pinhole-radtan")
// distortion: the camera model of calibration.yaml (docs/formats.md), shared by the simulator
// and the visual estimator.
//
// A point p_C = (X, Y, Z) in the camera frame C (z forward, x right, y down) projects to
//   x = X/Z, y = Y/Z,  r² = x² + y²,  radial = 1 + k1 r² + k2 r⁴
//   x_d = x·radial + 2 p1 x y + p2 (r² + 2x²)
//   y_d = y·radial + p1 (r² + 2y²) + 2 p2 x y
//   u = fx x_d + cx,   v = fy y_d + cy.
// Unproject inverts the distortion iteratively (Gauss-Newton on Distort(x) = x_d) and returns
// the bearing (x, y, 1). The templated free functions are usable in Ceres autodiff functors.
#pragma once

#include <Eigen/Core>
#include <string>

#include "vikd/core/calibration.h"

namespace vikd {

/// Distorts normalised image coordinates (x, y) with radtan coefficients d = (k1, k2, p1, p2).
template <typename T>
Eigen::Matrix<T, 2, 1> DistortRadtan(const Eigen::Matrix<T, 2, 1>& xy,
                                     const Eigen::Matrix<T, 4, 1>& d) {
  const T x = xy.x(), y = xy.y();
  const T x2 = x * x, y2 = y * y, xy2 = T(2) * x * y;
  const T r2 = x2 + y2;
  const T radial = T(1) + d[0] * r2 + d[1] * r2 * r2;
  return Eigen::Matrix<T, 2, 1>(x * radial + d[2] * xy2 + d[3] * (r2 + T(2) * x2),
                                y * radial + d[2] * (r2 + T(2) * y2) + d[3] * xy2);
}

/// Projects p_C with intrinsics k = (fx, fy, cx, cy) and distortion d = (k1, k2, p1, p2).
/// No depth check: the caller decides what to do with Z <= 0.
template <typename T>
Eigen::Matrix<T, 2, 1> ProjectPinholeRadtan(const Eigen::Matrix<T, 3, 1>& p_C,
                                            const Eigen::Matrix<T, 4, 1>& k,
                                            const Eigen::Matrix<T, 4, 1>& d) {
  const Eigen::Matrix<T, 2, 1> xy(p_C.x() / p_C.z(), p_C.y() / p_C.z());
  const Eigen::Matrix<T, 2, 1> xy_d = DistortRadtan(xy, d);
  return Eigen::Matrix<T, 2, 1>(k[0] * xy_d.x() + k[2], k[1] * xy_d.y() + k[3]);
}

class PinholeRadtanCamera {
 public:
  /// Smallest depth Z [m] Project accepts; points closer or behind the camera are rejected.
  static constexpr double kMinDepth = 1e-6;

  /// Throws InputError (field named, file "calibration") when the calibration is not a valid
  /// pinhole-radtan camera; see IsValidCalibration.
  explicit PinholeRadtanCamera(const CameraCalibration& calibration);
  /// Same, from the numbers. Throws InputError when they are not valid.
  PinholeRadtanCamera(int width, int height, double fx, double fy, double cx, double cy,
                      const Eigen::Vector4d& distortion);

  /// Checks model name ("pinhole-radtan" or "pinhole" with zero distortion), positive size and
  /// focal lengths, finite numbers. Does not need the io module.
  static bool IsValidCalibration(const CameraCalibration& calibration, std::string* why);

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return k_[0]; }
  double fy() const { return k_[1]; }
  double cx() const { return k_[2]; }
  double cy() const { return k_[3]; }
  /// (fx, fy, cx, cy).
  const Eigen::Vector4d& intrinsics() const { return k_; }
  /// (k1, k2, p1, p2).
  const Eigen::Vector4d& distortion() const { return d_; }

  /// Distorted pixel coordinates of p_C and, optionally, d uv / d p_C (2x3). Returns false (uv
  /// and Jacobian untouched) when Z < kMinDepth. Does not check the image bounds (IsInImage).
  bool Project(const Eigen::Vector3d& p_C, Eigen::Vector2d* uv,
               Eigen::Matrix<double, 2, 3>* d_uv_d_p_C = nullptr) const;

  /// Distortion of normalised coordinates and, optionally, its 2x2 Jacobian.
  Eigen::Vector2d Distort(const Eigen::Vector2d& xy, Eigen::Matrix2d* d_xyd_d_xy = nullptr) const;
  /// Inverse of Distort by Gauss-Newton started at xy_d. Returns false when it does not converge
  /// to |Distort(xy) − xy_d| < 1e-12 within 50 iterations (e.g. far outside the calibrated
  /// field of view where the polynomial folds over).
  bool Undistort(const Eigen::Vector2d& xy_d, Eigen::Vector2d* xy) const;
  /// Bearing (x, y, 1) in C of a distorted pixel. Returns false when Undistort fails.
  bool Unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray_C) const;

  /// Whether uv lies inside [border, width − border) × [border, height − border).
  bool IsInImage(const Eigen::Vector2d& uv, double border = 0.0) const;

 private:
  void Init(int width, int height, const Eigen::Vector4d& k, const Eigen::Vector4d& d);

  int width_ = 0, height_ = 0;
  Eigen::Vector4d k_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d d_ = Eigen::Vector4d::Zero();
};

}  // namespace vikd
