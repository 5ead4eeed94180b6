// IMU micro-benchmarks: preintegration throughput, propagation, ImuFactor::Evaluate.
// Run: vikd_bench --benchmark_filter=Imu --benchmark_repetitions=5
//        --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <vector>

#include "vikd/core/so3.h"
#include "vikd/factors/imu_factor.h"
#include "vikd/imu/preintegration.h"
#include "vikd/imu/propagator.h"

namespace vikd {
namespace {

// 1 s of 400 Hz samples with moderate, varying rates and specific force.
std::vector<ImuSample> MakeSamples(int n, Timestamp period_ns) {
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<ImuSample> samples(n);
  for (int k = 0; k < n; ++k) {
    const double t = k * period_ns * 1e-9;
    samples[k].t_ns = k * period_ns;
    samples[k].gyro = Eigen::Vector3d(0.3 * std::sin(2 * t), 0.2 * std::cos(3 * t), 0.5) +
                      Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    samples[k].accel = Eigen::Vector3d(0.5 * std::sin(t), 0.4 * std::cos(2 * t), 9.81) +
                       Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  return samples;
}

void BM_ImuPreintegrationAppend(benchmark::State& state) {
  ImuNoiseParams params;
  params.scheme = static_cast<ImuIntegrationScheme>(state.range(0));
  const std::vector<ImuSample> samples = MakeSamples(401, 2500000);
  ImuPreintegrator pre(params, Eigen::Vector3d(0.01, 0.02, 0.03), Eigen::Vector3d(1e-3, 0, 0));
  for (auto _ : state) {
    pre.Reset();
    for (const ImuSample& s : samples) pre.Append(s);
    benchmark::DoNotOptimize(pre.covariance().data());
  }
  state.SetItemsProcessed(state.iterations() * (samples.size() - 1));
  state.SetLabel(params.scheme == ImuIntegrationScheme::kEuler ? "Euler" : "midpoint");
}
BENCHMARK(BM_ImuPreintegrationAppend)
    ->Arg(static_cast<int>(ImuIntegrationScheme::kMidpoint))
    ->Arg(static_cast<int>(ImuIntegrationScheme::kEuler));

// Integrate(): span extraction with interpolated bounds, 400 steps, Cholesky of Σ.
void BM_ImuPreintegrationIntegrateWindow(benchmark::State& state) {
  const std::vector<ImuSample> samples = MakeSamples(2000, 2500000);
  ImuPreintegrator pre{ImuNoiseParams()};
  for (auto _ : state) {
    pre.Integrate(samples, 1001000, 1001000 + 1000000000);
    benchmark::DoNotOptimize(pre.SqrtInformation().data());
  }
  state.SetItemsProcessed(state.iterations() * pre.num_steps());
}
BENCHMARK(BM_ImuPreintegrationIntegrateWindow);

void BM_ImuPropagatorPropagate(benchmark::State& state) {
  const std::vector<ImuSample> samples = MakeSamples(401, 2500000);
  ImuPropagator prop{ImuNoiseParams()};
  for (auto _ : state) {
    prop.Reset(NavState());
    for (const ImuSample& s : samples) prop.Propagate(s);
    benchmark::DoNotOptimize(prop.t_ns());
  }
  state.SetItemsProcessed(state.iterations() * samples.size());
}
BENCHMARK(BM_ImuPropagatorPropagate);

void BM_ImuFactorEvaluate(benchmark::State& state) {
  const bool with_jacobians = state.range(0) != 0;
  const std::vector<ImuSample> samples = MakeSamples(401, 2500000);
  auto pre = std::make_shared<ImuPreintegrator>(ImuNoiseParams());
  pre->Integrate(samples, 0, 50000000);  // 50 ms: nodes at 20 Hz
  const ImuFactor factor(pre);
  NavState xi;
  xi.q_W_I = so3::ExpQuat(Eigen::Vector3d(0.3, -1.2, 2.0));
  xi.v_W_I = Eigen::Vector3d(0.5, 0.1, -0.2);
  xi.b_a = Eigen::Vector3d(0.02, -0.01, 0.03);
  xi.b_g = Eigen::Vector3d(1e-3, 2e-3, -1e-3);
  const NavState xj = pre->Predict(xi);
  double pose_i[7], vel_i[3], bias_i[6], pose_j[7], vel_j[3];
  Eigen::Vector3d::Map(pose_i) = xi.p_W_I;
  Eigen::Map<Eigen::Quaterniond>(pose_i + 3) = xi.q_W_I;
  Eigen::Vector3d::Map(vel_i) = xi.v_W_I;
  Eigen::Vector3d::Map(bias_i) = xi.b_a;
  Eigen::Map<Eigen::Vector3d>(bias_i + 3) = xi.b_g;
  Eigen::Vector3d::Map(pose_j) = xj.p_W_I + Eigen::Vector3d(0.01, 0, 0);
  Eigen::Map<Eigen::Quaterniond>(pose_j + 3) = xj.q_W_I;
  Eigen::Vector3d::Map(vel_j) = xj.v_W_I;
  const double* params[5] = {pose_i, vel_i, bias_i, pose_j, vel_j};
  double residuals[9], J0[63], J1[27], J2[54], J3[63], J4[27];
  double* jacobians[5] = {J0, J1, J2, J3, J4};
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        factor.Evaluate(params, residuals, with_jacobians ? jacobians : nullptr));
    benchmark::ClobberMemory();
  }
  state.SetLabel(with_jacobians ? "with Jacobians" : "residual only");
}
BENCHMARK(BM_ImuFactorEvaluate)->Arg(1)->Arg(0);

}  // namespace
}  // namespace vikd
