// Filter micro-benchmarks: the per-IMU-sample cost of EKF propagation and of one leg-velocity
// update, and the cost of one learned-displacement update, without clones (EKF-IK) and with the
// 20 clones a 1 s window at 20 Hz keeps (EKF-IKD, EKF-ID). Network inference is benchmarked in
// displacement_bench.cc.
// Run: vikd_bench --benchmark_filter=Ekf --benchmark_repetitions=5
//        --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>

#include "vikd/filter/ekf_models.h"
#include "vikd/filter/error_state_ekf.h"

namespace vikd {
namespace {

constexpr Timestamp kPeriodNs = 2500000;  // 400 Hz

ImuSample SampleAt(Timestamp t) {
  const double s = t * 1e-9;
  ImuSample m;
  m.t_ns = t;
  m.gyro = Eigen::Vector3d(0.3 * std::sin(2 * s), 0.2 * std::cos(3 * s), 0.5);
  m.accel = Eigen::Vector3d(0.5 * std::sin(s), 0.4 * std::cos(2 * s), 9.81);
  return m;
}

// A running filter with `clones` clones, 20 IMU samples apart (20 Hz).
ErrorStateEkf MakeFilter(int clones, Timestamp* t) {
  ErrorStateEkf ekf{EkfOptions(), ImuNoiseParams()};
  *t = 1000000000;
  ekf.AddImu(SampleAt(*t));
  NavState s;
  s.t_ns = *t;
  ekf.InitializeFromState(s);
  for (int c = 0; c < clones; ++c) {
    for (int k = 0; k < 20; ++k) ekf.AddImu(SampleAt(*t += kPeriodNs));
    ekf.AddClone();
  }
  return ekf;
}

void BM_EkfPropagate(benchmark::State& state) {
  Timestamp t = 0;
  ErrorStateEkf ekf = MakeFilter(static_cast<int>(state.range(0)), &t);
  for (auto _ : state) ekf.AddImu(SampleAt(t += kPeriodNs));
  state.counters["dim"] = ekf.dim();
}
BENCHMARK(BM_EkfPropagate)->Arg(0)->Arg(20);

// One leg-velocity update (h = Rᵀ v) on the augmented state; the gate is opened wide so every
// iteration does the full update.
void BM_EkfLegUpdate(benchmark::State& state) {
  Timestamp t = 0;
  ErrorStateEkf ekf = MakeFilter(static_cast<int>(state.range(0)), &t);
  Eigen::Matrix<double, 3, kEkfDim> H_core;
  const Eigen::Vector3d h = PredictImuFrameVelocity(ekf.state(), &H_core);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, ekf.dim());
  H.leftCols<kEkfDim>() = H_core;
  (void)h;
  const Eigen::Vector3d r(0.01, 0.0, -0.01);
  const Eigen::Matrix3d R = 1e-2 * Eigen::Matrix3d::Identity();
  for (auto _ : state) benchmark::DoNotOptimize(ekf.Update(r, H, R));
  state.counters["dim"] = ekf.dim();
}
BENCHMARK(BM_EkfLegUpdate)->Arg(0)->Arg(20);

// One learned-displacement update between the oldest clone and the current position.
void BM_EkfDisplacementUpdate(benchmark::State& state) {
  Timestamp t = 0;
  ErrorStateEkf ekf = MakeFilter(20, &t);
  const EkfClone& c = ekf.clones()[0];
  Eigen::Vector3d h;
  Eigen::Matrix<double, 3, 6> H_clone;
  Eigen::Matrix3d H_pj;
  PredictCloneDisplacement(c.q_W_I, c.p_W_I, ekf.state().p_W_I, &h, &H_clone, &H_pj);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, ekf.dim());
  H.block<3, 6>(0, ekf.CloneOffset(0)) = H_clone;
  H.block<3, 3>(0, kEkfP) = H_pj;
  const Eigen::Matrix3d R = 64 * 0.1 * 0.1 * Eigen::Matrix3d::Identity();
  for (auto _ : state) {
    benchmark::DoNotOptimize(ekf.Update(Eigen::Vector3d(0.01, 0.0, 0.0), H, R));
  }
  state.counters["dim"] = ekf.dim();
}
BENCHMARK(BM_EkfDisplacementUpdate);

}  // namespace
}  // namespace vikd
