#include "vikd/factors/leg_bias_random_walk_factor.h"

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <utility>

#include "vikd/core/error.h"

namespace vikd {

LegBiasRandomWalkFactor::LegBiasRandomWalkFactor(double leg_bias_random_walk, double dt_s)
    : LegBiasRandomWalkFactor(Eigen::Vector3d::Constant(leg_bias_random_walk), dt_s) {}

LegBiasRandomWalkFactor::LegBiasRandomWalkFactor(const Eigen::Vector3d& leg_bias_random_walk,
                                                 double dt_s) {
  for (const auto& [field, value] :
       {std::pair<const char*, double>{"leg_bias_random_walk", leg_bias_random_walk.minCoeff()},
        std::pair<const char*, double>{"leg_bias_random_walk", leg_bias_random_walk.maxCoeff()},
        std::pair<const char*, double>{"dt_s", dt_s}}) {
    if (!std::isfinite(value) || value <= 0.0) {
      throw InputError("LegBiasRandomWalkFactor", 0, field,
                       "expected a finite number > 0, got " + std::to_string(value));
    }
  }
  w_ = leg_bias_random_walk.cwiseInverse() / std::sqrt(dt_s);
}

bool LegBiasRandomWalkFactor::Evaluate(double const* const* parameters, double* residuals,
                                       double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> b_i(parameters[0]);
  const Eigen::Map<const Eigen::Vector3d> b_j(parameters[1]);
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = w_.cwiseProduct(b_j - b_i);
  if (!r.allFinite()) return false;
  if (jacobians == nullptr) return true;
  for (int k = 0; k < 2; ++k) {
    if (jacobians[k] == nullptr) continue;
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[k]);
    J = (k == 0 ? -w_ : w_).asDiagonal();
  }
  return true;
}

}  // namespace vikd
