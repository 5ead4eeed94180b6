// SupernodalCholesky against a dense LLᵀ on random sparse SPD matrices: a window-like banded
// pattern with node-skipping couplings (the FG-IKD shape, supernodes of several widths), random
// patterns, refactorization with new values, and failure on indefinite input.
#include "vikd/optimization/supernodal_cholesky.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/SparseCore>
#include <random>
#include <set>

namespace vikd {
namespace {

// Upper-triangular CSC with full diagonal "units" (rows below the diagonal inside a unit are
// stored too, as GaussNewtonWindowSolver does, and must be ignored).
Eigen::SparseMatrix<double> UpperWithUnits(const Eigen::MatrixXd& dense, int unit) {
  const int n = static_cast<int>(dense.rows());
  std::vector<Eigen::Triplet<double>> t;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const bool same_unit = i / unit == j / unit;
      if ((i <= j && dense(i, j) != 0.0) || same_unit) t.emplace_back(i, j, dense(i, j));
    }
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  return A;
}

// Σ JᵀJ + λI over random sparse "factors" touching `blocks_per_factor` units each.
Eigen::MatrixXd RandomSpd(int units, int unit, const std::vector<std::vector<int>>& factors,
                          std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = units * unit;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (const auto& f : factors) {
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(unit * 2, n);
    for (int u : f) {
      for (int r = 0; r < J.rows(); ++r) {
        for (int c = 0; c < unit; ++c) J(r, u * unit + c) = g(rng);
      }
    }
    H += J.transpose() * J;
  }
  H += 0.1 * Eigen::MatrixXd::Identity(n, n);
  return H;
}

void ExpectSolvesLikeDense(const Eigen::MatrixXd& H, int unit) {
  const Eigen::SparseMatrix<double> A = UpperWithUnits(H, unit);
  SupernodalCholesky chol;
  chol.Analyze(A);
  ASSERT_TRUE(chol.Factorize(A));
  std::mt19937 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::VectorXd b(H.rows());
  for (int i = 0; i < b.size(); ++i) b[i] = g(rng);
  Eigen::VectorXd x = b;
  chol.SolveInPlace(&x);
  const Eigen::VectorXd x_dense = H.llt().solve(b);
  EXPECT_LT((x - x_dense).norm(), 1e-9 * (1.0 + x_dense.norm()));
  EXPECT_LT((H * x - b).norm(), 1e-9 * (1.0 + b.norm()));
}

TEST(SupernodalCholesky, WindowPatternWithSkipCouplings) {
  // 60 nodes of 6 units of 3 (pose p/θ, velocity, two bias halves, leg bias); chain factors
  // between consecutive nodes and skip factors p_j–(p_i, θ_i) 20 nodes apart.
  std::mt19937 rng(4);
  const int nodes = 60, per = 6;
  std::vector<std::vector<int>> factors;
  for (int i = 0; i + 1 < nodes; ++i) {
    std::vector<int> f;
    for (int u = 0; u < per; ++u) f.push_back(i * per + u), f.push_back((i + 1) * per + u);
    factors.push_back(f);
  }
  for (int j = 20; j < nodes; ++j) factors.push_back({(j - 20) * per, (j - 20) * per + 1, j * per});
  const Eigen::MatrixXd H = RandomSpd(nodes * per, 3, factors, rng);
  ExpectSolvesLikeDense(H, 3);
  SupernodalCholesky chol;
  const Eigen::SparseMatrix<double> A = UpperWithUnits(H, 3);
  chol.Analyze(A);
  EXPECT_LT(chol.num_supernodes(), nodes * per);  // units merge into wider supernodes
}

TEST(SupernodalCholesky, RandomPatterns) {
  for (uint32_t seed = 0; seed < 20; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> pick(0, 39);
    std::vector<std::vector<int>> factors;
    for (int f = 0; f < 50; ++f) {
      std::set<int> u{pick(rng), pick(rng)};
      if (f % 3 == 0) u.insert(pick(rng));
      factors.emplace_back(u.begin(), u.end());
    }
    const int unit = 1 + static_cast<int>(seed % 3);
    ExpectSolvesLikeDense(RandomSpd(40, unit, factors, rng), unit);
  }
}

TEST(SupernodalCholesky, RefactorsWithNewValuesAndRejectsIndefinite) {
  std::mt19937 rng(9);
  std::vector<std::vector<int>> factors;
  for (int i = 0; i + 1 < 30; ++i) factors.push_back({i, i + 1});
  const Eigen::MatrixXd H1 = RandomSpd(30, 3, factors, rng);
  const Eigen::MatrixXd H2 = RandomSpd(30, 3, factors, rng);
  SupernodalCholesky chol;
  Eigen::SparseMatrix<double> A = UpperWithUnits(H1, 3);
  chol.Analyze(A);
  ASSERT_TRUE(chol.Factorize(A));
  A = UpperWithUnits(H2, 3);  // same pattern, new values
  ASSERT_TRUE(chol.Factorize(A));
  Eigen::VectorXd b = Eigen::VectorXd::Ones(90), x = b;
  chol.SolveInPlace(&x);
  EXPECT_LT((H2 * x - b).norm(), 1e-9 * b.norm());
  // Indefinite: flip one diagonal entry far negative.
  Eigen::MatrixXd H3 = H2;
  H3(40, 40) = -100.0;
  A = UpperWithUnits(H3, 3);
  EXPECT_FALSE(chol.Factorize(A));
}

}  // namespace
}  // namespace vikd
