// Numeric refactorization of a fixed-lag window Hessian, the step GaussNewtonWindowSolver repeats
// every update with a cached analysis: SupernodalCholesky against Eigen's SimplicialLDLT on the
// same AMD-ordered pattern. The pattern is the FG-IKD window's shape: 100 nodes of 6 units of 3
// (pose position and rotation, velocity, two IMU-bias halves, leg bias), chain factors between
// neighbours, and skip factors from (p_i, θ_i) to p_{i+span} (span 0: FG-IK).
#include <benchmark/benchmark.h>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <random>
#include <vector>

#include "vikd/optimization/supernodal_cholesky.h"

namespace vikd {
namespace {

// Upper-triangular CSC (full diagonal units) of Σ JᵀJ + λI over the window's factors, with its
// units ordered by AMD as the solver does.
Eigen::SparseMatrix<double> WindowHessian(int span) {
  const int nodes = 100, per = 6, unit = 3, nu = nodes * per;
  std::vector<std::vector<int>> factors;
  for (int i = 0; i + 1 < nodes; ++i) {
    std::vector<int> f;
    for (int u = 0; u < per; ++u) f.push_back(i * per + u), f.push_back((i + 1) * per + u);
    factors.push_back(f);
  }
  if (span > 0) {
    for (int j = span; j < nodes; ++j) {
      factors.push_back({(j - span) * per, (j - span) * per + 1, j * per});
    }
  }
  // Unit-level AMD.
  std::vector<Eigen::Triplet<int>> pt;
  for (const auto& f : factors) {
    for (int a : f) {
      for (int b : f) pt.emplace_back(a, b, 1);
    }
  }
  Eigen::SparseMatrix<int> pattern(nu, nu);
  pattern.setFromTriplets(pt.begin(), pt.end());
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
  Eigen::AMDOrdering<int>()(pattern, perm);
  std::vector<int> pos(nu);
  for (int k = 0; k < nu; ++k) pos[perm.indices()[k]] = k;
  // Values: random Jacobians per factor.
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Eigen::Triplet<double>> t;
  for (const auto& f : factors) {
    const int cols = static_cast<int>(f.size()) * unit;
    Eigen::MatrixXd J(2 * unit, cols);
    for (int i = 0; i < J.size(); ++i) J.data()[i] = g(rng);
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    for (size_t a = 0; a < f.size(); ++a) {
      for (size_t b = 0; b < f.size(); ++b) {
        for (int i = 0; i < unit; ++i) {
          for (int j = 0; j < unit; ++j) {
            const int r = pos[f[a]] * unit + i, c = pos[f[b]] * unit + j;
            if (r <= c || pos[f[a]] == pos[f[b]]) {
              t.emplace_back(r, c,
                             JtJ(static_cast<int>(a) * unit + i, static_cast<int>(b) * unit + j));
            }
          }
        }
      }
    }
  }
  const int n = nu * unit;
  for (int i = 0; i < n; ++i) t.emplace_back(i, i, 1.0);
  Eigen::SparseMatrix<double> H(n, n);
  H.setFromTriplets(t.begin(), t.end());
  H.makeCompressed();
  return H;
}

void BM_SupernodalRefactor(benchmark::State& state) {
  const Eigen::SparseMatrix<double> H = WindowHessian(static_cast<int>(state.range(0)));
  SupernodalCholesky chol;
  chol.Analyze(H);
  for (auto _ : state) {
    if (!chol.Factorize(H)) state.SkipWithError("not positive definite");
  }
  state.counters["nnz_L"] = static_cast<double>(chol.factor_nonzeros());
  state.counters["supernodes"] = chol.num_supernodes();
}
BENCHMARK(BM_SupernodalRefactor)->Arg(0)->Arg(20)->Unit(benchmark::kMillisecond);

// The analysis the solver redoes when the window's structure changes (while the window fills).
void BM_SupernodalAnalyze(benchmark::State& state) {
  const Eigen::SparseMatrix<double> H = WindowHessian(static_cast<int>(state.range(0)));
  SupernodalCholesky chol;
  for (auto _ : state) chol.Analyze(H);
}
BENCHMARK(BM_SupernodalAnalyze)->Arg(0)->Arg(20)->Unit(benchmark::kMillisecond);

void BM_SimplicialRefactor(benchmark::State& state) {
  const Eigen::SparseMatrix<double> H = WindowHessian(static_cast<int>(state.range(0)));
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>>
      ldlt;
  ldlt.analyzePattern(H);
  for (auto _ : state) {
    ldlt.factorize(H);
    if (ldlt.info() != Eigen::Success) state.SkipWithError("factorization failed");
  }
  state.counters["nnz_L"] =
      static_cast<double>(ldlt.matrixL().nestedExpression().nonZeros() + H.rows());
}
BENCHMARK(BM_SimplicialRefactor)->Arg(0)->Arg(20)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vikd
