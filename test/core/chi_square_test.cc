#include "vikd/core/chi_square.h"

#include <gtest/gtest.h>

#include <cmath>

namespace vikd {
namespace {

// Quantiles from the standard tables (χ² critical values).
TEST(ChiSquare, QuantilesMatchTables) {
  EXPECT_NEAR(ChiSquareQuantile(0.99, 1), 6.634897, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 2), 9.210340, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 3), 11.344867, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(0.95, 3), 7.814728, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(0.99, 6), 16.811894, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(0.5, 1), 0.454936, 1e-5);
  EXPECT_NEAR(ChiSquareQuantile(0.999, 15), 37.697298, 1e-4);
  EXPECT_NEAR(ChiSquareQuantile(0.0, 3), 0.0, 1e-9);
}

// Closed forms for 1, 2 and 3 degrees of freedom, on both sides of the series/fraction switch.
TEST(ChiSquare, CdfMatchesClosedForms) {
  for (double x : {0.01, 0.5, 1.0, 2.9, 3.1, 7.0, 20.0, 60.0}) {
    EXPECT_NEAR(ChiSquareCdf(x, 1), std::erf(std::sqrt(x / 2)), 1e-13) << x;
    EXPECT_NEAR(ChiSquareCdf(x, 2), 1 - std::exp(-x / 2), 1e-13) << x;
    EXPECT_NEAR(ChiSquareCdf(x, 3),
                std::erf(std::sqrt(x / 2)) - std::sqrt(2 * x / M_PI) * std::exp(-x / 2), 1e-13)
        << x;
  }
  EXPECT_EQ(ChiSquareCdf(0.0, 4), 0.0);
  EXPECT_EQ(ChiSquareCdf(-1.0, 4), 0.0);
}

TEST(ChiSquare, QuantileInvertsCdf) {
  for (int dof = 1; dof <= 12; ++dof) {
    for (double p : {0.01, 0.3, 0.6827, 0.95, 0.999}) {
      EXPECT_NEAR(ChiSquareCdf(ChiSquareQuantile(p, dof), dof), p, 1e-10) << dof << " " << p;
    }
  }
}

}  // namespace
}  // namespace vikd
