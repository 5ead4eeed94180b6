// IncrementalWindowSolver against GaussNewtonWindowSolver on a sliding window of the smoother's
// shape: nodes of two blocks (a 6-vector split into two units, a 3-vector), a chain factor
// between consecutive nodes, skip factors over K nodes, marginalization of the oldest node.
// - Linear factors: the frozen Jacobians are exact, so the partial path (cached elimination,
//   marginalization absorbed from the cache) must equal the full re-solve to rounding.
// - Relinearization threshold 0: nothing is frozen and the path is the full re-solve, also with
//   nonlinear factors.
// - A frozen node moved far (nonlinear factors): the cache is rebuilt, the result equals the
//   full re-solve, and the latest node moves.
#include "vikd/optimization/incremental_window_solver.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <deque>
#include <memory>
#include <random>

#include "vikd/optimization/marginalizer.h"
#include "vikd/optimization/window_solver.h"

namespace vikd {
namespace {

constexpr int kSkip = 5;     // skip factors span this many nodes
constexpr int kWindow = 20;  // nodes kept
constexpr int kTail = 8;     // newest nodes never frozen (> kSkip)

// Chain: r = w (x_j − x_i − z) over both blocks of two nodes.
struct Chain {
  Eigen::Matrix<double, 9, 1> z;
  double w;
  template <typename T>
  bool operator()(const T* ai, const T* bi, const T* aj, const T* bj, T* r) const {
    for (int k = 0; k < 6; ++k) r[k] = T(w) * (aj[k] - ai[k] - T(z[k]));
    for (int k = 0; k < 3; ++k) r[6 + k] = T(w) * (bj[k] - bi[k] - T(z[6 + k]));
    return true;
  }
};

// Skip: linear r = w (a_j[0:3] − a_i[0:3] − z), or nonlinear (a range and a squared term).
struct Skip {
  Eigen::Vector3d z;
  double w;
  bool nonlinear;
  template <typename T>
  bool operator()(const T* ai, const T* aj, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(w) * (aj[k] - ai[k] - T(z[k]));
    if (nonlinear) {
      T d2 = T(0);
      for (int k = 0; k < 3; ++k) d2 += (aj[k] - ai[k]) * (aj[k] - ai[k]);
      r[0] = T(w) * (sqrt(d2 + T(1e-6)) - T(z.norm()));
      r[1] += T(0.3 * w) * (aj[4] - ai[4]) * (aj[4] - ai[4]);
    }
    return true;
  }
};

// Unary anchor on the first node.
struct Anchor {
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    for (int k = 0; k < 6; ++k) r[k] = T(10.0) * a[k];
    for (int k = 0; k < 3; ++k) r[6 + k] = T(10.0) * b[k];
    return true;
  }
};

struct Node {
  std::unique_ptr<double[]> a{new double[6]};
  std::unique_ptr<double[]> b{new double[3]};
};

// One window copy and its solver.
struct Copy {
  WindowProblem window;
  std::deque<Node> nodes;
  Marginalizer marginalizer;
  std::vector<std::vector<double*>> Groups() {
    std::vector<std::vector<double*>> g;
    for (Node& n : nodes) g.push_back({n.a.get(), n.b.get()});
    return g;
  }
};

class Sliding {
 public:
  Sliding(bool nonlinear, double threshold, int iterations = 3, int max_newly_frozen = 0)
      : nonlinear_(nonlinear), rng_(7) {
    IncrementalSolverOptions o;
    o.max_newly_frozen_per_solve = max_newly_frozen;
    o.relinearize_threshold = threshold;
    o.relinearize_threshold_euclidean = threshold;  // the test's blocks are all Euclidean
    o.gauss_newton.max_iterations = nonlinear ? iterations : 1;
    incremental_ = std::make_unique<IncrementalWindowSolver>(o);
    GaussNewtonOptions g;
    g.max_iterations = o.gauss_newton.max_iterations;
    full_ = std::make_unique<GaussNewtonWindowSolver>(g);
  }

  // Adds a node with its factors to both copies, solves both, marginalizes the oldest.
  void Step(IncrementalSummary* summary) {
    std::normal_distribution<double> n(0.0, 1.0);
    Eigen::Matrix<double, 9, 1> z;
    for (int k = 0; k < 9; ++k) z[k] = 0.3 + 0.1 * n(rng_);
    Eigen::Vector3d zs(0.5 * kSkip + 0.2 * n(rng_), 0.1 * n(rng_), 0.1 * n(rng_));
    const double init_noise = 0.05 * n(rng_);
    for (Copy* c : {&inc_, &full_copy_}) {
      c->nodes.emplace_back();
      Node& nw = c->nodes.back();
      const bool first = c->nodes.size() == 1;
      for (int k = 0; k < 6; ++k)
        nw.a[k] = first ? 0.0 : c->nodes[c->nodes.size() - 2].a[k] + z[k] + init_noise;
      for (int k = 0; k < 3; ++k)
        nw.b[k] = first ? 0.0 : c->nodes[c->nodes.size() - 2].b[k] + z[6 + k];
      c->window.AddBlock(nw.a.get(), BlockSpec::Euclidean(6));
      c->window.AddBlock(nw.b.get(), BlockSpec::Euclidean(3));
      const size_t m = c->nodes.size();
      if (first) {
        c->window.AddFactor(
            std::make_unique<ceres::AutoDiffCostFunction<Anchor, 9, 6, 3>>(new Anchor{}), nullptr,
            {nw.a.get(), nw.b.get()}, "anchor");
        continue;
      }
      Node& pr = c->nodes[m - 2];
      c->window.AddFactor(
          std::make_unique<ceres::AutoDiffCostFunction<Chain, 9, 6, 3, 6, 3>>(new Chain{z, 3.0}),
          nullptr, {pr.a.get(), pr.b.get(), nw.a.get(), nw.b.get()}, "chain");
      if (m > kSkip) {
        Node& from = c->nodes[m - 1 - kSkip];
        c->window.AddFactor(std::make_unique<ceres::AutoDiffCostFunction<Skip, 3, 6, 6>>(
                                new Skip{zs, 2.0, nonlinear_}),
                            nullptr, {from.a.get(), nw.a.get()}, "skip");
      }
    }
    const auto groups = inc_.Groups();
    const int freezable = std::max(0, static_cast<int>(groups.size()) - kTail);
    ASSERT_TRUE(incremental_->Solve(inc_.window, groups, freezable, summary));
    std::vector<double*> order;
    for (const auto& g : full_copy_.Groups()) order.insert(order.end(), g.begin(), g.end());
    GaussNewtonSummary gs;
    ASSERT_TRUE(full_->Solve(full_copy_.window, order, &gs));
    if (inc_.nodes.size() > kWindow) {
      MarginalizeOldest();
    }
  }

  void MarginalizeOldest() {
    {
      Copy& c = full_copy_;
      ASSERT_TRUE(c.marginalizer.MarginalizeAndReplace(
          c.window, {c.nodes.front().a.get(), c.nodes.front().b.get()}));
      c.nodes.pop_front();
    }
    Copy& c = inc_;
    const std::vector<double*> leaving = {c.nodes.front().a.get(), c.nodes.front().b.get()};
    const int absorbed = incremental_->CanAbsorbMarginalization(c.window, leaving);
    if (absorbed > 0) {
      const LinearizationSource source = [&](FactorId id, const WindowFactor& f,
                                             DenseLinearization* lin) {
        return incremental_->FrozenLinearization(id, f, lin);
      };
      std::vector<FactorId> removed;
      FactorId prior = -1;
      ASSERT_TRUE(c.marginalizer.MarginalizeAndReplace(c.window, leaving, nullptr, nullptr, &source,
                                                       &removed, &prior));
      incremental_->AbsorbMarginalization(c.window, absorbed, removed, prior);
      ++absorbed_;
    } else {
      incremental_->Invalidate("not absorbable");
      ASSERT_TRUE(c.marginalizer.MarginalizeAndReplace(c.window, leaving));
    }
    c.nodes.pop_front();
  }

  double MaxDifference() const {
    double d = 0.0;
    for (size_t i = 0; i < inc_.nodes.size(); ++i) {
      for (int k = 0; k < 6; ++k) {
        d = std::max(d, std::abs(inc_.nodes[i].a[k] - full_copy_.nodes[i].a[k]));
      }
      for (int k = 0; k < 3; ++k) {
        d = std::max(d, std::abs(inc_.nodes[i].b[k] - full_copy_.nodes[i].b[k]));
      }
    }
    return d;
  }

  Copy& inc() { return inc_; }
  Copy& full() { return full_copy_; }
  IncrementalWindowSolver& solver() { return *incremental_; }
  int absorbed() const { return absorbed_; }

 private:
  bool nonlinear_;
  std::mt19937 rng_;
  Copy inc_, full_copy_;
  std::unique_ptr<IncrementalWindowSolver> incremental_;
  std::unique_ptr<GaussNewtonWindowSolver> full_;
  int absorbed_ = 0;
};

TEST(IncrementalWindowSolver, LinearWindowEqualsFullResolveThroughMarginalization) {
  Sliding s(/*nonlinear=*/false, /*threshold=*/1e9);
  IncrementalSummary summary;
  for (int i = 0; i < 60; ++i) {
    s.Step(&summary);
    ASSERT_LT(s.MaxDifference(), 1e-8) << "step " << i;
    if (i >= kTail) {
      EXPECT_GT(summary.frozen_nodes, 0) << "step " << i;
      EXPECT_LE(summary.newly_frozen_nodes, 1) << "step " << i;
    }
  }
  EXPECT_EQ(s.solver().rebuilds(), 0);
  EXPECT_EQ(s.absorbed(), 60 - kWindow);
  EXPECT_EQ(summary.frozen_nodes, kWindow - kTail + 1);
  // The trailing system is the tail, not the window: 9 coordinates per unfrozen node.
  EXPECT_EQ(summary.trailing_dimension, 9 * (kWindow + 1 - summary.frozen_nodes));
}

TEST(IncrementalWindowSolver, ZeroThresholdIsTheFullResolve) {
  Sliding s(/*nonlinear=*/true, /*threshold=*/0.0);
  IncrementalSummary summary;
  for (int i = 0; i < 45; ++i) {
    s.Step(&summary);
    ASSERT_LT(s.MaxDifference(), 1e-9) << "step " << i;
    EXPECT_EQ(summary.frozen_nodes, 0);
  }
}

// With nonlinear factors the frozen Jacobians are stale by up to the threshold, and the priors
// built from them differ from the full re-solve's: the two windows drift apart by an amount
// that shrinks with the threshold.
TEST(IncrementalWindowSolver, NonlinearWindowApproachesFullResolveWithTheThreshold) {
  std::vector<double> diff;
  for (double threshold : {1e-1, 1e-2, 1e-4}) {
    Sliding s(/*nonlinear=*/true, threshold);
    IncrementalSummary summary;
    double worst = 0.0;
    for (int i = 0; i < 60; ++i) {
      s.Step(&summary);
      worst = std::max(worst, s.MaxDifference());
    }
    if (threshold == 1e-1) {
      EXPECT_GT(s.absorbed(), 0);
    }
    diff.push_back(worst);
    std::printf("threshold %g: max difference %.3g, rebuilds %lld\n", threshold, worst,
                static_cast<long long>(s.solver().rebuilds()));
  }
  EXPECT_LT(diff[2], 0.2 * diff[0]);
  EXPECT_LT(diff[2], 1e-3);
}

TEST(IncrementalWindowSolver, MovedFrozenNodeIsRelinearizedAndReachesTheLatestNode) {
  // One iteration per solve: after the rebuild the frozen Jacobians are fresh, so the step is
  // the full re-solve's.
  Sliding s(/*nonlinear=*/true, /*threshold=*/0.3, /*iterations=*/1);
  IncrementalSummary summary;
  for (int i = 0; i < 40; ++i) s.Step(&summary);
  ASSERT_GT(s.solver().frozen_nodes(), 3);
  const double latest_before = s.inc().nodes.back().a[0];
  // Move a frozen node far back, then solve again without a new node.
  for (int k = 0; k < 6; ++k) s.inc().nodes[2].a[k] += 1.0;
  const int64_t rebuilds = s.solver().rebuilds();
  // The full re-solve of the same window from the same values, for reference.
  Copy& c = s.inc();
  std::vector<std::vector<double>> start;
  for (Node& n : c.nodes) {
    start.emplace_back(n.a.get(), n.a.get() + 6);
    start.back().insert(start.back().end(), n.b.get(), n.b.get() + 3);
  }
  auto groups = c.Groups();
  std::vector<double*> order;
  for (const auto& grp : groups) order.insert(order.end(), grp.begin(), grp.end());
  GaussNewtonWindowSolver full;
  GaussNewtonSummary gs;
  ASSERT_TRUE(full.Solve(c.window, order, &gs));
  std::vector<std::vector<double>> reference;
  for (size_t i = 0; i < c.nodes.size(); ++i) {
    reference.emplace_back(c.nodes[i].a.get(), c.nodes[i].a.get() + 6);
    reference.back().insert(reference.back().end(), c.nodes[i].b.get(), c.nodes[i].b.get() + 3);
    std::copy(start[i].begin(), start[i].begin() + 6, c.nodes[i].a.get());
    std::copy(start[i].begin() + 6, start[i].end(), c.nodes[i].b.get());
  }
  ASSERT_TRUE(
      s.solver().Solve(c.window, groups, static_cast<int>(groups.size()) - kTail, &summary));
  EXPECT_TRUE(summary.rebuilt);
  EXPECT_NE(summary.rebuild_reason.find("moved"), std::string::npos) << summary.rebuild_reason;
  EXPECT_EQ(s.solver().rebuilds(), rebuilds + 1);
  // Without a limit the rebuilding solve freezes every freezable node again.
  EXPECT_EQ(summary.frozen_nodes, static_cast<int>(groups.size()) - kTail);
  double d = 0.0;
  for (size_t i = 0; i < c.nodes.size(); ++i) {
    for (int k = 0; k < 6; ++k) d = std::max(d, std::abs(c.nodes[i].a[k] - reference[i][k]));
    for (int k = 0; k < 3; ++k) d = std::max(d, std::abs(c.nodes[i].b[k] - reference[i][6 + k]));
  }
  EXPECT_LT(d, 1e-9);
  EXPECT_GT(std::abs(c.nodes.back().a[0] - latest_before), 1e-3);
}

// The relinearization test around its threshold: a frozen block moved by half of it keeps the
// cache, one moved by 1.5 times it drops the cache (the per-slot bound must not pass it).
TEST(IncrementalWindowSolver, FrozenBlockMovedPastTheThresholdRebuildsAndWithinItDoesNot) {
  constexpr double kThreshold = 0.3;
  Sliding s(/*nonlinear=*/false, kThreshold);
  IncrementalSummary summary;
  for (int i = 0; i < 40; ++i) s.Step(&summary);
  ASSERT_GT(s.solver().frozen_nodes(), 3);
  ASSERT_FALSE(summary.rebuilt);
  Copy& c = s.inc();
  auto groups = c.Groups();
  const int freezable = static_cast<int>(groups.size()) - kTail;
  const int64_t rebuilds = s.solver().rebuilds();
  c.nodes[2].b[1] += 0.5 * kThreshold;
  ASSERT_TRUE(s.solver().Solve(c.window, groups, freezable, &summary));
  EXPECT_FALSE(summary.rebuilt) << summary.rebuild_reason;
  EXPECT_EQ(s.solver().rebuilds(), rebuilds);
  // The solve moved the block back to the optimum; now past the threshold.
  c.nodes[2].b[1] += 1.5 * kThreshold;
  ASSERT_TRUE(s.solver().Solve(c.window, groups, freezable, &summary));
  EXPECT_TRUE(summary.rebuilt);
  EXPECT_NE(summary.rebuild_reason.find("moved"), std::string::npos) << summary.rebuild_reason;
  EXPECT_EQ(s.solver().rebuilds(), rebuilds + 1);
}

// A limit spreads the regrowth after a rebuild over several solves, at most that many nodes each.
TEST(IncrementalWindowSolver, RegrowthLimitFreezesAtMostThatManyNodesPerSolve) {
  Sliding s(/*nonlinear=*/true, /*threshold=*/0.3, /*iterations=*/1, /*max_newly_frozen=*/2);
  IncrementalSummary summary;
  for (int i = 0; i < 40; ++i) s.Step(&summary);
  const int frozen = s.solver().frozen_nodes();
  ASSERT_GT(frozen, 4);
  s.solver().Invalidate("test");
  std::vector<int> grown;
  for (int i = 0; i < 6; ++i) {
    s.Step(&summary);
    EXPECT_LE(summary.newly_frozen_nodes, 2);
    grown.push_back(summary.frozen_nodes);
  }
  EXPECT_EQ(grown.front(), 2);
  EXPECT_GT(grown.back(), grown.front());
  IncrementalSolverOptions bad;
  bad.max_newly_frozen_per_solve = 1;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("max_newly_frozen_per_solve"), std::string::npos);
}

}  // namespace
}  // namespace vikd
