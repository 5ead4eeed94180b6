// DisplacementOracle: the learned displacement replaced by the truth plus injected error of a
// chosen kind, to separate the estimator's integration from the network (docs/learning.md §13)
// and to measure how accurate a network would have to be (§18). Shared by the smoother's
// DisplacementPlugin and the filter's EkfDisplacementUpdater, so both see the same error
// process for the same options and seed.
//
// Per axis of the heading frame, at each measurement k (spaced 1 / rate_hz):
//   d̂_k = d_true,k + w_k + c_k + b,   w_k ~ N(0, white²),
//   c_k = a c_{k−1} + √(1 − a²) n_k,  n_k ~ N(0, correlated²),  a = exp(−1 / (rate · τ))
// (first-order Gauss-Markov with stationary σ `correlated_sigma_m` and correlation time τ),
// b a constant bias. The claimed σ is the network's unless `sigma_m` or `sigma_xyz_m` sets it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>

#include "vikd/learning/displacement_measurement.h"

namespace vikd {

struct DisplacementOracleOptions {
  bool enabled = false;
  /// Per axis of the heading frame [m]: independent per measurement, and first-order
  /// Gauss-Markov over measurement times (stationary σ) with correlation time correlation_s.
  Eigen::Vector3d white_sigma_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d correlated_sigma_m = Eigen::Vector3d::Zero();
  double correlation_s = 1.0;
  Eigen::Vector3d bias_m = Eigen::Vector3d::Zero();  // constant, heading frame
  /// σ the measurement claims [m] (before any inflation): per axis when all three of
  /// sigma_xyz_m are > 0, else sigma_m on every axis when > 0, else the network's σ.
  double sigma_m = 0.0;
  Eigen::Vector3d sigma_xyz_m = Eigen::Vector3d::Zero();
  uint64_t seed = 1;
  bool IsValid(std::string* why) const;
};

class DisplacementOracle {
 public:
  /// `rate_hz`: measurements per second (sets the Gauss-Markov step). CHECKs valid options.
  DisplacementOracle(const DisplacementOracleOptions& options, double rate_hz);
  bool enabled() const { return options_.enabled; }
  /// Replaces m->d by d_true plus the next error sample, and m->log_sigma by the claimed σ
  /// where the options set one.
  void Apply(const Eigen::Vector3d& d_true, DisplacementMeasurement* m);

 private:
  DisplacementOracleOptions options_;
  double a_ = 0.0;  // Gauss-Markov coefficient per measurement
  std::mt19937_64 rng_;
  Eigen::Vector3d correlated_ = Eigen::Vector3d::Zero();
};

}  // namespace vikd
