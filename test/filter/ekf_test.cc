// The error-state EKF: its models against numeric differentiation, the update (Joseph form,
// gate), and a filter standing still.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>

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

// The 15-dimensional filter (no leg velocity bias, the default): the covariance is an EkfMatrix.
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
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(ekf.covariance()).info(), Eigen::Success);
  const EstimatorStatistics st = ekf.Statistics();
  EXPECT_GT(st.Get("leg_updates"), 1800);
  EXPECT_EQ(st.Get("leg_updates_rejected"), 0);
  // 20 Hz output over 19.5 s after the 0.5 s stationary start.
  EXPECT_NEAR(static_cast<double>(ekf.final_trajectory().size()), 19.5 * 20 + 1, 2);
}

// An IMU glitch (60 m/s² for 25 ms) throws the velocity 1.5 m/s off while the legs say the
// robot stands still. The gate then rejects every leg update, and without the recovery the
// filter dead-reckons on the IMU alone; with it (the default) it is back within 2 s.
TEST(ErrorStateEkf, GateLockoutRecoveryBringsBackTheLegs) {
  auto run = [](double recovery_s, EstimatorStatistics* stats) {
    EkfOptions o;
    o.gate_recovery_s = recovery_s;
    ImuNoiseParams imu;
    ErrorStateEkf ekf(o, imu);
    const Timestamp dt = FromSeconds(1.0 / 400.0);
    double v_after_2s = 0.0;
    for (int k = 0; k <= 400 * 12; ++k) {
      ImuSample s;
      s.t_ns = 1000000000 + k * dt;
      s.accel = Eigen::Vector3d(0, 0, imu.gravity_magnitude);
      if (k >= 400 * 5 && k < 400 * 5 + 10) s.accel.x() += 60.0;
      if (ekf.initialized()) {
        LegVelocityMeasurement m;
        m.t_ns = s.t_ns;
        m.cov = 1e-4 * Eigen::Matrix3d::Identity();
        ekf.AddLegVelocity(m);
      }
      ekf.AddImu(s);
      if (k == 400 * 7) v_after_2s = ekf.state().v_W_I.norm();
    }
    ekf.Finish();
    *stats = ekf.Statistics();
    return v_after_2s;
  };
  EstimatorStatistics without, with;
  EXPECT_GT(run(0.0, &without), 1.0) << "locked out: the IMU's velocity stays";
  EXPECT_EQ(without.Get("leg_gate_recoveries"), 0);
  EXPECT_GT(without.Get("leg_updates_rejected"), 400 * 6);
  EXPECT_LT(run(EkfOptions().gate_recovery_s, &with), 0.02);
  EXPECT_GT(with.Get("leg_gate_recoveries"), 0);
  EXPECT_LT(with.Get("leg_updates_rejected"), 400 * 1);
}

// The leg velocity bias b_v (an option): three more core coordinates after the IMU's, with the
// prior σ of InitOptions and a variance that grows by the random walk while nothing observes it.
TEST(ErrorStateEkf, LegBiasStateHasItsPriorAndRandomWalk) {
  EkfOptions o;
  o.estimate_leg_bias = true;
  o.init.leg_bias_sigma = 0.01;
  o.leg_bias_random_walk = 0.002;
  ErrorStateEkf ekf(o, ImuNoiseParams());
  ekf.InitializeFromState(SomeState());
  ASSERT_EQ(ekf.core_dim(), kEkfDim + 3);
  ASSERT_EQ(ekf.dim(), kEkfDim + 3);
  EXPECT_EQ(ekf.CloneOffset(0), kEkfDim + 3);
  EXPECT_NEAR(ekf.covariance()(kEkfBv, kEkfBv), 1e-4, 1e-18);
  const Timestamp dt = FromSeconds(1.0 / 400.0);
  for (int k = 0; k <= 800; ++k) {  // 2 s
    ImuSample s;
    s.t_ns = SomeState().t_ns + k * dt;
    s.accel = Eigen::Vector3d(0, 0, 9.81);
    ekf.AddImu(s);
  }
  const Eigen::Matrix3d P_bb = ekf.covariance().block<3, 3>(kEkfBv, kEkfBv);
  EXPECT_LT((P_bb - (1e-4 + 0.002 * 0.002 * 2.0) * Eigen::Matrix3d::Identity()).norm(), 1e-12);
  // Nothing couples b_v to the IMU states before a leg update.
  EXPECT_EQ(ekf.covariance().block(kEkfBv, 0, 3, kEkfDim).norm(), 0.0);
  // Without leg odometry there is no b_v to estimate.
  EkfOptions no_legs = o;
  no_legs.use_leg_odometry = false;
  EXPECT_EQ(ErrorStateEkf(no_legs, ImuNoiseParams()).core_dim(), kEkfDim);
  EXPECT_EQ(ErrorStateEkf(EkfOptions(), ImuNoiseParams()).core_dim(), kEkfDim);  // default off
}

// Standing still, the legs report a constant velocity b (ṽ_I = R_W_Iᵀ v_W_I + b_v, the
// smoother's LegVelocityFactor model) and a position sensor holds the filter in place: the bias
// state takes up b, with the sign of the model, and the velocity stays zero. Without the bias
// state the legs' b becomes velocity instead.
// Feeds `samples` level, motionless IMU samples at 400 Hz after `t0_ns`, a leg velocity `v_I`
// (covariance leg_var·I) at every `leg_every`-th sample and, when `p_true` is given, a position
// fix on p_true(t − t0) at 10 Hz with σ 1 cm.
void RunLevelWithLegs(ErrorStateEkf* ekf, Timestamp t0_ns, int samples, int leg_every,
                      const Eigen::Vector3d& v_I, double leg_var,
                      const std::function<Eigen::Vector3d(double)>& p_true = nullptr) {
  const Timestamp dt = FromSeconds(1.0 / 400.0);
  for (int k = 1; k <= samples; ++k) {
    ImuSample s;
    s.t_ns = t0_ns + k * dt;
    s.accel = Eigen::Vector3d(0, 0, ImuNoiseParams().gravity_magnitude);
    if (k % leg_every == 0) {
      LegVelocityMeasurement m;
      m.t_ns = s.t_ns;
      m.v_I = v_I;
      m.cov = leg_var * Eigen::Matrix3d::Identity();
      ekf->AddLegVelocity(m);
    }
    ekf->AddImu(s);
    if (p_true && k % 40 == 0) {
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, ekf->dim());
      H.block<3, 3>(0, kEkfP).setIdentity();
      ekf->Update(p_true(DeltaSeconds(t0_ns, s.t_ns)) - ekf->state().p_W_I, H,
                  1e-4 * Eigen::Matrix3d::Identity());
    }
  }
}

TEST(ErrorStateEkf, LegBiasStateAbsorbsAConstantLegVelocityError) {
  const Eigen::Vector3d b(0.04, -0.03, 0.02);
  auto run = [&](bool estimate) {
    EkfOptions o;
    o.estimate_leg_bias = estimate;
    o.init.leg_bias_sigma = 0.1;
    o.gate_probability = 0.999999;
    ErrorStateEkf ekf(o, ImuNoiseParams());
    NavState start;
    start.t_ns = 1000000000;
    ekf.InitializeFromState(start);
    RunLevelWithLegs(&ekf, start.t_ns, 4000, 4, b, 1e-4,  // 10 s, standing at the origin
                     [](double) { return Eigen::Vector3d::Zero(); });
    return ekf.state();
  };
  const NavState with = run(true);
  EXPECT_LT((with.b_v - b).norm(), 2e-3) << with.b_v.transpose();
  EXPECT_LT(with.v_W_I.norm(), 2e-3);
  const NavState without = run(false);
  EXPECT_EQ(without.b_v.norm(), 0.0);
  EXPECT_GT(without.v_W_I.norm(), 0.3 * b.norm());
}

// The floor's correlation time: 20 leg updates at 400 Hz within τ = 0.05 s carry the floor's
// information once, like one update per τ; treated as white (τ = 0) they carry it 20 times.
TEST(ErrorStateEkf, CorrelatedLegFloorCountsOncePerCorrelationTime) {
  auto velocity_variance = [](double tau, int leg_every) {
    EkfOptions o;
    o.leg_velocity_sigma_floor = 0.1;
    o.leg_floor_correlation_s = tau;
    o.gate_probability = 0.999999;
    o.init.velocity_sigma_mps = 1.0;
    ErrorStateEkf ekf(o, ImuNoiseParams());
    NavState start;
    start.t_ns = 1000000000;
    ekf.InitializeFromState(start);
    RunLevelWithLegs(&ekf, start.t_ns, 20, leg_every, Eigen::Vector3d::Zero(), 1e-10);  // 0.05 s
    return ekf.covariance()(kEkfV, kEkfV);
  };
  const double once = velocity_variance(0.05, 20);  // one leg update in the 0.05 s
  EXPECT_NEAR(velocity_variance(0.05, 1), once, 0.05 * once);
  EXPECT_LT(velocity_variance(0.0, 1), 0.1 * once);
  EXPECT_NEAR(velocity_variance(0.0, 20), once, 0.05 * once);  // one update: τ changes nothing
  EkfOptions bad;
  bad.leg_floor_correlation_s = -1.0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("leg_floor_correlation_s"), std::string::npos);
}

// The leg-odometry scale s_v (an option, after b_v when both are estimated): walking at 1 m/s
// along x with legs that read 95 % of it and a position sensor on the truth, the scale state
// takes up 1/0.95 − 1 and the velocity stays right; without it the filter's velocity is pulled
// toward the legs'. Its prior and random walk set its variance while nothing observes it.
TEST(ErrorStateEkf, LegScaleStateRecoversLegsThatReadShort) {
  auto run = [](bool estimate, bool with_bias, NavState* out) {
    EkfOptions o;
    o.estimate_leg_scale = estimate;
    o.estimate_leg_bias = with_bias;
    o.init.leg_scale_sigma = 0.1;
    o.gate_probability = 0.999999;
    auto ekf = std::make_unique<ErrorStateEkf>(o, ImuNoiseParams());
    NavState start;
    start.t_ns = 1000000000;
    start.v_W_I = Eigen::Vector3d(1.0, 0.0, 0.0);
    ekf->InitializeFromState(start);
    if (estimate) {
      EXPECT_EQ(ekf->scale_index(), kEkfDim + (with_bias ? 3 : 0));
      EXPECT_EQ(ekf->core_dim(), kEkfDim + (with_bias ? 4 : 1));
      EXPECT_NEAR(ekf->covariance()(ekf->scale_index(), ekf->scale_index()), 0.01, 1e-15);
    } else {
      EXPECT_EQ(ekf->scale_index(), -1);
    }
    // 10 s at 1 m/s along x (the IMU is level and unaccelerated), the legs reading 0.95 m/s.
    RunLevelWithLegs(ekf.get(), start.t_ns, 4000, 4, Eigen::Vector3d(0.95, 0.0, 0.0), 1e-4,
                     [](double t) { return Eigen::Vector3d(t, 0.0, 0.0); });
    *out = ekf->state();
  };
  NavState with, with_bias, without;
  run(true, false, &with);
  run(true, true, &with_bias);
  run(false, false, &without);
  EXPECT_NEAR(with.s_v, 1.0 / 0.95 - 1.0, 2e-3);
  EXPECT_NEAR(with.v_W_I.x(), 1.0, 2e-3);
  EXPECT_NEAR(with_bias.v_W_I.x(), 1.0, 5e-3);  // b_v and s_v share the correction here
  EXPECT_EQ(without.s_v, 0.0);
  EXPECT_LT(without.v_W_I.x(), 0.98);
  EkfOptions bad;
  bad.leg_scale_random_walk = 0.0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("leg_scale_random_walk"), std::string::npos);
}

}  // namespace
}  // namespace vikd
