// DisplacementOracle: the injected error has the stated form (bias, white spread, Gauss-Markov
// correlation and stationary σ), the claimed σ is the configured one, the sequence is fixed by
// the seed, and malformed options are refused.
#include "vikd/estimation/displacement_oracle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace vikd {
namespace {

DisplacementMeasurement NetworkOutput() {
  DisplacementMeasurement m;
  m.d = Eigen::Vector3d(9, 9, 9);  // must be replaced
  m.log_sigma = Eigen::Vector3d(std::log(0.1), std::log(0.2), std::log(0.3));
  return m;
}

TEST(DisplacementOracle, WithoutNoiseTheMeasurementIsTheTruthPlusTheBias) {
  DisplacementOracleOptions o;
  o.enabled = true;
  o.bias_m = Eigen::Vector3d(0.01, -0.02, 0.003);
  DisplacementOracle oracle(o, 20.0);
  const Eigen::Vector3d d_true(0.5, 0.1, -0.02);
  DisplacementMeasurement m = NetworkOutput();
  oracle.Apply(d_true, &m);
  EXPECT_LT((m.d - (d_true + o.bias_m)).norm(), 1e-15);
  // No σ configured: the network's stays.
  EXPECT_LT((m.Sigma() - Eigen::Vector3d(0.1, 0.2, 0.3)).norm(), 1e-12);
}

TEST(DisplacementOracle, ClaimedSigmaIsPerAxisBeforeScalarBeforeTheNetworks) {
  DisplacementOracleOptions o;
  o.enabled = true;
  o.sigma_m = 0.05;
  {
    DisplacementOracle oracle(o, 20.0);
    DisplacementMeasurement m = NetworkOutput();
    oracle.Apply(Eigen::Vector3d::Zero(), &m);
    EXPECT_LT((m.Sigma() - Eigen::Vector3d::Constant(0.05)).norm(), 1e-12);
  }
  o.sigma_xyz_m = Eigen::Vector3d(0.04, 0.03, 0.01);
  DisplacementOracle oracle(o, 20.0);
  DisplacementMeasurement m = NetworkOutput();
  oracle.Apply(Eigen::Vector3d::Zero(), &m);
  EXPECT_LT((m.Sigma() - o.sigma_xyz_m).norm(), 1e-12);
}

// The Gauss-Markov error: stationary σ as stated, lag-one correlation exp(−1/(rate τ)), and
// the white part uncorrelated; 20,000 draws (sampling error of a correlation ≈ 0.01 here).
TEST(DisplacementOracle, CorrelatedErrorHasItsSigmaAndCorrelationTime) {
  DisplacementOracleOptions o;
  o.enabled = true;
  o.correlated_sigma_m = Eigen::Vector3d(0.04, 0.02, 0.0);
  o.white_sigma_m = Eigen::Vector3d(0.0, 0.0, 0.01);
  o.correlation_s = 1.0;
  const double rate = 20.0;
  DisplacementOracle oracle(o, rate);
  const int n = 20000;
  std::vector<Eigen::Vector3d> e(n);
  for (int k = 0; k < n; ++k) {
    DisplacementMeasurement m = NetworkOutput();
    oracle.Apply(Eigen::Vector3d::Zero(), &m);
    e[k] = m.d;
  }
  for (int axis = 0; axis < 3; ++axis) {
    double ss = 0.0, lag1 = 0.0;
    for (int k = 0; k < n; ++k) {
      ss += e[k][axis] * e[k][axis];
      if (k > 0) lag1 += e[k][axis] * e[k - 1][axis];
    }
    const double sigma = std::sqrt(ss / n);
    const double stated = axis < 2 ? o.correlated_sigma_m[axis] : o.white_sigma_m[axis];
    // The correlated series has ~n / (2 rate τ) = 500 independent samples: 3 % on σ.
    EXPECT_NEAR(sigma, stated, 0.1 * stated) << axis;
    const double rho = lag1 / ss;
    EXPECT_NEAR(rho, axis < 2 ? std::exp(-1.0 / (rate * o.correlation_s)) : 0.0, 0.03) << axis;
  }
}

TEST(DisplacementOracle, TheSeedFixesTheSequence) {
  DisplacementOracleOptions o;
  o.enabled = true;
  o.white_sigma_m = Eigen::Vector3d::Constant(0.02);
  o.correlated_sigma_m = Eigen::Vector3d::Constant(0.03);
  DisplacementOracle a(o, 20.0), b(o, 20.0);
  o.seed = 2;
  DisplacementOracle c(o, 20.0);
  DisplacementMeasurement ma = NetworkOutput(), mb = NetworkOutput(), mc = NetworkOutput();
  for (int k = 0; k < 5; ++k) {
    a.Apply(Eigen::Vector3d::Zero(), &ma);
    b.Apply(Eigen::Vector3d::Zero(), &mb);
    c.Apply(Eigen::Vector3d::Zero(), &mc);
  }
  EXPECT_EQ(ma.d, mb.d);
  EXPECT_GT((ma.d - mc.d).norm(), 1e-6);
}

TEST(DisplacementOracle, MalformedOptionsAreRefusedWithAReason) {
  std::string why;
  DisplacementOracleOptions o;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.sigma_xyz_m = Eigen::Vector3d(0.01, 0.0, 0.01);  // partly set
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("sigma_xyz_m"), std::string::npos) << why;
  o.sigma_xyz_m = Eigen::Vector3d::Zero();
  o.correlated_sigma_m.x() = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  o.correlated_sigma_m.x() = 0.0;
  o.correlation_s = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  o.correlation_s = 1.0;
  o.bias_m.y() = std::nan("");
  EXPECT_FALSE(o.IsValid(&why));
}

}  // namespace
}  // namespace vikd
