#include "vikd/vision/camera_model.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "vikd/core/error.h"

namespace vikd {
namespace {

// A wide-angle front camera like the simulator's default, with noticeable distortion.
PinholeRadtanCamera MakeCamera() {
  return PinholeRadtanCamera(720, 540, 430.0, 431.5, 361.2, 268.7,
                             Eigen::Vector4d(-0.12, 0.02, 2e-4, -1e-4));
}

// Random point in front of the camera that projects inside the image (rejection sampling).
Eigen::Vector3d RandomVisiblePoint(const PinholeRadtanCamera& cam, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(0.3, 15.0);
  for (;;) {
    const double z = depth(*rng);
    const Eigen::Vector3d p(u(*rng) * 0.9 * z, u(*rng) * 0.7 * z, z);
    Eigen::Vector2d uv;
    if (cam.Project(p, &uv) && cam.IsInImage(uv)) return p;
  }
}

TEST(CameraModelTest, KnownValueWithoutDistortion) {
  const PinholeRadtanCamera cam(640, 480, 500.0, 400.0, 320.0, 240.0, Eigen::Vector4d::Zero());
  Eigen::Vector2d uv;
  ASSERT_TRUE(cam.Project(Eigen::Vector3d(1.0, -0.5, 2.0), &uv));
  EXPECT_NEAR(uv.x(), 320.0 + 500.0 * 0.5, 1e-12);
  EXPECT_NEAR(uv.y(), 240.0 - 400.0 * 0.25, 1e-12);
}

TEST(CameraModelTest, KnownValueWithDistortion) {
  const Eigen::Vector4d d(0.1, -0.05, 0.01, 0.02);
  const PinholeRadtanCamera cam(640, 480, 500.0, 500.0, 320.0, 240.0, d);
  // x = 0.5, y = 0.25: r² = 0.3125, radial = 1 + 0.03125 − 0.0048828125 = 1.0263671875.
  const double x = 0.5, y = 0.25, r2 = 0.3125, radial = 1.0263671875;
  const double xd = x * radial + 2 * 0.01 * x * y + 0.02 * (r2 + 2 * x * x);
  const double yd = y * radial + 0.01 * (r2 + 2 * y * y) + 2 * 0.02 * x * y;
  Eigen::Vector2d uv;
  ASSERT_TRUE(cam.Project(Eigen::Vector3d(1.0, 0.5, 2.0), &uv));
  EXPECT_NEAR(uv.x(), 500.0 * xd + 320.0, 1e-10);
  EXPECT_NEAR(uv.y(), 500.0 * yd + 240.0, 1e-10);
  // Hand-evaluated: xd = 0.5131835938 + 0.0025 + 0.01625 = 0.5319335938.
  EXPECT_NEAR(xd, 0.53193359375, 1e-12);
}

TEST(CameraModelTest, RejectsPointsBehindTheCamera) {
  const PinholeRadtanCamera cam = MakeCamera();
  Eigen::Vector2d uv(7.0, 7.0);
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(0.1, 0.1, -1.0), &uv));
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(0.1, 0.1, 0.0), &uv));
  EXPECT_EQ(uv, Eigen::Vector2d(7.0, 7.0));
}

TEST(CameraModelTest, ProjectJacobianMatchesCentralDifferences) {
  const PinholeRadtanCamera cam = MakeCamera();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d p = RandomVisiblePoint(cam, &rng);
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> J;
    ASSERT_TRUE(cam.Project(p, &uv, &J));
    Eigen::Matrix<double, 2, 3> J_num;
    for (int k = 0; k < 3; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(p[k]));
      Eigen::Vector3d pp = p, pm = p;
      pp[k] += h;
      pm[k] -= h;
      Eigen::Vector2d up, um;
      ASSERT_TRUE(cam.Project(pp, &up));
      ASSERT_TRUE(cam.Project(pm, &um));
      J_num.col(k) = (up - um) / (2.0 * h);
    }
    EXPECT_LT((J - J_num).norm(), 1e-6 * std::max(1.0, J.norm())) << "p = " << p.transpose();
  }
}

TEST(CameraModelTest, ProjectJacobianMatchesAutodiffOfTemplate) {
  const PinholeRadtanCamera cam = MakeCamera();
  using Jet = ceres::Jet<double, 3>;
  std::mt19937 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d p = RandomVisiblePoint(cam, &rng);
    Eigen::Matrix<Jet, 3, 1> pj;
    for (int k = 0; k < 3; ++k) pj[k] = Jet(p[k], k);
    const Eigen::Matrix<Jet, 2, 1> uvj =
        ProjectPinholeRadtan<Jet>(pj, cam.intrinsics().cast<Jet>(), cam.distortion().cast<Jet>());
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> J;
    ASSERT_TRUE(cam.Project(p, &uv, &J));
    for (int r = 0; r < 2; ++r) {
      EXPECT_NEAR(uvj[r].a, uv[r], 1e-9);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(uvj[r].v[c], J(r, c), 1e-9 * (1.0 + J.norm()));
    }
  }
}

TEST(CameraModelTest, DistortJacobianMatchesCentralDifferences) {
  const PinholeRadtanCamera cam = MakeCamera();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.9, 0.9);
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Vector2d xy(u(rng), u(rng) * 0.7);
    Eigen::Matrix2d J;
    cam.Distort(xy, &J);
    Eigen::Matrix2d J_num;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d a = xy, b = xy;
      a[k] += 1e-7;
      b[k] -= 1e-7;
      J_num.col(k) = (cam.Distort(a) - cam.Distort(b)) / 2e-7;
    }
    EXPECT_LT((J - J_num).norm(), 1e-7);
  }
}

TEST(CameraModelTest, ProjectUnprojectRoundTripOverTheWholeImage) {
  const PinholeRadtanCamera cam = MakeCamera();
  double worst_px = 0.0;
  for (double v = 0.0; v < cam.height(); v += 13.5) {
    for (double u = 0.0; u < cam.width(); u += 17.25) {
      Eigen::Vector3d ray;
      ASSERT_TRUE(cam.Unproject(Eigen::Vector2d(u, v), &ray)) << u << "," << v;
      EXPECT_DOUBLE_EQ(ray.z(), 1.0);
      for (double depth : {0.4, 3.0, 12.0}) {
        Eigen::Vector2d uv;
        ASSERT_TRUE(cam.Project(depth * ray, &uv));
        worst_px = std::max(worst_px, (uv - Eigen::Vector2d(u, v)).norm());
      }
    }
  }
  EXPECT_LT(worst_px, 1e-8);
}

TEST(CameraModelTest, UnprojectRecoversTheBearingOfRandomPoints) {
  const PinholeRadtanCamera cam = MakeCamera();
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d p = RandomVisiblePoint(cam, &rng);
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam.Project(p, &uv));
    Eigen::Vector3d ray;
    ASSERT_TRUE(cam.Unproject(uv, &ray));
    EXPECT_LT((ray - p / p.z()).norm(), 1e-10);
  }
}

TEST(CameraModelTest, UndistortFailsWhereThePolynomialFoldsOver) {
  // k1 < 0 alone: x_d = x (1 + k1 x²) peaks at x = 1/sqrt(−3 k1); larger x_d has no inverse.
  const PinholeRadtanCamera cam(640, 480, 500, 500, 320, 240, Eigen::Vector4d(-0.3, 0, 0, 0));
  const double x_peak = 1.0 / std::sqrt(0.9);
  const double xd_peak = x_peak * (1.0 - 0.3 * x_peak * x_peak);
  Eigen::Vector2d xy;
  EXPECT_TRUE(cam.Undistort(Eigen::Vector2d(0.9 * xd_peak, 0.0), &xy));
  EXPECT_FALSE(cam.Undistort(Eigen::Vector2d(1.05 * xd_peak, 0.0), &xy));
}

TEST(CameraModelTest, IsInImageBounds) {
  const PinholeRadtanCamera cam = MakeCamera();
  EXPECT_TRUE(cam.IsInImage(Eigen::Vector2d(0.0, 0.0)));
  EXPECT_TRUE(cam.IsInImage(Eigen::Vector2d(719.9, 539.9)));
  EXPECT_FALSE(cam.IsInImage(Eigen::Vector2d(720.0, 100.0)));
  EXPECT_FALSE(cam.IsInImage(Eigen::Vector2d(-0.1, 100.0)));
  EXPECT_FALSE(cam.IsInImage(Eigen::Vector2d(5.0, 100.0), 10.0));
}

TEST(CameraModelTest, FromCalibrationAndRejectsBadCalibrations) {
  CameraCalibration c;
  c.width = 720;
  c.height = 540;
  c.fx = 430;
  c.fy = 430;
  c.cx = 360;
  c.cy = 270;
  c.distortion = Eigen::Vector4d(-0.1, 0.01, 0, 0);
  const PinholeRadtanCamera cam(c);
  EXPECT_EQ(cam.width(), 720);
  EXPECT_EQ(cam.distortion(), c.distortion);
  std::string why;
  EXPECT_TRUE(PinholeRadtanCamera::IsValidCalibration(c, &why));

  CameraCalibration bad = c;
  bad.model = "equidistant";
  EXPECT_FALSE(PinholeRadtanCamera::IsValidCalibration(bad, &why));
  EXPECT_NE(why.find("model"), std::string::npos);
  EXPECT_THROW(PinholeRadtanCamera{bad}, InputError);
  bad = c;
  bad.fx = -1;
  EXPECT_FALSE(PinholeRadtanCamera::IsValidCalibration(bad, &why));
  EXPECT_NE(why.find("intrinsics"), std::string::npos);
  bad = c;
  bad.width = 0;
  EXPECT_FALSE(PinholeRadtanCamera::IsValidCalibration(bad, &why));
  bad = c;
  bad.distortion[1] = std::nan("");
  EXPECT_FALSE(PinholeRadtanCamera::IsValidCalibration(bad, &why));
  bad = c;
  bad.model = "pinhole";
  EXPECT_FALSE(PinholeRadtanCamera::IsValidCalibration(bad, &why));
  bad.distortion.setZero();
  EXPECT_TRUE(PinholeRadtanCamera::IsValidCalibration(bad, &why));
}

}  // namespace
}  // namespace vikd
