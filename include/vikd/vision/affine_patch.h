// Affine alignment of an image patch with its reference (Shi and Tomasi's feature monitoring):
// finds the warp w(x) = A x + t and the photometric gain g and bias b that minimise
//   Σ_x (g · I(A x + t) + b − T(x))²
// over the reference patch T (pixels x in [−h, h]², centred on the feature where it was first
// seen), by Gauss-Newton (forward additive) with bilinear sampling. The feature tracker uses it
// to measure each track against its first appearance, so KLT's frame-to-frame drift under
// perspective deformation does not accumulate (docs/vision.md "Affine refinement").
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

namespace vikd {

struct AffineAlignment {
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t = Eigen::Vector2d::Zero();  // the patch centre in the image [px]
  double gain = 1.0, bias = 0.0;
  double rms = 0.0;  // residual RMS at the solution [grey levels]
  int iterations = 0;
  bool converged = false;
};

/// Samples the (2 half + 1)² patch of `image` (CV_32F) centred at uv, row-major. False when it
/// does not fit inside the image.
bool SamplePatch(const cv::Mat& image, const Eigen::Vector2d& uv, int half,
                 std::vector<float>* patch);

/// Refines *alignment (its A, t, gain and bias are the start) of `reference` in `image`, with the
/// image's x and y derivatives `gx`, `gy` (CV_32F, same size). Returns false when a sample leaves
/// the image or the normal equations are singular; *alignment then holds the last iterate.
/// Convergence: a step moving the centre by less than `min_step_px`. `a_prior_weight` (≥ 0)
/// pulls A towards its start with that fraction of the data's mean curvature in A, so directions
/// the patch's texture does not constrain stay put.
bool AlignAffinePatch(const cv::Mat& image, const cv::Mat& gx, const cv::Mat& gy,
                      const std::vector<float>& reference, int half, int max_iterations,
                      double min_step_px, double a_prior_weight, AffineAlignment* alignment);

}  // namespace vikd
