// Marginalization is exact for linear-Gaussian problems: a fixed-lag smoother over a linear chain
// (with node-skipping factors, as the learned displacements) must reproduce the full-batch
// solution of the same measurements for every node still in the window.
#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <random>

#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"
#include "vikd/factors/displacement_factor.h"
#include "vikd/factors/marginalization_prior_factor.h"
#include "vikd/optimization/marginalizer.h"
#include "vikd/optimization/window_problem.h"

namespace vikd {
namespace {

constexpr int kDim = 2;

// r = W (A x_a + B x_b − z), or W (A x_a − z) for a unary factor.
class LinearFactor : public ceres::CostFunction {
 public:
  LinearFactor(Eigen::Matrix2d A, Eigen::Matrix2d B, Eigen::Vector2d z, Eigen::Matrix2d W,
               bool binary)
      : A_(A), B_(B), z_(z), W_(W), binary_(binary) {
    set_num_residuals(kDim);
    mutable_parameter_block_sizes()->push_back(kDim);
    if (binary) mutable_parameter_block_sizes()->push_back(kDim);
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    Eigen::Vector2d e = A_ * Eigen::Map<const Eigen::Vector2d>(p[0]) - z_;
    if (binary_) e += B_ * Eigen::Map<const Eigen::Vector2d>(p[1]);
    Eigen::Map<Eigen::Vector2d> res(r);
    res = W_ * e;
    using Mat = Eigen::Matrix<double, 2, 2, Eigen::RowMajor>;
    if (J != nullptr && J[0] != nullptr) {
      Eigen::Map<Mat> JA(J[0]);
      JA = W_ * A_;
    }
    if (J != nullptr && binary_ && J[1] != nullptr) {
      Eigen::Map<Mat> JB(J[1]);
      JB = W_ * B_;
    }
    return true;
  }

 private:
  Eigen::Matrix2d A_, B_;
  Eigen::Vector2d z_;
  Eigen::Matrix2d W_;
  bool binary_;
};

struct Measurement {
  int a, b;  // b < 0: unary
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero(), B = Eigen::Matrix2d::Zero(),
                  W = Eigen::Matrix2d::Zero();
  Eigen::Vector2d z;
};

std::vector<std::vector<Measurement>> MakeChain(int num_nodes, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  auto rand2 = [&] { return Eigen::Vector2d(n(rng), n(rng)); };
  auto rand22 = [&] {
    Eigen::Matrix2d M;
    M << n(rng), n(rng), n(rng), n(rng);
    return M;
  };
  // measurements_by_node[k]: the factors that become available when node k is added.
  std::vector<std::vector<Measurement>> by_node(num_nodes);
  by_node[0].push_back({0, -1, Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Zero(),
                        3 * Eigen::Matrix2d::Identity(), rand2()});
  for (int k = 1; k < num_nodes; ++k) {
    Measurement odo{k - 1,
                    k,
                    -Eigen::Matrix2d::Identity() + 0.1 * rand22(),
                    Eigen::Matrix2d::Identity(),
                    Eigen::Matrix2d::Identity() + 0.05 * rand22(),
                    rand2()};
    by_node[k].push_back(odo);
    if (k % 3 == 0) {
      by_node[k].push_back({k, -1, Eigen::Matrix2d::Identity() + 0.1 * rand22(),
                            Eigen::Matrix2d::Zero(), 0.5 * Eigen::Matrix2d::Identity(), rand2()});
    }
    if (k >= 5) {  // node-skipping factor, like a 1 s learned displacement
      by_node[k].push_back({k - 5, k, -Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Identity(),
                            0.7 * Eigen::Matrix2d::Identity(), rand2()});
    }
  }
  return by_node;
}

std::unique_ptr<ceres::CostFunction> MakeCost(const Measurement& m) {
  return std::make_unique<LinearFactor>(m.A, m.B, m.z, m.W, m.b >= 0);
}

// Exact Gauss-Newton for linear problems over Euclidean blocks (an LM run can stop early on an
// ill-conditioned step; the comparison needs the exact optimum).
void SolveExactly(ceres::Problem& problem) {
  for (int iter = 0; iter < 2; ++iter) {
    std::vector<double*> blocks;
    problem.GetParameterBlocks(&blocks);
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = blocks;
    std::vector<double> r;
    ceres::CRSMatrix crs;
    problem.Evaluate(eo, nullptr, &r, nullptr, &crs);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
    for (int row = 0; row < crs.num_rows; ++row) {
      for (int idx = crs.rows[row]; idx < crs.rows[row + 1]; ++idx) {
        J(row, crs.cols[idx]) = crs.values[idx];
      }
    }
    const Eigen::VectorXd rv = Eigen::Map<Eigen::VectorXd>(r.data(), r.size());
    const Eigen::VectorXd dx = (J.transpose() * J).ldlt().solve(-J.transpose() * rv);
    int o = 0;
    for (double* b : blocks) {
      const int n = problem.ParameterBlockSize(b);
      for (int i = 0; i < n; ++i) b[i] += dx[o + i];
      o += n;
    }
  }
}

// Full batch over nodes [0, last].
std::vector<Eigen::Vector2d> SolveBatch(const std::vector<std::vector<Measurement>>& by_node,
                                        int last) {
  std::vector<Eigen::Vector2d> x(last + 1, Eigen::Vector2d::Zero());
  ceres::Problem problem;
  for (int k = 0; k <= last; ++k) {
    for (const Measurement& m : by_node[k]) {
      std::vector<double*> blocks{x[m.a].data()};
      if (m.b >= 0) blocks.push_back(x[m.b].data());
      problem.AddResidualBlock(MakeCost(m).release(), nullptr, blocks);
    }
  }
  SolveExactly(problem);
  return x;
}

TEST(Marginalization, LinearChainFixedLagEqualsFullBatch) {
  std::mt19937 rng(42);
  const int num_nodes = 60;
  const int lag = 10;
  const auto by_node = MakeChain(num_nodes, rng);

  WindowProblem window;
  Marginalizer marginalizer;
  std::deque<std::unique_ptr<Eigen::Vector2d>> nodes;
  int first = 0;
  double worst = 0.0;
  for (int k = 0; k < num_nodes; ++k) {
    nodes.push_back(std::make_unique<Eigen::Vector2d>(Eigen::Vector2d::Zero()));
    window.AddBlock(nodes.back()->data(), BlockSpec::Euclidean(kDim));
    for (const Measurement& m : by_node[k]) {
      std::vector<double*> blocks{nodes[m.a - first]->data()};
      if (m.b >= 0) blocks.push_back(nodes[m.b - first]->data());
      window.AddFactor(MakeCost(m), nullptr, blocks, "linear");
    }
    SolveExactly(window.problem());
    // Compare the window with the batch solution of everything seen so far.
    const auto batch = SolveBatch(by_node, k);
    for (int i = first; i <= k; ++i) {
      const double d = (*nodes[i - first] - batch[i]).norm();
      worst = std::max(worst, d);
    }
    // Slide: node `first` leaves once the window is longer than the lag. A skip factor needs
    // node k−5 when node k arrives, so the lag must exceed the skip length.
    while (k - first >= lag) {
      ASSERT_TRUE(marginalizer.MarginalizeAndReplace(window, {nodes.front()->data()}));
      nodes.pop_front();
      ++first;
    }
  }
  EXPECT_EQ(window.NumFactorsOfType("prior"), 1);
  EXPECT_LT(worst, 1e-9) << "fixed-lag differs from batch by " << worst;
}

TEST(Marginalization, PriorJacobianMatchesNumericThroughManifold) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  PriorBlock pose;
  pose.spec = BlockSpec::Pose();
  pose.x0.resize(7);
  pose.x0 << 1, 2, 3, 0, 0, 0, 1;
  pose.x0.tail<4>() = so3::ExpQuat(Eigen::Vector3d(0.3, -1.2, 2.0)).coeffs();
  PriorBlock vel;
  vel.spec = BlockSpec::Euclidean(3);
  vel.x0 = Eigen::Vector3d(0.1, 0.2, 0.3);
  Eigen::MatrixXd J0(9, 9);
  for (int i = 0; i < 81; ++i) J0.data()[i] = n(rng);
  Eigen::VectorXd r0(9);
  for (int i = 0; i < 9; ++i) r0[i] = n(rng);
  MarginalizationPriorFactor prior({pose, vel}, J0, r0);

  // Evaluate away from x0: the Jacobian must hold everywhere, not only at the linearization point.
  Eigen::Matrix<double, 7, 1> x_pose;
  x_pose.head<3>() = Eigen::Vector3d(1.5, 1.0, 2.0);
  x_pose.tail<4>() = so3::ExpQuat(Eigen::Vector3d(0.5, -1.0, 2.4)).coeffs();
  Eigen::Vector3d x_vel(-0.3, 0.4, 1.0);
  PoseManifold pose_manifold;
  std::vector<const ceres::Manifold*> manifolds{&pose_manifold, nullptr};
  ceres::NumericDiffOptions nd;
  ceres::GradientChecker checker(&prior, &manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  const double* params[2] = {x_pose.data(), x_vel.data()};
  EXPECT_TRUE(checker.Probe(params, 1e-7, &results)) << results.error_log;

  // At x0 the residual is r0.
  const double* at_x0[2] = {pose.x0.data(), vel.x0.data()};
  Eigen::VectorXd r(9);
  ASSERT_TRUE(prior.Evaluate(at_x0, r.data(), nullptr));
  EXPECT_LT((r - r0).norm(), 1e-14);
}

// Coordinates no marginalized factor reaches keep exactly zero prior columns, and the prior
// reports them through TangentSparsity: marginalizing pose a out of {prior(a), displacement
// (a, b)} leaves information on b's position only.
TEST(Marginalization, UnreachedCoordinatesGetExactZeroColumns) {
  using Pose = Eigen::Matrix<double, 7, 1>;
  Pose a, b;
  a << 0, 0, 0, 0, 0, 0, 1;
  b << 1, 0.2, 0, 0, 0, std::sin(0.1), std::cos(0.1);
  WindowProblem window;
  window.AddBlock(a.data(), BlockSpec::Pose());
  window.AddBlock(b.data(), BlockSpec::Pose());
  PriorBlock pa;
  pa.spec = BlockSpec::Pose();
  pa.x0 = a;
  window.AddFactor(std::make_unique<MarginalizationPriorFactor>(
                       std::vector<PriorBlock>{pa}, 10.0 * Eigen::MatrixXd::Identity(6, 6),
                       Eigen::VectorXd::Zero(6)),
                   nullptr, {a.data()}, "prior");
  window.AddFactor(std::make_unique<DisplacementFactor>(Eigen::Vector3d(1.0, 0.1, 0.0),
                                                        Eigen::Vector3d(-2.0, -2.0, -2.0)),
                   nullptr, {a.data(), b.data()}, "displacement");
  Marginalizer marginalizer;
  MarginalizationResult result;
  ASSERT_TRUE(marginalizer.Compute(window, {a.data()}, &result));
  ASSERT_NE(result.prior, nullptr);
  EXPECT_EQ(result.rank, 3);
  EXPECT_EQ(result.dimension, 6);
  EXPECT_TRUE(result.prior->J0().rightCols<3>().isZero(0.0));
  EXPECT_EQ(result.prior->UsedTangentMask(0), kPosePositionMask);
}

// The Cholesky fast path and the eigendecomposition give the same Gaussian prior (J0 is only
// defined up to an orthogonal factor): same J0ᵀJ0 and J0ᵀr0, on an ill-conditioned full-rank
// case (the fast path must prove full rank and be taken) and a rank-deficient one (it must
// decline, leaving the rank to the eigendecomposition).
TEST(Marginalization, CholeskyFastPathGivesTheEigendecompositionPrior) {
  for (const bool deficient : {false, true}) {
    using Pose = Eigen::Matrix<double, 7, 1>;
    Pose a, b, c;
    a << 0, 0, 0, 0, 0, 0, 1;
    b << 1, 0.2, 0, 0, 0, std::sin(0.1), std::cos(0.1);
    c << 2, 0.1, 0.1, 0, std::sin(0.05), 0, std::cos(0.05);
    auto build = [&](WindowProblem& w) {
      for (Pose* x : {&a, &b, &c}) w.AddBlock(x->data(), BlockSpec::Pose());
      if (!deficient) {
        PriorBlock pa;
        pa.spec = BlockSpec::Pose();
        pa.x0 = a;
        // Strong on rotation, weak (1e-4 of it) on position: ill-conditioned but full rank.
        Eigen::VectorXd d(6);
        d << 1e-2, 1e-2, 1e-2, 1e2, 1e2, 1e2;
        w.AddFactor(std::make_unique<MarginalizationPriorFactor>(std::vector<PriorBlock>{pa},
                                                                 Eigen::MatrixXd(d.asDiagonal()),
                                                                 Eigen::VectorXd::Constant(6, 0.1)),
                    nullptr, {a.data()}, "prior");
      }
      // Without a prior on a, its position and heading are free: marginalizing it leaves only
      // part of (p_b, p_c) determined (rank < 6).
      w.AddFactor(std::make_unique<DisplacementFactor>(Eigen::Vector3d(1.0, 0.1, 0.0),
                                                       Eigen::Vector3d(-2.0, -2.0, -2.0)),
                  nullptr, {a.data(), b.data()}, "displacement");
      w.AddFactor(std::make_unique<DisplacementFactor>(Eigen::Vector3d(2.0, 0.0, 0.1),
                                                       Eigen::Vector3d(-1.0, -1.0, -1.0)),
                  nullptr, {a.data(), c.data()}, "displacement");
    };
    Eigen::MatrixXd info[2];
    Eigen::VectorXd grad[2];
    int rank[2];
    for (int fast = 0; fast < 2; ++fast) {
      WindowProblem w;
      build(w);
      MarginalizationOptions o;
      o.cholesky_fast_path = fast == 1;
      MarginalizationResult result;
      ASSERT_TRUE(Marginalizer(o).Compute(w, {a.data()}, &result));
      ASSERT_NE(result.prior, nullptr);
      info[fast] = result.prior->J0().transpose() * result.prior->J0();
      grad[fast] = result.prior->J0().transpose() * result.prior->r0();
      rank[fast] = result.rank;
      EXPECT_EQ(result.cholesky_square_root, fast == 1 && !deficient) << "deficient " << deficient;
    }
    EXPECT_EQ(rank[0], rank[1]) << "deficient " << deficient;
    if (deficient) {
      EXPECT_LT(rank[0], 6);
      EXPECT_GT(rank[0], 0);
    } else {
      EXPECT_EQ(rank[0], 6);
    }
    EXPECT_LT((info[0] - info[1]).norm(), 1e-9 * info[0].norm()) << "deficient " << deficient;
    EXPECT_LT((grad[0] - grad[1]).norm(), 1e-9 * (1.0 + grad[0].norm()));
  }
}

TEST(Marginalization, RankRevealingDropsUnobservableDirections) {
  // Two scalar-pair nodes joined only by a relative factor: after removing x_a, nothing is known
  // about x_b's absolute value, so the prior must be empty (rank 0).
  WindowProblem window;
  Eigen::Vector2d xa(0, 0), xb(1, 1);
  window.AddBlock(xa.data(), BlockSpec::Euclidean(kDim));
  window.AddBlock(xb.data(), BlockSpec::Euclidean(kDim));
  window.AddFactor(
      std::make_unique<LinearFactor>(-Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Identity(),
                                     Eigen::Vector2d(1, 1), Eigen::Matrix2d::Identity(), true),
      nullptr, {xa.data(), xb.data()}, "linear");
  Marginalizer marginalizer;
  MarginalizationResult result;
  ASSERT_TRUE(marginalizer.Compute(window, {xa.data()}, &result));
  EXPECT_EQ(result.dimension, 2);
  EXPECT_EQ(result.rank, 0);
  EXPECT_EQ(result.prior, nullptr);
}

// A weak but resolvable direction is kept. The prior of a long run carries the window's
// absolute position and yaw with an information 1e-12 of its largest eigenvalue or less (600 s
// mine runs: 6e-4 against 6e8); dropping it left the window Hessian singular along that gauge
// and let one Gauss-Newton step move the whole window (docs/estimation.md "Marginalization").
// Here x_b gets an absolute measurement of information 1e9 on one axis and 6e-5 on the other
// (ratio 6e-14): the prior must keep both (rank 2) and reproduce the weak information.
TEST(Marginalization, KeepsWeakButResolvableDirections) {
  WindowProblem window;
  Eigen::Vector2d xa(0, 0), xb(1, 1);
  window.AddBlock(xa.data(), BlockSpec::Euclidean(kDim));
  window.AddBlock(xb.data(), BlockSpec::Euclidean(kDim));
  const double strong = std::sqrt(1e9), weak = std::sqrt(6e-5);
  // Unary on x_a and a relative factor x_b − x_a, both tight on axis 0, weak on axis 1.
  window.AddFactor(std::make_unique<LinearFactor>(
                       Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Zero(),
                       Eigen::Vector2d::Zero(), Eigen::Vector2d(strong, weak).asDiagonal(), false),
                   nullptr, {xa.data()}, "linear");
  window.AddFactor(std::make_unique<LinearFactor>(
                       -Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Identity(),
                       Eigen::Vector2d(1, 1), Eigen::Vector2d(strong, strong).asDiagonal(), true),
                   nullptr, {xa.data(), xb.data()}, "linear");
  Marginalizer marginalizer;
  MarginalizationResult result;
  ASSERT_TRUE(marginalizer.Compute(window, {xa.data()}, &result));
  EXPECT_EQ(result.rank, 2);
  // Information of x_b per axis: the series combination 1/(1/u + 1/w) of the two factors.
  ASSERT_NE(result.prior, nullptr);
  const Eigen::MatrixXd H = result.prior->J0().transpose() * result.prior->J0();
  // To round-off of a condition number 1e13: measured 0.14 %.
  EXPECT_NEAR(H(1, 1), 1.0 / (1.0 / 6e-5 + 1.0 / 1e9), 1e-2 * 6e-5);
  EXPECT_NEAR(H(0, 0), 5e8, 1e-3 * 5e8);
}

// Below the threshold (here 1e-16 of λ_max) a direction is not resolved. Dropped, it would
// leave the kept block without information there; floored, it keeps the threshold's eigenvalue
// and no gradient, so the prior pulls it gently towards where it is, and its round-off gradient
// is not amplified into a residual.
TEST(Marginalization, FloorsUnresolvedDirectionsInsteadOfDroppingThem) {
  for (bool floor : {false, true}) {
    WindowProblem window;
    Eigen::Vector2d xa(0, 0), xb(1, 1);
    window.AddBlock(xa.data(), BlockSpec::Euclidean(kDim));
    window.AddBlock(xb.data(), BlockSpec::Euclidean(kDim));
    const double strong = std::sqrt(1e9), unresolved = std::sqrt(1e-7);
    // An offset of 1 on axis 1 of the unary factor: a gradient there that the floor must drop.
    window.AddFactor(
        std::make_unique<LinearFactor>(Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Zero(),
                                       Eigen::Vector2d(0, 1),
                                       Eigen::Vector2d(strong, unresolved).asDiagonal(), false),
        nullptr, {xa.data()}, "linear");
    window.AddFactor(std::make_unique<LinearFactor>(
                         -Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Identity(),
                         Eigen::Vector2d(1, 1), Eigen::Vector2d(strong, strong).asDiagonal(), true),
                     nullptr, {xa.data(), xb.data()}, "linear");
    MarginalizationOptions o;
    o.cholesky_fast_path = false;
    o.floor_unresolved_directions = floor;
    MarginalizationResult result;
    ASSERT_TRUE(Marginalizer(o).Compute(window, {xa.data()}, &result));
    EXPECT_EQ(result.rank, 1);
    EXPECT_EQ(result.floored_directions, floor ? 1 : 0);
    ASSERT_NE(result.prior, nullptr);
    const Eigen::MatrixXd H = result.prior->J0().transpose() * result.prior->J0();
    const double lambda_floor = o.relative_eigenvalue_threshold * 5e8;
    EXPECT_NEAR(H(0, 0), 5e8, 1e-3 * 5e8);
    EXPECT_NEAR(H(1, 1), floor ? lambda_floor : 0.0, 1e-3 * lambda_floor);
    // At the current estimate the floored direction has no gradient: the prior's residual
    // along axis 1 is zero.
    const Eigen::VectorXd g = result.prior->J0().transpose() * result.prior->r0();
    EXPECT_EQ(std::abs(g[1]) < 1e-12, true) << g.transpose();
  }
}

}  // namespace
}  // namespace vikd
