// TangentSparsity: optional interface of a cost function whose Jacobian has structurally zero
// columns, i.e. tangent coordinates of a parameter block that the residual never depends on.
//
// The smoother's own solver (estimation/window_solver.h) lays the window Hessian out in units
// (a pose is two units: position and rotation) and drops the couplings of unused units from
// the sparsity pattern. That matters for skip factors: the learned displacement depends on
// pose_j's position only, so with the mask its 20-node span couples 3 coordinates per pose
// instead of 6, and the sparse factorization does less fill-in (docs/estimation.md, "Solver").
//
// A mask must be a promise for every input, not an observation at one point: a declared-unused
// coordinate whose Jacobian column is nonzero would silently lose information. Each factor's
// Jacobian test checks its mask against the columns it actually returns.
#pragma once

#include <cstdint>

namespace vikd {

class TangentSparsity {
 public:
  virtual ~TangentSparsity() = default;
  /// Bit k set: tangent coordinate k of parameter block `block` may have a nonzero Jacobian
  /// column. Bits beyond the block's tangent size are ignored.
  virtual uint32_t UsedTangentMask(int block) const = 0;
};

/// Every coordinate of a block of tangent size n (n ≤ 32).
constexpr uint32_t AllTangentCoordinates(int n) { return n >= 32 ? 0xffffffffu : ((1u << n) - 1u); }
/// A pose block's position coordinates (tangent 0..2 of PoseManifold).
constexpr uint32_t kPosePositionMask = 0x7u;

}  // namespace vikd
