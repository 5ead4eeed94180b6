// GaussNewtonWindowSolver against Ceres: one step from the same window must agree with Ceres'
// one-iteration Levenberg-Marquardt at the smoother's radius (1e16), on a nonlinear window with
// every feature the solver handles differently from a plain least-squares loop: pose manifolds,
// robust losses in both Ceres corrector branches (Huber: α = 0, TolerantLoss: ρ'' > 0), factors
// with structurally unused coordinates (DisplacementFactor, a marginalization prior with zero
// columns), a constant block, blocks the caller's order does not list, and the cache.
#include "vikd/optimization/window_solver.h"

#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <memory>
#include <random>

#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"
#include "vikd/factors/displacement_factor.h"
#include "vikd/factors/leg_bias_random_walk_factor.h"
#include "vikd/factors/marginalization_prior_factor.h"

namespace vikd {
namespace {

// Relative pose measurement: r = W [p_j − p_i − z_p; 2 vec(z_q⁻¹ q_i⁻¹ q_j)].
struct RelativePose {
  Eigen::Vector3d z_p;
  Eigen::Quaterniond z_q;
  double w;
  template <typename T>
  bool operator()(const T* xi, const T* xj, T* r) const {
    Eigen::Map<const Eigen::Matrix<T, 3, 1>> pi(xi), pj(xj);
    Eigen::Quaternion<T> qi(xi[6], xi[3], xi[4], xi[5]), qj(xj[6], xj[3], xj[4], xj[5]);
    const Eigen::Quaternion<T> e = z_q.cast<T>().conjugate() * qi.conjugate() * qj;
    for (int k = 0; k < 3; ++k) {
      r[k] = T(w) * (pj[k] - pi[k] - T(z_p[k]));
      r[3 + k] = T(w) * T(2.0) * e.vec()[k];
    }
    return true;
  }
};

// Velocity-like Euclidean block tied to two poses: r = v − (p_j − p_i).
struct VelocityFromPoses {
  template <typename T>
  bool operator()(const T* xi, const T* xj, const T* v, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = T(4.0) * (v[k] - (xj[k] - xi[k]));
    return true;
  }
};

// A factor that fails to evaluate on demand.
class FailingFactor : public ceres::SizedCostFunction<1, 3> {
 public:
  explicit FailingFactor(const bool* fail) : fail_(fail) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    if (*fail_) return false;
    r[0] = p[0][0];
    if (J != nullptr && J[0] != nullptr) J[0][0] = 1, J[0][1] = 0, J[0][2] = 0;
    return true;
  }

 private:
  const bool* fail_;
};

using Pose = Eigen::Matrix<double, 7, 1>;

// The states of one window copy; the two copies hold identical values.
struct States {
  std::vector<Pose> poses;
  std::vector<Eigen::Vector3d> vels;
  Eigen::Vector3d fixed = Eigen::Vector3d(0.1, -0.2, 0.3);
};

States MakeStates(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  States s;
  for (int i = 0; i < n; ++i) {
    Pose x;
    x.head<3>() = Eigen::Vector3d(0.5 * i + 0.1 * g(rng), 0.2 * g(rng), 0.05 * g(rng));
    const Eigen::Quaterniond q(so3::Rz(0.1 * i + 0.05 * g(rng)) *
                               so3::Exp(Eigen::Vector3d(0.05 * g(rng), 0.05 * g(rng), 0.0)));
    x.tail<4>() = q.coeffs();
    s.poses.push_back(x);
    s.vels.push_back(Eigen::Vector3d(0.5 + 0.1 * g(rng), 0.1 * g(rng), 0.1 * g(rng)));
  }
  return s;
}

// Builds the window on `s`; measurements are generated from `seed` (same for both copies), so
// the states are not at the optimum and the residuals are not small.
// The prior is anchored at `anchor` (default: the states themselves) plus an offset.
void Build(WindowProblem& w, States& s, uint32_t seed, bool add_skip_factors = true,
           const States* anchor = nullptr) {
  if (anchor == nullptr) anchor = &s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = static_cast<int>(s.poses.size());
  for (int i = 0; i < n; ++i) {
    w.AddBlock(s.poses[i].data(), BlockSpec::Pose());
    w.AddBlock(s.vels[i].data(), BlockSpec::Euclidean(3));
  }
  w.AddBlock(s.fixed.data(), BlockSpec::Euclidean(3));
  w.SetBlockConstant(s.fixed.data(), true);
  for (int i = 0; i + 1 < n; ++i) {
    RelativePose m{Eigen::Vector3d(0.5 + 0.2 * g(rng), 0.1 * g(rng), 0.1 * g(rng)),
                   Eigen::Quaterniond(so3::Exp(
                       Eigen::Vector3d(0.02 * g(rng), 0.02 * g(rng), 0.1 + 0.05 * g(rng)))),
                   3.0};
    // Alternate the loss: none, Huber (both regions occur), TolerantLoss (ρ'' > 0).
    ceres::LossFunction* loss = nullptr;
    if (i % 3 == 1) loss = new ceres::HuberLoss(0.5);
    if (i % 3 == 2) loss = new ceres::TolerantLoss(0.5, 0.3);
    w.AddFactor(
        std::make_unique<ceres::AutoDiffCostFunction<RelativePose, 6, 7, 7>>(new RelativePose(m)),
        loss, {s.poses[i].data(), s.poses[i + 1].data()}, "relative_pose");
    w.AddFactor(std::make_unique<ceres::AutoDiffCostFunction<VelocityFromPoses, 3, 7, 7, 3>>(
                    new VelocityFromPoses()),
                nullptr, {s.poses[i].data(), s.poses[i + 1].data(), s.vels[i].data()}, "vel");
    w.AddFactor(std::make_unique<LegBiasRandomWalkFactor>(0.3, 0.05), nullptr,
                {s.vels[i].data(), s.vels[i + 1].data()}, "rw");
  }
  // Constant block in a factor: only the variable block enters the system.
  w.AddFactor(std::make_unique<LegBiasRandomWalkFactor>(0.5, 1.0), nullptr,
              {s.fixed.data(), s.vels[n - 1].data()}, "rw_fixed");
  if (add_skip_factors) {
    for (int j = 3; j < n; ++j) {
      const Eigen::Vector3d d(1.5 + 0.1 * g(rng), 0.1 * g(rng), 0.02 * g(rng));
      const Eigen::Vector3d log_sigma(std::log(0.2), std::log(0.2), std::log(0.1));
      w.AddFactor(std::make_unique<DisplacementFactor>(d, log_sigma), new ceres::HuberLoss(1.0),
                  {s.poses[j - 3].data(), s.poses[j].data()}, "displacement");
    }
  }
  // Prior on pose 0, velocity 0 and pose 1, with exact zero columns for pose 1's rotation.
  std::vector<PriorBlock> blocks(3);
  std::vector<double*> ptrs{s.poses[0].data(), s.vels[0].data(), s.poses[1].data()};
  const double* anchors[3] = {anchor->poses[0].data(), anchor->vels[0].data(),
                              anchor->poses[1].data()};
  for (int k = 0; k < 3; ++k) {
    blocks[k].spec = k == 1 ? BlockSpec::Euclidean(3) : BlockSpec::Pose();
    blocks[k].x0 = Eigen::Map<const Eigen::VectorXd>(anchors[k], blocks[k].spec.ambient_size);
    blocks[k].x0[0] += 0.05;  // anchored away from the current estimate
  }
  Eigen::MatrixXd J0 = Eigen::MatrixXd::Zero(15, 15);
  for (int r = 0; r < 12; ++r) J0(r, r) = 10.0 + r;
  J0(12, 12) = J0(13, 13) = J0(14, 14) = 0.0;  // pose 1 rotation unreached
  J0.block(12, 9, 3, 3) = 5.0 * Eigen::Matrix3d::Identity();
  J0(0, 9) = 1.0;
  w.AddFactor(std::make_unique<MarginalizationPriorFactor>(blocks, J0, Eigen::VectorXd::Zero(15)),
              nullptr, ptrs, "prior");
}

std::vector<double*> TimeOrder(States& s) {
  std::vector<double*> order;
  for (size_t i = 0; i < s.poses.size(); ++i) {
    order.push_back(s.poses[i].data());
    order.push_back(s.vels[i].data());
  }
  return order;
}

void CeresOneStep(WindowProblem& w) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 1;
  o.initial_trust_region_radius = 1e16;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(o, &w.problem(), &summary);
  ASSERT_NE(summary.termination_type, ceres::FAILURE) << summary.message;
  // Ceres counts the start as iteration 0; iteration 1 is the step.
  ASSERT_EQ(summary.iterations.size(), 2u);
  ASSERT_TRUE(summary.iterations.back().step_is_successful) << summary.FullReport();
}

double MaxDifference(const States& a, const States& b) {
  double d = (a.fixed - b.fixed).cwiseAbs().maxCoeff();
  for (size_t i = 0; i < a.poses.size(); ++i) {
    d = std::max(d, (a.poses[i] - b.poses[i]).cwiseAbs().maxCoeff());
    d = std::max(d, (a.vels[i] - b.vels[i]).cwiseAbs().maxCoeff());
  }
  return d;
}

double MaxStep(const States& before, const States& after) { return MaxDifference(before, after); }

TEST(GaussNewtonWindowSolver, OneStepEqualsCeresLevenbergMarquardtAtInfiniteRadius) {
  for (bool amd : {true, false}) {
    States a = MakeStates(12, 3), b = MakeStates(12, 3);
    const States start = a;
    WindowProblem wa, wb;
    Build(wa, a, 7);
    Build(wb, b, 7);
    CeresOneStep(wa);
    GaussNewtonOptions o;
    o.fill_reducing_ordering = amd;
    o.min_relative_decrease = -1e30;  // compare the step itself, whatever the cost does
    GaussNewtonWindowSolver solver(o);
    GaussNewtonSummary summary;
    ASSERT_TRUE(solver.Solve(wb, TimeOrder(b), &summary)) << summary.message;
    EXPECT_EQ(summary.accepted_steps, 1);
    EXPECT_EQ(summary.dimension, 12 * 9);
    // The step is large (the window starts far from its optimum) and both agree to rounding.
    EXPECT_GT(MaxStep(start, a), 0.05);
    EXPECT_LT(MaxDifference(a, b), 1e-9) << "AMD " << amd;
    EXPECT_EQ(a.fixed, start.fixed);
    EXPECT_EQ(b.fixed, start.fixed);
    // Same cost accounting as Ceres at the start.
    double cost0 = 0.0;
    WindowProblem wc;
    States c = start;
    Build(wc, c, 7);
    ASSERT_TRUE(wc.TotalCost(&cost0));
    double ceres_cost = 0.0;
    wc.problem().Evaluate(ceres::Problem::EvaluateOptions(), &ceres_cost, nullptr, nullptr,
                          nullptr);
    EXPECT_NEAR(cost0, ceres_cost, 1e-9 * ceres_cost);
    EXPECT_NEAR(summary.initial_cost, ceres_cost, 1e-9 * ceres_cost);
  }
}

TEST(GaussNewtonWindowSolver, IteratesToTheCeresOptimum) {
  States a = MakeStates(10, 5), b = MakeStates(10, 5);
  WindowProblem wa, wb;
  Build(wa, a, 9);
  Build(wb, b, 9);
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 100;
  o.function_tolerance = 1e-14;
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = 1e-14;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(o, &wa.problem(), &summary);
  ASSERT_EQ(summary.termination_type, ceres::CONVERGENCE) << summary.FullReport();
  GaussNewtonOptions go;
  go.max_iterations = 50;
  go.function_tolerance = 1e-14;
  GaussNewtonWindowSolver solver(go);
  GaussNewtonSummary gs;
  ASSERT_TRUE(solver.Solve(wb, TimeOrder(b), &gs)) << gs.message;
  EXPECT_GT(gs.accepted_steps, 2);
  EXPECT_LT(gs.final_cost, gs.initial_cost);
  EXPECT_NEAR(gs.final_cost, summary.final_cost, 1e-8 * summary.final_cost);
  EXPECT_LT(MaxDifference(a, b), 1e-6);
  // Later iterations reuse the analysis of the first.
  EXPECT_EQ(solver.analyses(), 1);
}

TEST(GaussNewtonWindowSolver, CachesTheAnalysisUntilTheStructureChanges) {
  States s = MakeStates(8, 1);
  const States original = s;
  WindowProblem w;
  Build(w, s, 2, /*add_skip_factors=*/false, &original);
  GaussNewtonWindowSolver solver;
  GaussNewtonSummary summary;
  ASSERT_TRUE(solver.Solve(w, TimeOrder(s), &summary));
  EXPECT_TRUE(summary.reanalyzed);
  ASSERT_TRUE(solver.Solve(w, TimeOrder(s), &summary));
  EXPECT_FALSE(summary.reanalyzed);
  EXPECT_EQ(solver.analyses(), 1);
  // A new coupling (pose 0 to pose 5): re-analyzed, and the step still equals Ceres'.
  const Eigen::Vector3d d(2.5, 0.0, 0.0), log_sigma(-1.0, -1.0, -1.0);
  const FactorId extra = w.AddFactor(std::make_unique<DisplacementFactor>(d, log_sigma), nullptr,
                                     {s.poses[0].data(), s.poses[5].data()}, "displacement");
  States copy = s;
  WindowProblem wc;
  Build(wc, copy, 2, false, &original);
  wc.AddFactor(std::make_unique<DisplacementFactor>(d, log_sigma), nullptr,
               {copy.poses[0].data(), copy.poses[5].data()}, "displacement");
  CeresOneStep(wc);
  GaussNewtonOptions o;
  o.min_relative_decrease = -1e30;
  GaussNewtonWindowSolver fresh(o);
  ASSERT_TRUE(fresh.Solve(w, TimeOrder(s), &summary)) << summary.message;
  EXPECT_TRUE(summary.reanalyzed);
  EXPECT_LT(MaxDifference(s, copy), 1e-9);
  ASSERT_TRUE(solver.Solve(w, TimeOrder(s), &summary));
  EXPECT_TRUE(summary.reanalyzed);
  EXPECT_EQ(solver.analyses(), 2);
  // Removing the coupling again: the cached (larger) pattern is reused with explicit zeros, and
  // the step equals that of a solver analyzing the exact pattern.
  w.RemoveFactor(extra);
  States exact = s;
  WindowProblem we;
  Build(we, exact, 2, false, &original);
  GaussNewtonWindowSolver exact_solver;  // same (default) options as `solver`
  ASSERT_TRUE(exact_solver.Solve(we, TimeOrder(exact), &summary));
  ASSERT_TRUE(solver.Solve(w, TimeOrder(s), &summary));
  EXPECT_FALSE(summary.reanalyzed);
  EXPECT_EQ(solver.analyses(), 2);
  EXPECT_LT(MaxDifference(s, exact), 1e-9);
}

TEST(GaussNewtonWindowSolver, UnlistedBlocksAndOrderDoNotChangeTheStep) {
  States a = MakeStates(9, 4), b = MakeStates(9, 4);
  WindowProblem wa, wb;
  Build(wa, a, 6);
  Build(wb, b, 6);
  GaussNewtonOptions o;
  o.min_relative_decrease = -1e30;
  GaussNewtonWindowSolver sa(o), sb(o);
  GaussNewtonSummary summary;
  ASSERT_TRUE(sa.Solve(wa, TimeOrder(a), &summary));
  // Reverse order, and the velocities left out of the list (they come first then).
  std::vector<double*> poses_only;
  for (int i = 8; i >= 0; --i) poses_only.push_back(b.poses[i].data());
  ASSERT_TRUE(sb.Solve(wb, poses_only, &summary));
  EXPECT_EQ(summary.dimension, 9 * 9);
  EXPECT_LT(MaxDifference(a, b), 1e-9);
}

// r = atan(x): from x = 3 the Gauss-Newton step overshoots to x ≈ −9.5, where |r| is larger.
struct Arctan {
  template <typename T>
  bool operator()(const T* x, T* r) const {
    r[0] = atan(x[0]);
    return true;
  }
};

TEST(GaussNewtonWindowSolver, RejectedOrFailedStepsLeaveTheWindowUnchanged) {
  States s = MakeStates(6, 8);
  WindowProblem w;
  Build(w, s, 3);
  bool fail = true;
  w.AddFactor(std::make_unique<FailingFactor>(&fail), nullptr, {s.vels[2].data()}, "failing");
  const States before = s;
  GaussNewtonWindowSolver solver;
  GaussNewtonSummary summary;
  EXPECT_FALSE(solver.Solve(w, TimeOrder(s), &summary));
  EXPECT_NE(summary.message.find("failing"), std::string::npos) << summary.message;
  EXPECT_EQ(MaxDifference(s, before), 0.0);

  double x = 3.0;
  WindowProblem w1;
  w1.AddBlock(&x, BlockSpec::Euclidean(1));
  w1.AddFactor(std::make_unique<ceres::AutoDiffCostFunction<Arctan, 1, 1>>(new Arctan()), nullptr,
               {&x}, "atan");
  ASSERT_TRUE(solver.Solve(w1, {&x}, &summary)) << summary.message;
  EXPECT_EQ(summary.iterations, 1);
  EXPECT_EQ(summary.accepted_steps, 0);
  EXPECT_NE(summary.message.find("rejected"), std::string::npos) << summary.message;
  EXPECT_EQ(x, 3.0);
  // Ceres rejects the same step.
  ceres::Solver::Options o;
  o.max_num_iterations = 1;
  o.initial_trust_region_radius = 1e16;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary cs;
  ceres::Solve(o, &w1.problem(), &cs);
  EXPECT_EQ(x, 3.0);
}

TEST(GaussNewtonWindowSolver, OptionsValidation) {
  std::string why;
  GaussNewtonOptions o;
  EXPECT_TRUE(o.IsValid(&why));
  o.max_iterations = 0;
  EXPECT_FALSE(o.IsValid(&why));
  o = GaussNewtonOptions();
  o.min_relative_decrease = 1.0;
  EXPECT_FALSE(o.IsValid(&why));
  o = GaussNewtonOptions();
  o.max_time_s = -1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_FALSE(why.empty());
}

}  // namespace
}  // namespace vikd
