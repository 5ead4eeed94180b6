#include "vikd/core/block_spec.h"

#include <Eigen/Core>
#include <algorithm>

#include "vikd/core/pose_manifold.h"

namespace vikd {

bool BlockSpec::IsValid(std::string* why) const {
  auto fail = [&](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  if (manifold == BlockManifold::kPose && (ambient_size != 7 || tangent_size != 6)) {
    return fail("a pose block has ambient size 7 and tangent size 6");
  }
  if (manifold == BlockManifold::kEuclidean &&
      (ambient_size <= 0 || tangent_size != ambient_size)) {
    return fail("a Euclidean block has equal, positive ambient and tangent sizes");
  }
  return true;
}

bool BlockSpec::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  if (manifold == BlockManifold::kPose) return PoseManifold().Plus(x, delta, x_plus_delta);
  for (int i = 0; i < ambient_size; ++i) x_plus_delta[i] = x[i] + delta[i];
  return true;
}

bool BlockSpec::TangentJacobian(const double* x, const double* J_ambient, int rows,
                                double* J_tangent) const {
  if (manifold == BlockManifold::kEuclidean) {
    std::copy(J_ambient, J_ambient + rows * ambient_size, J_tangent);
    return true;
  }
  // For a pose the Plus Jacobian is diag(I₃, Q(q)), Q 4×3: the position columns are the stored
  // ones and the rotation columns are J_q · Q.
  using Pose7 = Eigen::Matrix<double, Eigen::Dynamic, 7, Eigen::RowMajor>;
  using Pose6 = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
  if (!PoseManifold().PlusJacobian(x, P.data())) return false;
  const Eigen::Matrix<double, 4, 3> Q = P.bottomRightCorner<4, 3>();
  Eigen::Map<const Pose7> Ja(J_ambient, rows, 7);
  Eigen::Map<Pose6> Jt(J_tangent, rows, 6);
  Jt.leftCols<3>() = Ja.leftCols<3>();
  Jt.rightCols<3>() = Ja.rightCols<4>().lazyProduct(Q);
  return true;
}

bool BlockSpec::Minus(const double* y, const double* x, double* y_minus_x,
                      double* jacobian_row_major) const {
  if (manifold == BlockManifold::kPose) {
    if (!PoseManifold().Minus(y, x, y_minus_x)) return false;
    return jacobian_row_major == nullptr || PoseManifold::MinusJacobianAt(y, x, jacobian_row_major);
  }
  for (int i = 0; i < ambient_size; ++i) y_minus_x[i] = y[i] - x[i];
  if (jacobian_row_major != nullptr) {
    Eigen::Map<Eigen::MatrixXd>(jacobian_row_major, tangent_size, ambient_size).setIdentity();
  }
  return true;
}

}  // namespace vikd
