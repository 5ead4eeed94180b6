// BlockSpec: what every layer needs to know about a parameter block — its stored (ambient) and
// tangent sizes and its manifold — with the one Plus/Minus that the window problem, the solvers,
// the marginalization prior and the estimators share.
//
// Two manifolds exist: Euclidean (ambient = tangent, x ⊞ δ = x + δ) and the pose
// (p, q) ∈ R³ × S³ stored as [p_x p_y p_z q_x q_y q_z q_w] with the right perturbation of
// docs/conventions.md (PoseManifold). A new block type (a landmark, a clone) is a BlockSpec; no
// layer has a special case for it.
#pragma once

#include <string>

namespace vikd {

enum class BlockManifold { kEuclidean, kPose };

struct BlockSpec {
  int ambient_size = 0;
  int tangent_size = 0;
  BlockManifold manifold = BlockManifold::kEuclidean;

  static BlockSpec Euclidean(int size) { return {size, size, BlockManifold::kEuclidean}; }
  static BlockSpec Pose() { return {7, 6, BlockManifold::kPose}; }

  /// Sizes consistent with the manifold (pose 7/6; Euclidean equal and positive).
  bool IsValid(std::string* why) const;
  bool operator==(const BlockSpec& o) const {
    return ambient_size == o.ambient_size && tangent_size == o.tangent_size &&
           manifold == o.manifold;
  }

  /// x ⊞ δ (δ in tangent coordinates). False on numerical failure.
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const;
  /// J_t = J_a · ∂(x ⊞ δ)/∂δ at δ = 0: the Jacobian of a function of the block in tangent
  /// coordinates from the one in stored coordinates (both `rows` × size, row-major). For a
  /// Euclidean block it is J_a itself (callers may use J_a in place).
  bool TangentJacobian(const double* x, const double* J_ambient, int rows, double* J_tangent) const;
  /// y ⊟ x, and optionally ∂(y ⊟ x)/∂y (tangent × ambient, row-major). False on failure.
  bool Minus(const double* y, const double* x, double* y_minus_x,
             double* jacobian_row_major = nullptr) const;
};

}  // namespace vikd
