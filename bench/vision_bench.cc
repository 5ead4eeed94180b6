// Reprojection factors, world point (xyz) against anchored inverse depth (rho): the cost of one
// Evaluate with Jacobians, and one update of a visual window through the smoother's solve paths
// (GaussNewtonWindowSolver, and ceres::Solve as its fallback). docs/estimation.md "Visual
// factors" has the numbers and the conclusion; the conditioning half of the comparison is
// test/factors/reprojection_factor_test.cc (ReprojectionParametrization).
//
// The window: 10 keyframes 5 cm apart (1 m/s at 20 Hz), the simulator's camera (sensors.h:
// 720×540, f = 430 px, σ = 0.8 px), 100 landmarks 1–15 m away (the simulator's range). Landmark
// l starts its track at keyframe l mod 4 (its anchor) and is seen until the last one, so 8.5
// observations per landmark; the anchor's own observation is a factor for xyz only (for rho it
// defines the bearing). Every pose has a prior (1 cm, 2 mrad) standing in for the IMU and leg
// factors. The solve starts from poses off by ~1 cm / 2 mrad and depths off by 10 %.
#include <benchmark/benchmark.h>
#include <ceres/ceres.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"
#include "vikd/factors/reprojection_factor.h"
#include "vikd/optimization/window_problem.h"
#include "vikd/optimization/window_solver.h"

namespace vikd {
namespace {

using Pose = Eigen::Matrix<double, 7, 1>;

constexpr int kKeyframes = 10;
constexpr int kLandmarks = 100;
constexpr double kPixelSigma = 0.8;

std::shared_ptr<const ReprojectionModel> BenchModel() {
  Eigen::Matrix3d R_I_C;
  R_I_C << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical z forward along IMU x
  Eigen::Isometry3d T_I_C = Eigen::Isometry3d::Identity();
  T_I_C.linear() = R_I_C;
  T_I_C.translation() = Eigen::Vector3d(0.3, 0.0, 0.1);
  return std::make_shared<const ReprojectionModel>(
      PinholeRadtanCamera(720, 540, 430.0, 430.0, 359.5, 269.5,
                          Eigen::Vector4d(-0.12, 0.02, 2e-4, -1e-4)),
      T_I_C);
}

Pose MakePose(const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  Pose x;
  x.head<3>() = p;
  x.tail<4>() = Eigen::Quaterniond(R).coeffs();
  return x;
}

Eigen::Isometry3d CameraPose(const ReprojectionModel& model, const Pose& x) {
  Eigen::Isometry3d T_W_I = Eigen::Isometry3d::Identity();
  T_W_I.linear() = Eigen::Quaterniond(Eigen::Vector4d(x.tail<4>())).toRotationMatrix();
  T_W_I.translation() = x.head<3>();
  return T_W_I * model.T_I_C();
}

// r = (diag(1/σ_p) (p − p0), diag(1/σ_θ) 2 vec(q0⁻¹ ⊗ q)), exact stored-coordinate Jacobian.
class PosePrior : public ceres::SizedCostFunction<6, 7> {
 public:
  explicit PosePrior(const Pose& x0) : x0_(x0) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Quaterniond q0_inv =
        Eigen::Quaterniond(Eigen::Vector4d(x0_.tail<4>())).conjugate();
    const Eigen::Map<const Eigen::Vector4d> q(parameters[0] + 3);
    const Eigen::Matrix4d L = QuatLeftMatrix(q0_inv);
    Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residuals);
    for (int k = 0; k < 3; ++k) r[k] = (parameters[0][k] - x0_[k]) / kSigmaP;
    r.tail<3>() = 2.0 * (L.topRows<3>() * q) / kSigmaTheta;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobians[0]);
      J.setZero();
      J.topLeftCorner<3, 3>() = Eigen::Matrix3d::Identity() / kSigmaP;
      J.bottomRightCorner<3, 4>() = 2.0 * L.topRows<3>() / kSigmaTheta;
    }
    return true;
  }

 private:
  static constexpr double kSigmaP = 0.01, kSigmaTheta = 0.002;
  Pose x0_;
};

struct VisualWindow {
  std::shared_ptr<const ReprojectionModel> model = BenchModel();
  std::vector<Pose> poses_true, poses;
  std::vector<Eigen::Vector3d> p_W_true;
  std::vector<int> anchor;
  std::vector<Eigen::Vector3d> bearing_Ca;
  std::vector<std::vector<Eigen::Vector2d>> z;  // z[l][k], k from anchor[l]
  // Blocks.
  std::vector<Eigen::Vector3d> p_W;
  std::vector<double> rho;
};

VisualWindow MakeVisualWindow() {
  VisualWindow w;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(1.0, 15.0);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int k = 0; k < kKeyframes; ++k) {
    const Pose x = MakePose(Eigen::Vector3d(0.05 * k, 0.01 * std::sin(1.7 * k), 0.45),
                            so3::Rz(0.01 * std::sin(1.3 * k)));
    w.poses_true.push_back(x);
    const Eigen::Vector3d dp = 0.006 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Eigen::Vector3d dtheta = 0.0012 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Eigen::Quaterniond q(Eigen::Vector4d(x.tail<4>()));
    w.poses.push_back(MakePose(x.head<3>() + dp, q.toRotationMatrix() * so3::Exp(dtheta)));
  }
  for (int l = 0; l < kLandmarks; ++l) {
    const int a = l % 4;
    // A direction inside the central 80 % of the anchor image.
    const Eigen::Vector3d p_Ca = depth(rng) * Eigen::Vector3d(0.65 * u(rng), 0.5 * u(rng), 1.0);
    const Eigen::Vector3d p_W = CameraPose(*w.model, w.poses_true[a]) * p_Ca;
    w.anchor.push_back(a);
    w.p_W_true.push_back(p_W);
    w.bearing_Ca.push_back(p_Ca / p_Ca.z());
    std::vector<Eigen::Vector2d> z;
    for (int k = a; k < kKeyframes; ++k) {
      Eigen::Vector2d uv;
      w.model->camera().Project(CameraPose(*w.model, w.poses_true[k]).inverse() * p_W, &uv);
      z.push_back(uv + kPixelSigma * Eigen::Vector2d(n(rng), n(rng)));
    }
    w.z.push_back(z);
    const double scale = 1.0 + 0.1 * u(rng);
    w.p_W.push_back(CameraPose(*w.model, w.poses_true[a]) * (scale * p_Ca));
    w.rho.push_back(1.0 / (scale * p_Ca.z()));
  }
  return w;
}

// One factor per observation, with Cauchy(1) as the robust loss of the issue.
void AddVisualFactors(VisualWindow& w, bool inverse_depth, WindowProblem* window) {
  for (Pose& x : w.poses) window->AddBlock(x.data(), BlockSpec::Pose());
  for (int k = 0; k < kKeyframes; ++k) {
    window->AddFactor(std::make_unique<PosePrior>(w.poses_true[k]), nullptr, {w.poses[k].data()},
                      "prior");
  }
  for (int l = 0; l < kLandmarks; ++l) {
    const int a = w.anchor[l];
    if (inverse_depth) {
      window->AddBlock(&w.rho[l], BlockSpec::Euclidean(1));
    } else {
      window->AddBlock(w.p_W[l].data(), BlockSpec::Euclidean(3));
    }
    for (int k = a; k < kKeyframes; ++k) {
      const Eigen::Vector2d& z = w.z[l][k - a];
      if (!inverse_depth) {
        window->AddFactor(std::make_unique<ReprojectionFactor>(w.model, z, kPixelSigma),
                          new ceres::CauchyLoss(1.0), {w.poses[k].data(), w.p_W[l].data()},
                          "reprojection");
      } else if (k != a) {
        window->AddFactor(std::make_unique<InverseDepthReprojectionFactor>(w.model, w.bearing_Ca[l],
                                                                           z, kPixelSigma),
                          new ceres::CauchyLoss(1.0),
                          {w.poses[a].data(), w.poses[k].data(), &w.rho[l]}, "reprojection");
      }
    }
  }
}

// Residual and Jacobians of every observation of the window once, per factor.
void BM_ReprojectionEvaluate(benchmark::State& state) {
  const bool inverse_depth = state.range(0) == 1;
  VisualWindow w = MakeVisualWindow();
  WindowProblem window;
  AddVisualFactors(w, inverse_depth, &window);
  std::vector<const WindowFactor*> factors;
  for (const auto& [id, f] : window.factors()) {
    if (f.type == "reprojection") factors.push_back(&f);
  }
  double r[2], J0[14], J1[14], J2[3];
  double* jacobians[3] = {J0, J1, J2};
  for (auto _ : state) {
    for (const WindowFactor* f : factors) {
      if (!f->cost->inner().Evaluate(f->blocks.data(), r, jacobians)) {
        state.SkipWithError("evaluation failed");
      }
      benchmark::DoNotOptimize(r);
      benchmark::DoNotOptimize(J0);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(factors.size()));
  state.counters["factors"] = static_cast<double>(factors.size());
}
BENCHMARK(BM_ReprojectionEvaluate)->ArgName("rho")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Landmark depths in their anchor cameras (at the estimated anchor poses).
std::vector<double> Depths(const VisualWindow& w, bool inverse_depth) {
  std::vector<double> depths;
  for (int l = 0; l < kLandmarks; ++l) {
    const Eigen::Isometry3d T_W_Ca = CameraPose(*w.model, w.poses[w.anchor[l]]);
    depths.push_back(inverse_depth ? 1.0 / w.rho[l] : (T_W_Ca.inverse() * w.p_W[l]).z());
  }
  return depths;
}

double RelativeRms(const std::vector<double>& a, const std::vector<double>& b) {
  double sum = 0.0;
  for (size_t k = 0; k < a.size(); ++k) sum += std::pow(a[k] / b[k] - 1.0, 2);
  return std::sqrt(sum / static_cast<double>(a.size()));
}

// One update of the window: restore the start point, then one Gauss-Newton step
// (GaussNewtonWindowSolver, the default path; structure analysed once and cached).
void BM_VisualWindowGaussNewtonStep(benchmark::State& state) {
  const bool inverse_depth = state.range(0) == 1;
  VisualWindow w = MakeVisualWindow();
  const VisualWindow start = w;
  WindowProblem window;
  AddVisualFactors(w, inverse_depth, &window);
  std::vector<double*> order;
  for (Pose& x : w.poses) order.push_back(x.data());
  // The optimum of the window (Levenberg-Marquardt to convergence), to see how far one step gets.
  ceres::Solver::Options converge;
  converge.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  converge.max_num_iterations = 100;
  converge.function_tolerance = 1e-12;
  converge.gradient_tolerance = 1e-14;
  converge.parameter_tolerance = 1e-12;
  ceres::Solver::Summary converged;
  ceres::Solve(converge, &window.problem(), &converged);
  const std::vector<double> optimum = Depths(w, inverse_depth);
  state.counters["opt_iterations"] = static_cast<double>(converged.iterations.size());
  state.counters["opt_cost"] = converged.final_cost;
  GaussNewtonSummary summary;
  GaussNewtonWindowSolver solver;
  for (auto _ : state) {
    state.PauseTiming();
    w.poses = start.poses;
    w.p_W = start.p_W;
    w.rho = start.rho;
    state.ResumeTiming();
    if (!solver.Solve(window, order, &summary)) state.SkipWithError(summary.message.c_str());
  }
  // RMS relative depth gap to the optimum before and after the step.
  state.counters["gap_0"] = RelativeRms(Depths(start, inverse_depth), optimum);
  state.counters["gap_1"] = RelativeRms(Depths(w, inverse_depth), optimum);
  state.counters["dimension"] = summary.dimension;
  state.counters["nnz_L"] = static_cast<double>(summary.factor_nonzeros);
  state.counters["cost_0"] = summary.initial_cost;
  state.counters["cost_1"] = summary.final_cost;
}
BENCHMARK(BM_VisualWindowGaussNewtonStep)
    ->ArgName("rho")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond);

// The same update through ceres::Solve as the smoother's Ceres path: one Levenberg-Marquardt
// iteration at radius 1e16, SPARSE_NORMAL_CHOLESKY, one thread.
void BM_VisualWindowCeresStep(benchmark::State& state) {
  const bool inverse_depth = state.range(0) == 1;
  VisualWindow w = MakeVisualWindow();
  const VisualWindow start = w;
  WindowProblem window;
  AddVisualFactors(w, inverse_depth, &window);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 1;
  options.initial_trust_region_radius = 1e16;
  options.num_threads = 1;
  ceres::Solver::Summary summary;
  for (auto _ : state) {
    state.PauseTiming();
    w.poses = start.poses;
    w.p_W = start.p_W;
    w.rho = start.rho;
    state.ResumeTiming();
    ceres::Solve(options, &window.problem(), &summary);
    if (!summary.IsSolutionUsable()) state.SkipWithError("ceres failed");
  }
  state.counters["cost_0"] = summary.initial_cost;
  state.counters["cost_1"] = summary.final_cost;
}
BENCHMARK(BM_VisualWindowCeresStep)->ArgName("rho")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace vikd
