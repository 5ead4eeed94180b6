#include "vikd/estimation/displacement_oracle.h"

#include <glog/logging.h>

#include <cmath>

namespace vikd {

bool DisplacementOracleOptions::IsValid(std::string* why) const {
  if (!white_sigma_m.allFinite() || !correlated_sigma_m.allFinite() ||
      (white_sigma_m.array() < 0).any() || (correlated_sigma_m.array() < 0).any()) {
    if (why) *why = "oracle noise sigmas must be finite and >= 0";
    return false;
  }
  if (!(correlation_s > 0 && std::isfinite(correlation_s))) {
    if (why) *why = "oracle correlation_s must be finite and > 0";
    return false;
  }
  if (!(sigma_m >= 0 && std::isfinite(sigma_m))) {
    if (why) *why = "oracle sigma_m must be finite and >= 0";
    return false;
  }
  // Either unset (all zero) or a σ on every axis: a partly set vector is a typo, not a choice.
  const bool xyz_unset = (sigma_xyz_m.array() == 0).all();
  if (!sigma_xyz_m.allFinite() || (!xyz_unset && !(sigma_xyz_m.array() > 0).all())) {
    if (why) *why = "oracle sigma_xyz_m must be all 0 (unset) or finite and > 0 on every axis";
    return false;
  }
  if (!bias_m.allFinite()) {
    if (why) *why = "oracle bias must be finite";
    return false;
  }
  return true;
}

DisplacementOracle::DisplacementOracle(const DisplacementOracleOptions& options, double rate_hz)
    : options_(options), rng_(options.seed) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  CHECK_GT(rate_hz, 0.0);
  a_ = std::exp(-1.0 / (rate_hz * options_.correlation_s));
}

void DisplacementOracle::Apply(const Eigen::Vector3d& d_true, DisplacementMeasurement* m) {
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::Vector3d white;
  for (int k = 0; k < 3; ++k) {
    correlated_[k] =
        a_ * correlated_[k] + std::sqrt(1 - a_ * a_) * options_.correlated_sigma_m[k] * n01(rng_);
    white[k] = options_.white_sigma_m[k] * n01(rng_);
  }
  m->d = d_true + white + correlated_ + options_.bias_m;
  if ((options_.sigma_xyz_m.array() > 0).all()) {
    m->log_sigma = options_.sigma_xyz_m.array().log().matrix();
  } else if (options_.sigma_m > 0) {
    m->log_sigma.setConstant(std::log(options_.sigma_m));
  }
}

}  // namespace vikd
