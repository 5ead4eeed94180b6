#include "vikd/vision/affine_patch.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace vikd {
namespace {

// A smooth texture with structure in every direction (a corner-like blob pattern).
double Texture(const Eigen::Vector2d& x) {
  return 120.0 + 40.0 * std::sin(0.45 * x.x() + 0.2 * x.y()) +
         35.0 * std::cos(0.3 * x.y() - 0.15 * x.x()) +
         50.0 * std::exp(-((x - Eigen::Vector2d(1.5, -1.0)).squaredNorm()) / 8.0);
}

struct Scene {
  cv::Mat image, gx, gy;
  std::vector<float> reference;
};

// The image shows the texture through x_image = A x + t (times gain, plus bias).
Scene Make(const Eigen::Matrix2d& A, const Eigen::Vector2d& t, double gain = 1.0,
           double bias = 0.0) {
  Scene s;
  s.image = cv::Mat(120, 160, CV_32F);
  const Eigen::Matrix2d A_inv = A.inverse();
  for (int v = 0; v < s.image.rows; ++v) {
    for (int u = 0; u < s.image.cols; ++u) {
      s.image.at<float>(v, u) =
          static_cast<float>(gain * Texture(A_inv * (Eigen::Vector2d(u, v) - t)) + bias);
    }
  }
  cv::Sobel(s.image, s.gx, CV_32F, 1, 0, 1, 0.5, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(s.image, s.gy, CV_32F, 0, 1, 1, 0.5, 0.0, cv::BORDER_REPLICATE);
  const int half = 7;
  for (int r = -half; r <= half; ++r) {
    for (int c = -half; c <= half; ++c) {
      s.reference.push_back(static_cast<float>(Texture(Eigen::Vector2d(c, r))));
    }
  }
  return s;
}

TEST(AffinePatch, RecoversAKnownWarpAndPhotometricChange) {
  Eigen::Matrix2d A;
  A << 1.12, 0.15, -0.08, 0.93;
  const Eigen::Vector2d t(80.3, 60.6);
  const Scene s = Make(A, t, 0.9, 12.0);
  AffineAlignment a;
  a.t = t + Eigen::Vector2d(0.8, -0.6);  // KLT's guess, A unknown
  ASSERT_TRUE(AlignAffinePatch(s.image, s.gx, s.gy, s.reference, 7, 30, 1e-4, 0.0, &a));
  EXPECT_TRUE(a.converged);
  // Bilinear sampling and central differences of a smooth texture: accurate to a few
  // hundredths of a pixel.
  EXPECT_LT((a.t - t).norm(), 0.03);
  EXPECT_LT((a.A - A).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_NEAR(a.gain, 1.0 / 0.9, 0.02);
  EXPECT_LT(a.rms, 1.0);
}

TEST(AffinePatch, ThePriorHoldsTheWarpWhereTheTextureDoesNotConstrainIt) {
  // An isotropic blob: its position is well defined, a rotation of the patch is not seen.
  cv::Mat image(60, 60, CV_32F), gx, gy;
  const Eigen::Vector2d centre(30.4, 29.7);
  auto blob = [](const Eigen::Vector2d& x) {
    return 40.0 + 150.0 * std::exp(-x.squaredNorm() / 12.0);
  };
  for (int v = 0; v < 60; ++v) {
    for (int u = 0; u < 60; ++u) {
      image.at<float>(v, u) = static_cast<float>(blob(Eigen::Vector2d(u, v) - centre));
    }
  }
  cv::Sobel(image, gx, CV_32F, 1, 0, 1, 0.5, 0.0, cv::BORDER_REPLICATE);
  cv::Sobel(image, gy, CV_32F, 0, 1, 1, 0.5, 0.0, cv::BORDER_REPLICATE);
  std::vector<float> reference;
  for (int r = -7; r <= 7; ++r) {
    for (int c = -7; c <= 7; ++c)
      reference.push_back(static_cast<float>(blob(Eigen::Vector2d(c, r))));
  }
  AffineAlignment a;
  a.t = centre + Eigen::Vector2d(0.5, 0.4);
  ASSERT_TRUE(AlignAffinePatch(image, gx, gy, reference, 7, 30, 1e-4, 0.1, &a));
  EXPECT_TRUE(a.converged);
  EXPECT_LT((a.t - centre).norm(), 0.02);
  EXPECT_LT((a.A - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff(), 0.02);
}

TEST(AffinePatch, PatchesOutsideTheImageAreRejected) {
  const Scene s = Make(Eigen::Matrix2d::Identity(), Eigen::Vector2d(80.0, 60.0));
  std::vector<float> patch;
  EXPECT_TRUE(SamplePatch(s.image, Eigen::Vector2d(80.0, 60.0), 7, &patch));
  EXPECT_EQ(patch.size(), 225u);
  EXPECT_NEAR(patch[7 * 15 + 7], Texture(Eigen::Vector2d::Zero()), 1e-3);
  EXPECT_FALSE(SamplePatch(s.image, Eigen::Vector2d(3.0, 60.0), 7, &patch));
  AffineAlignment a;
  a.t = Eigen::Vector2d(155.0, 60.0);
  EXPECT_FALSE(AlignAffinePatch(s.image, s.gx, s.gy, s.reference, 7, 10, 1e-3, 0.0, &a));
}

}  // namespace
}  // namespace vikd
