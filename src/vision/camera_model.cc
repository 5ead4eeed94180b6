#include "vikd/vision/camera_model.h"

#include <cmath>

#include "vikd/core/error.h"

namespace vikd {
namespace {

bool AllFinite(const Eigen::Vector4d& v) { return v.allFinite(); }

}  // namespace

bool PinholeRadtanCamera::IsValidCalibration(const CameraCalibration& c, std::string* why) {
  auto fail = [why](const std::string& msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (c.model != "pinhole-radtan" && c.model != "pinhole") {
    return fail("model: expected 'pinhole-radtan' (or 'pinhole'), got '" + c.model + "'");
  }
  if (c.model == "pinhole" && !c.distortion.isZero(0.0)) {
    return fail("distortion: model 'pinhole' must have zero distortion");
  }
  if (c.width <= 0 || c.height <= 0) {
    return fail("resolution: expected positive width and height, got " + std::to_string(c.width) +
                "x" + std::to_string(c.height));
  }
  const Eigen::Vector4d k(c.fx, c.fy, c.cx, c.cy);
  if (!AllFinite(k) || !(c.fx > 0.0) || !(c.fy > 0.0)) {
    return fail("intrinsics: expected finite [fx, fy, cx, cy] with fx, fy > 0");
  }
  if (!AllFinite(c.distortion)) return fail("distortion: expected 4 finite numbers");
  return true;
}

PinholeRadtanCamera::PinholeRadtanCamera(const CameraCalibration& calibration) {
  std::string why;
  if (!IsValidCalibration(calibration, &why)) {
    throw InputError("calibration", 0, "cameras[" + std::to_string(calibration.id) + "]", why);
  }
  Init(calibration.width, calibration.height,
       Eigen::Vector4d(calibration.fx, calibration.fy, calibration.cx, calibration.cy),
       calibration.distortion);
}

PinholeRadtanCamera::PinholeRadtanCamera(int width, int height, double fx, double fy, double cx,
                                         double cy, const Eigen::Vector4d& distortion) {
  CameraCalibration c;
  c.width = width;
  c.height = height;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  c.distortion = distortion;
  std::string why;
  if (!IsValidCalibration(c, &why)) throw InputError("camera", 0, "", why);
  Init(width, height, Eigen::Vector4d(fx, fy, cx, cy), distortion);
}

void PinholeRadtanCamera::Init(int width, int height, const Eigen::Vector4d& k,
                               const Eigen::Vector4d& d) {
  width_ = width;
  height_ = height;
  k_ = k;
  d_ = d;
}

Eigen::Vector2d PinholeRadtanCamera::Distort(const Eigen::Vector2d& xy,
                                             Eigen::Matrix2d* d_xyd_d_xy) const {
  const double x = xy.x(), y = xy.y();
  const double k1 = d_[0], k2 = d_[1], p1 = d_[2], p2 = d_[3];
  const double r2 = x * x + y * y;
  const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
  if (d_xyd_d_xy != nullptr) {
    // d radial / d(x, y) = 2 (x, y) (k1 + 2 k2 r²).
    const double dr = 2.0 * (k1 + 2.0 * k2 * r2);
    Eigen::Matrix2d& J = *d_xyd_d_xy;
    J(0, 0) = radial + x * x * dr + 2.0 * p1 * y + 6.0 * p2 * x;
    J(0, 1) = x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y;
    J(1, 0) = x * y * dr + 2.0 * p1 * x + 2.0 * p2 * y;
    J(1, 1) = radial + y * y * dr + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return DistortRadtan<double>(xy, d_);
}

bool PinholeRadtanCamera::Project(const Eigen::Vector3d& p_C, Eigen::Vector2d* uv,
                                  Eigen::Matrix<double, 2, 3>* d_uv_d_p_C) const {
  if (!(p_C.z() >= kMinDepth) || !p_C.allFinite()) return false;
  const double inv_z = 1.0 / p_C.z();
  const Eigen::Vector2d xy(p_C.x() * inv_z, p_C.y() * inv_z);
  Eigen::Matrix2d J_dist;
  const Eigen::Vector2d xy_d = Distort(xy, d_uv_d_p_C != nullptr ? &J_dist : nullptr);
  *uv = Eigen::Vector2d(k_[0] * xy_d.x() + k_[2], k_[1] * xy_d.y() + k_[3]);
  if (d_uv_d_p_C != nullptr) {
    Eigen::Matrix<double, 2, 3> J_norm;
    J_norm << inv_z, 0.0, -xy.x() * inv_z, 0.0, inv_z, -xy.y() * inv_z;
    const Eigen::Matrix2d F = Eigen::Vector2d(k_[0], k_[1]).asDiagonal();
    *d_uv_d_p_C = F * J_dist * J_norm;
  }
  return true;
}

bool PinholeRadtanCamera::Undistort(const Eigen::Vector2d& xy_d, Eigen::Vector2d* xy) const {
  if (!xy_d.allFinite()) return false;
  Eigen::Vector2d x = xy_d;
  for (int it = 0; it < 50; ++it) {
    Eigen::Matrix2d J;
    const Eigen::Vector2d e = Distort(x, &J) - xy_d;
    if (e.norm() < 1e-12) {
      *xy = x;
      return true;
    }
    // A singular Jacobian means the polynomial folds over here: no unique inverse.
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-12)) return false;
    x -= J.inverse() * e;
    if (!x.allFinite()) return false;
  }
  const Eigen::Vector2d e = Distort(x) - xy_d;
  if (e.norm() < 1e-12) {
    *xy = x;
    return true;
  }
  return false;
}

bool PinholeRadtanCamera::Unproject(const Eigen::Vector2d& uv, Eigen::Vector3d* ray_C) const {
  const Eigen::Vector2d xy_d((uv.x() - k_[2]) / k_[0], (uv.y() - k_[3]) / k_[1]);
  Eigen::Vector2d xy;
  if (!Undistort(xy_d, &xy)) return false;
  *ray_C = Eigen::Vector3d(xy.x(), xy.y(), 1.0);
  return true;
}

bool PinholeRadtanCamera::IsInImage(const Eigen::Vector2d& uv, double border) const {
  return uv.x() >= border && uv.y() >= border && uv.x() < width_ - border &&
         uv.y() < height_ - border;
}

}  // namespace vikd
