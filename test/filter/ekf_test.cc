// The error-state EKF: its models against numeric differentiation, the update (Joseph form,
// gate), and a filter standing still.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "ekf_test_util.h"
#include "vikd/core/so3.h"
#include "vikd/filter/ekf_models.h"
#include "vikd/filter/error_state_ekf.h"

namespace vikd {
namespace {

using testing_ekf::SomeState;

// One step from raw measurements (bias correction inside, as the filter does it).
NavState Step(NavState s, const Eigen::Vector3d& w_m, const Eigen::Vector3d& f_m, double dt,
              EkfMatrix* Phi = nullptr, EkfMatrix* Q = nullptr) {
  EkfImuStep(w_m - s.b_g, f_m - s.b_a, dt, ImuNoiseParams(), &s, Phi, Q);
  return s;
}

TEST(EkfModels, BoxMinusInvertsBoxPlus) {
  const NavState x = SomeState();
  EkfVector dx;
  for (int i = 0; i < kEkfDim; ++i) dx[i] = 0.01 * (i + 1) * (i % 2 ? -1 : 1);
  EXPECT_LT((EkfBoxMinus(EkfBoxPlus(x, dx), x) - dx).norm(), 1e-12);
}

TEST(EkfModels, TransitionMatchesNumericDifferentiation) {
  const NavState x = SomeState();
  const Eigen::Vector3d w_m(0.3, -0.2, 0.5), f_m(0.5, 0.2, 9.6);
  const double dt = 0.01;
  EkfMatrix Phi, Q;
  const NavState x1 = Step(x, w_m, f_m, dt, &Phi, &Q);
  const double h = 1e-6;
  for (int j = 0; j < kEkfDim; ++j) {
    EkfVector e = EkfVector::Zero();
    e[j] = h;
    const EkfVector plus = EkfBoxMinus(Step(EkfBoxPlus(x, e), w_m, f_m, dt), x1);
    const EkfVector minus = EkfBoxMinus(Step(EkfBoxPlus(x, -e), w_m, f_m, dt), x1);
    EXPECT_LT(((plus - minus) / (2 * h) - Phi.col(j)).norm(), 1e-7) << "column " << j;
  }
  // Q is a covariance: symmetric, positive definite.
  EXPECT_LT((Q - Q.transpose()).norm(), 1e-18);
  EXPECT_EQ(Eigen::LLT<EkfMatrix>(Q).info(), Eigen::Success);
}

TEST(EkfModels, ImuFrameVelocityJacobianMatchesNumeric) {
  const NavState x = SomeState();
  Eigen::Matrix<double, 3, kEkfDim> H;
  const Eigen::Vector3d h0 = PredictImuFrameVelocity(x, &H);
  EXPECT_LT((h0 - x.q_W_I.conjugate() * x.v_W_I).norm(), 1e-12);
  const double h = 1e-6;
  for (int j = 0; j < kEkfDim; ++j) {
    EkfVector e = EkfVector::Zero();
    e[j] = h;
    const Eigen::Vector3d d = (PredictImuFrameVelocity(EkfBoxPlus(x, e), nullptr) -
                               PredictImuFrameVelocity(EkfBoxPlus(x, -e), nullptr)) /
                              (2 * h);
    EXPECT_LT((d - H.col(j)).norm(), 1e-8) << "column " << j;
  }
}

ErrorStateEkf Started() {
  EkfOptions o;
  ErrorStateEkf ekf(o, ImuNoiseParams());
  ekf.InitializeFromState(SomeState());
  return ekf;
}

TEST(ErrorStateEkf, UpdateShrinksTheCovarianceAndKeepsItSymmetricPositiveDefinite) {
  ErrorStateEkf ekf = Started();
  const EkfMatrix P0 = ekf.covariance();
  Eigen::Matrix<double, 3, kEkfDim> H;
  const Eigen::Vector3d h = PredictImuFrameVelocity(ekf.state(), &H);
  const Eigen::Vector3d z = h + Eigen::Vector3d(0.01, -0.02, 0.005);
  ASSERT_TRUE(ekf.Update(z - h, H, 1e-4 * Eigen::Matrix3d::Identity()));
  const EkfMatrix& P = ekf.covariance();
  EXPECT_LT((P - P.transpose()).norm(), 1e-15);
  EXPECT_EQ(Eigen::LLT<EkfMatrix>(P).info(), Eigen::Success);
  const double var_v = P.block<3, 3>(kEkfV, kEkfV).trace();
  const double var_v0 = P0.block<3, 3>(kEkfV, kEkfV).trace();
  EXPECT_LT(var_v, var_v0);
  // The state moved towards the measurement.
  const Eigen::Vector3d h1 = PredictImuFrameVelocity(ekf.state(), nullptr);
  EXPECT_LT((z - h1).norm(), (z - h).norm());
}

TEST(ErrorStateEkf, GateRejectsAnOutlierAndLeavesTheStateUnchanged) {
  ErrorStateEkf ekf = Started();
  const NavState before = ekf.state();
  const EkfMatrix P0 = ekf.covariance();
  Eigen::Matrix<double, 3, kEkfDim> H;
  PredictImuFrameVelocity(ekf.state(), &H);
  EXPECT_FALSE(ekf.Update(Eigen::Vector3d(5.0, 0, 0), H, 1e-4 * Eigen::Matrix3d::Identity()));
  EXPECT_EQ(EkfBoxMinus(ekf.state(), before).norm(), 0.0);
  EXPECT_EQ((ekf.covariance() - P0).norm(), 0.0);
}

// 20 s at rest with zero-velocity leg measurements: the filter stays where it started, and
// the covariance stays symmetric and positive definite through 8000 steps.
TEST(ErrorStateEkf, StandingStillStaysPut) {
  EkfOptions o;
  ImuNoiseParams imu;
  ErrorStateEkf ekf(o, imu);
  const Timestamp dt = FromSeconds(1.0 / 400.0);
  for (int k = 0; k <= 8000; ++k) {
    ImuSample s;
    s.t_ns = 1000000000 + k * dt;
    s.accel = Eigen::Vector3d(0, 0, imu.gravity_magnitude);
    if (k % 4 == 0 && ekf.initialized()) {
      LegVelocityMeasurement m;
      m.t_ns = s.t_ns;
      m.cov = 1e-4 * Eigen::Matrix3d::Identity();
      ekf.AddLegVelocity(m);
    }
    ekf.AddImu(s);
  }
  ekf.Finish();
  ASSERT_TRUE(ekf.initialized());
  EXPECT_LT(ekf.state().p_W_I.norm(), 1e-3);
  EXPECT_LT(ekf.state().v_W_I.norm(), 1e-4);
  EXPECT_EQ(Eigen::LLT<EkfMatrix>(ekf.covariance()).info(), Eigen::Success);
  const EstimatorStatistics st = ekf.Statistics();
  EXPECT_GT(st.Get("leg_updates"), 1800);
  EXPECT_EQ(st.Get("leg_updates_rejected"), 0);
  // 20 Hz output over 19.5 s after the 0.5 s stationary start.
  EXPECT_NEAR(static_cast<double>(ekf.final_trajectory().size()), 19.5 * 20 + 1, 2);
}

}  // namespace
}  // namespace vikd
