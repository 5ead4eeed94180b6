// Stochastic clones of the error-state EKF and its learned-displacement model: the clone
// displacement Jacobians against central differences, clone bookkeeping (cross-covariances,
// retirement as marginalization, propagation leaves clones alone), the expanded Joseph update
// against the dense textbook form, and the linear-Gaussian case against a closed-form Kalman
// filter.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <memory>
#include <random>

#include "displacement_fixtures.h"
#include "ekf_test_util.h"
#include "test_paths.h"
#include "vikd/core/so3.h"
#include "vikd/filter/ekf_displacement.h"
#include "vikd/filter/ekf_models.h"
#include "vikd/filter/error_state_ekf.h"

namespace vikd {
namespace {

using testing_ekf::SomeState;

ImuSample Sample(Timestamp t, const Eigen::Vector3d& w, const Eigen::Vector3d& f) {
  ImuSample s;
  s.t_ns = t;
  s.gyro = w;
  s.accel = f;
  return s;
}

// Feeds `n` samples at 400 Hz after the filter's current time.
void Feed(ErrorStateEkf* ekf, int n) {
  const Timestamp dt = FromSeconds(1.0 / 400.0);
  for (int k = 1; k <= n; ++k) {
    const double t = 0.01 * k;
    ekf->AddImu(Sample(ekf->state().t_ns + dt,
                       Eigen::Vector3d(0.1 * std::sin(t), -0.2, 0.3 * std::cos(2 * t)),
                       Eigen::Vector3d(0.3, -0.1 * t, 9.81)));
  }
}

// With the leg velocity bias, so that the clones start after an 18-dimensional core.
ErrorStateEkf Started() {
  EkfOptions o;
  o.estimate_leg_bias = true;
  ErrorStateEkf ekf{o, ImuNoiseParams()};
  ekf.AddImu(Sample(SomeState().t_ns, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 9.81)));
  ekf.InitializeFromState(SomeState());
  return ekf;
}

TEST(EkfModels, CloneDisplacementJacobiansMatchCentralDifferences) {
  const Eigen::Quaterniond q_i(
      Eigen::AngleAxisd(2.3, Eigen::Vector3d(0.3, 0.2, 1).normalized()));  // pitched and rolled
  const Eigen::Vector3d p_i(0.4, -1.0, 0.2), p_j(1.3, -0.2, 0.35);
  Eigen::Vector3d h;
  Eigen::Matrix<double, 3, 6> H_clone;
  Eigen::Matrix3d H_pj;
  ASSERT_TRUE(PredictCloneDisplacement(q_i, p_i, p_j, &h, &H_clone, &H_pj));
  // The value: the displacement in the heading frame of q_i.
  const double yaw = so3::Yaw(q_i.toRotationMatrix());
  EXPECT_LT((h - so3::Rz(yaw).transpose() * (p_j - p_i)).norm(), 1e-12);
  const double e = 1e-6;
  for (int c = 0; c < 6; ++c) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d[c] = e;
    auto at = [&](double sign) {
      const Eigen::Quaterniond q =
          q_i * so3::ExpQuat(Eigen::Vector3d(sign * d.head<3>()));  // right perturbation
      Eigen::Vector3d out;
      EXPECT_TRUE(
          PredictCloneDisplacement(q, p_i + sign * d.tail<3>(), p_j, &out, nullptr, nullptr));
      return out;
    };
    EXPECT_LT(((at(1) - at(-1)) / (2 * e) - H_clone.col(c)).norm(), 1e-8) << "clone column " << c;
  }
  for (int c = 0; c < 3; ++c) {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[c] = e;
    Eigen::Vector3d a, b;
    PredictCloneDisplacement(q_i, p_i, p_j + d, &a, nullptr, nullptr);
    PredictCloneDisplacement(q_i, p_i, p_j - d, &b, nullptr, nullptr);
    EXPECT_LT(((a - b) / (2 * e) - H_pj.col(c)).norm(), 1e-8) << "p_j column " << c;
  }
  // Only yaw matters: a rotation about the body x axis (roll, R·Rx(ε), which keeps the ZYX yaw)
  // has no effect on h.
  EXPECT_LT((H_clone.leftCols<3>() * Eigen::Vector3d::UnitX()).norm(), 1e-9);
}

TEST(EkfModels, CloneDisplacementRefusesAnUndefinedHeading) {
  const Eigen::Quaterniond up(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()));
  Eigen::Vector3d h;
  EXPECT_FALSE(PredictCloneDisplacement(up, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), &h,
                                        nullptr, nullptr));
}

TEST(ErrorStateEkf, CloneCopiesThePoseWithItsCovariance) {
  ErrorStateEkf ekf = Started();
  Feed(&ekf, 40);
  const Eigen::MatrixXd P0 = ekf.covariance();
  ekf.AddClone();
  ASSERT_EQ(ekf.dim(), ekf.core_dim() + kEkfCloneDim);
  ASSERT_EQ(ekf.clones().size(), 1u);
  EXPECT_EQ(ekf.clones()[0].t_ns, ekf.state().t_ns);
  const Eigen::MatrixXd& P = ekf.covariance();
  const int o = ekf.CloneOffset(0);
  EXPECT_EQ((P.topLeftCorner(ekf.core_dim(), ekf.core_dim()) - P0).norm(), 0.0);
  // The clone's error equals the core's [δθ, δp] at cloning: same rows, same block.
  EXPECT_EQ((P.block(o, 0, 3, ekf.core_dim()) - P0.middleRows(kEkfTheta, 3)).norm(), 0.0);
  EXPECT_EQ((P.block(o + 3, 0, 3, ekf.core_dim()) - P0.middleRows(kEkfP, 3)).norm(), 0.0);
  EXPECT_EQ((P.block<3, 3>(o, o) - P0.block<3, 3>(kEkfTheta, kEkfTheta)).norm(), 0.0);
  EXPECT_EQ((P.block<3, 3>(o + 3, o + 3) - P0.block<3, 3>(kEkfP, kEkfP)).norm(), 0.0);
  EXPECT_EQ((P - P.transpose()).norm(), 0.0);
}

// Propagation moves the core and its cross terms, never a clone's own covariance; and the core
// evolves exactly as in a filter without clones.
TEST(ErrorStateEkf, PropagationLeavesClonesAndTheCoreAsWithoutThem) {
  ErrorStateEkf with = Started(), without = Started();
  Feed(&with, 20);
  Feed(&without, 20);
  with.AddClone();
  const int o = with.CloneOffset(0);
  const Eigen::Matrix<double, 6, 6> clone_block = with.covariance().block<6, 6>(o, o);
  Feed(&with, 100);
  Feed(&without, 100);
  EXPECT_EQ((with.covariance().block<6, 6>(o, o) - clone_block).norm(), 0.0);
  EXPECT_LT(
      (with.covariance().topLeftCorner(with.core_dim(), with.core_dim()) - without.covariance())
          .norm(),
      1e-15 * without.covariance().norm());
  EXPECT_EQ(EkfBoxMinus(with.state(), without.state()).norm(), 0.0);
  // The clone and the current pose decorrelate as the state moves on: the joint covariance
  // stays positive definite.
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(with.covariance()).info(), Eigen::Success);
}

TEST(ErrorStateEkf, RetiringClonesMarginalizesThemAndKeepsTheRest) {
  ErrorStateEkf ekf = Started();
  std::vector<Timestamp> times;
  for (int k = 0; k < 5; ++k) {
    Feed(&ekf, 20);
    ekf.AddClone();
    times.push_back(ekf.state().t_ns);
  }
  ASSERT_EQ(ekf.dim(), ekf.core_dim() + 5 * kEkfCloneDim);
  const Eigen::MatrixXd P = ekf.covariance();
  ekf.RetireClonesBefore(times[2]);  // the two oldest go
  ASSERT_EQ(ekf.clones().size(), 3u);
  EXPECT_EQ(ekf.clones().front().t_ns, times[2]);
  ASSERT_EQ(ekf.dim(), ekf.core_dim() + 3 * kEkfCloneDim);
  const Eigen::MatrixXd& Q = ekf.covariance();
  const int kept = ekf.CloneOffset(2);
  EXPECT_EQ((Q.topLeftCorner(ekf.core_dim(), ekf.core_dim()) -
             P.topLeftCorner(ekf.core_dim(), ekf.core_dim()))
                .norm(),
            0.0);
  EXPECT_EQ((Q.bottomRightCorner(18, 18) - P.bottomRightCorner(18, 18)).norm(), 0.0);
  EXPECT_EQ((Q.topRightCorner(ekf.core_dim(), 18) - P.block(0, kept, ekf.core_dim(), 18)).norm(),
            0.0);
  EXPECT_EQ(ekf.FindClone(times[1], 1000), -1);
  EXPECT_EQ(ekf.FindClone(times[3] + 500, 1000), 1);
  ekf.RetireClonesBefore(times[0]);  // nothing older: no change
  EXPECT_EQ(ekf.clones().size(), 3u);
}

// The update in its O(n² m) form equals the dense Joseph form and the textbook gain.
TEST(ErrorStateEkf, UpdateEqualsTheDenseJosephForm) {
  ErrorStateEkf ekf = Started();
  for (int k = 0; k < 3; ++k) {
    Feed(&ekf, 30);
    ekf.AddClone();
  }
  Feed(&ekf, 30);
  const int n = ekf.dim();
  const Eigen::MatrixXd P = ekf.covariance();
  const NavState x0 = ekf.state();
  const EkfClone c0 = ekf.clones()[1];
  Eigen::Vector3d h;
  Eigen::Matrix<double, 3, 6> Hc;
  Eigen::Matrix3d Hp;
  ASSERT_TRUE(PredictCloneDisplacement(c0.q_W_I, c0.p_W_I, x0.p_W_I, &h, &Hc, &Hp));
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, n);
  H.block<3, 6>(0, ekf.CloneOffset(1)) = Hc;
  H.block<3, 3>(0, kEkfP) = Hp;
  const Eigen::Matrix3d R = Eigen::Vector3d(1e-4, 2e-4, 4e-4).asDiagonal();
  const Eigen::Vector3d r(0.004, -0.003, 0.002);
  ASSERT_TRUE(ekf.Update(r, H, R));
  const Eigen::MatrixXd S = H * P * H.transpose() + R;
  const Eigen::MatrixXd K = P * H.transpose() * S.inverse();
  const Eigen::MatrixXd I_KH = Eigen::MatrixXd::Identity(n, n) - K * H;
  const Eigen::MatrixXd P_joseph = I_KH * P * I_KH.transpose() + K * R * K.transpose();
  EXPECT_LT((ekf.covariance() - P_joseph).norm(), 1e-12 * P.norm());
  const Eigen::VectorXd dx = K * r;
  EXPECT_LT((EkfBoxMinus(ekf.state(), x0) - dx.head<kEkfDim>()).norm(), 1e-12);
  EXPECT_LT((ekf.state().b_v - x0.b_v - dx.segment<3>(kEkfBv)).norm(), 1e-12);
  const int o = ekf.CloneOffset(1);
  EXPECT_LT((ekf.clones()[1].p_W_I - c0.p_W_I - dx.segment<3>(o + 3)).norm(), 1e-12);
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(ekf.covariance()).info(), Eigen::Success);
}

// A displacement 1 m off the filter's own prediction fails the χ² gate and leaves the state and
// covariance untouched; one within its σ passes.
TEST(ErrorStateEkf, GateRejectsACorruptedDisplacement) {
  ErrorStateEkf ekf = Started();
  ekf.AddClone();
  Feed(&ekf, 400);
  const EkfClone c = ekf.clones()[0];
  Eigen::Vector3d h;
  Eigen::Matrix<double, 3, 6> Hc;
  Eigen::Matrix3d Hp;
  ASSERT_TRUE(PredictCloneDisplacement(c.q_W_I, c.p_W_I, ekf.state().p_W_I, &h, &Hc, &Hp));
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, ekf.dim());
  H.block<3, 6>(0, ekf.CloneOffset(0)) = Hc;
  H.block<3, 3>(0, kEkfP) = Hp;
  const Eigen::Matrix3d R = 0.05 * 0.05 * Eigen::Matrix3d::Identity();
  const NavState before = ekf.state();
  const Eigen::MatrixXd P0 = ekf.covariance();
  double chi2 = 0;
  EXPECT_FALSE(ekf.Update(Eigen::Vector3d(1.0, 0, 0), H, R, &chi2));
  EXPECT_GT(chi2, 11.34);  // the 99 % quantile of χ²(3)
  EXPECT_EQ(EkfBoxMinus(ekf.state(), before).norm(), 0.0);
  EXPECT_EQ((ekf.covariance() - P0).norm(), 0.0);
  EXPECT_TRUE(ekf.Update(Eigen::Vector3d(0.02, -0.01, 0.0), H, R, &chi2));
  EXPECT_LT(chi2, 11.34);
}

// Linear-Gaussian: with zero rotation rate and no rotation error (its variance 0 and no gyro
// noise) the filter's position/velocity part is a linear system. A closed-form Kalman filter
// over [p, v, b_a] with the same Φ, Q and position measurements gives the same mean and
// covariance at every step.
TEST(ErrorStateEkf, LinearGaussianCaseEqualsTheClosedFormKalmanFilter) {
  EkfOptions o;
  o.init.tilt_sigma_rad = 1e-150;  // rotation error ≈ 0: the model is linear in p, v, b_a
  o.init.yaw_sigma_rad = 1e-150;
  o.init.gyro_bias_sigma = 1e-150;
  o.gate_probability = 0.999999;
  ImuNoiseParams imu;
  imu.gyroscope_noise_density = 1e-150;
  imu.gyroscope_random_walk = 1e-150;
  ErrorStateEkf ekf(o, imu);
  NavState s0;
  s0.t_ns = 0;
  Eigen::Vector3d f_prev(0, 0, 9.81);
  ekf.AddImu(Sample(0, Eigen::Vector3d::Zero(), f_prev));
  ekf.InitializeFromState(s0);

  // Closed form over y = [p, v, b_a] (9): y' = A y + B f, A = [I dt·I −½dt²I; 0 I −dt·I; 0 0 I].
  const double dt = 1.0 / 400.0;
  Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Identity();
  A.block<3, 3>(0, 3) = dt * Eigen::Matrix3d::Identity();
  A.block<3, 3>(0, 6) = -0.5 * dt * dt * Eigen::Matrix3d::Identity();
  A.block<3, 3>(3, 6) = -dt * Eigen::Matrix3d::Identity();
  const double sa2 = imu.accelerometer_noise_density * imu.accelerometer_noise_density;
  const double sb2 = imu.accelerometer_random_walk * imu.accelerometer_random_walk;
  Eigen::Matrix<double, 9, 9> Qd = Eigen::Matrix<double, 9, 9>::Zero();
  Qd.block<3, 3>(0, 0) = sa2 * dt * dt * dt / 3 * Eigen::Matrix3d::Identity();
  Qd.block<3, 3>(0, 3) = Qd.block<3, 3>(3, 0) = 0.5 * sa2 * dt * dt * Eigen::Matrix3d::Identity();
  Qd.block<3, 3>(3, 3) = sa2 * dt * Eigen::Matrix3d::Identity();
  Qd.block<3, 3>(6, 6) = sb2 * dt * Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 9, 1> y = Eigen::Matrix<double, 9, 1>::Zero();
  Eigen::Matrix<double, 9, 9> P = Eigen::Matrix<double, 9, 9>::Zero();
  const int idx[9] = {kEkfP,     kEkfP + 1, kEkfP + 2,  kEkfV,     kEkfV + 1,
                      kEkfV + 2, kEkfBa,    kEkfBa + 1, kEkfBa + 2};
  for (int a = 0; a < 9; ++a)
    for (int b = 0; b < 9; ++b) P(a, b) = ekf.covariance()(idx[a], idx[b]);

  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  const Eigen::Matrix3d Rn = 1e-4 * Eigen::Matrix3d::Identity();
  for (int k = 1; k <= 400; ++k) {
    const Eigen::Vector3d f(0.2 * std::sin(0.05 * k), 0.1, 9.81);
    ekf.AddImu(Sample(FromSeconds(k * dt), Eigen::Vector3d::Zero(), f));
    // The filter holds the two samples' mean over the step.
    const Eigen::Vector3d a_W = 0.5 * (f_prev + f) + imu.GravityW();
    f_prev = f;
    Eigen::Matrix<double, 9, 1> u = Eigen::Matrix<double, 9, 1>::Zero();
    u.head<3>() = 0.5 * dt * dt * a_W;
    u.segment<3>(3) = dt * a_W;
    y = A * y + u;
    P = A * P * A.transpose() + Qd;
    if (k % 10 == 0) {  // a position measurement
      const Eigen::Vector3d z(0.01 * n01(rng), 0.01 * n01(rng), 0.01 * n01(rng));
      Eigen::MatrixXd H = Eigen::MatrixXd::Zero(3, ekf.dim());
      H.block<3, 3>(0, kEkfP).setIdentity();
      ASSERT_TRUE(ekf.Update(z - ekf.state().p_W_I, H, Rn));
      Eigen::Matrix<double, 3, 9> Hy = Eigen::Matrix<double, 3, 9>::Zero();
      Hy.leftCols<3>().setIdentity();
      const Eigen::Matrix3d S = Hy * P * Hy.transpose() + Rn;
      const Eigen::Matrix<double, 9, 3> K = P * Hy.transpose() * S.inverse();
      y += K * (z - y.head<3>());
      P = (Eigen::Matrix<double, 9, 9>::Identity() - K * Hy) * P;
    }
  }
  const NavState& x = ekf.state();
  EXPECT_LT((x.p_W_I - y.head<3>()).norm(), 1e-9);
  EXPECT_LT((x.v_W_I - y.segment<3>(3)).norm(), 1e-9);
  EXPECT_LT((x.b_a - y.tail<3>()).norm(), 1e-9);
  Eigen::Matrix<double, 9, 9> P_ekf;
  for (int a = 0; a < 9; ++a)
    for (int b = 0; b < 9; ++b) P_ekf(a, b) = ekf.covariance()(idx[a], idx[b]);
  EXPECT_LT((P_ekf - P).norm(), 1e-9 * P.norm());
}

}  // namespace
}  // namespace vikd

namespace vikd {
namespace {

// A mixture model in the filter: the first displacement update (1 s after the start, before
// any update has moved the state) uses the mode SelectDisplacementMode picks with the filter's
// own prediction. Every window holds the same IMU data (level, constant velocity), so the
// network's modes are those of one window built here; the filter moves at the velocity of the
// less probable mode, so that the choice differs from the network's.
TEST(EkfDisplacement, MixtureModelUsesTheModeTheFilterPredictionSelects) {
  const DisplacementNetworkOptions no = testing::TinyModesNetworkOptions();
  const DisplacementMeasurement m = testing::OutputOnALevelStillWindow(no);
  ASSERT_EQ(m.modes.size(), 2u);

  EkfOptions o;
  o.use_leg_odometry = false;
  ErrorStateEkf ekf{o, ImuNoiseParams()};
  EkfDisplacementOptions d;
  auto updater =
      std::make_unique<EkfDisplacementUpdater>(std::make_unique<DisplacementNetwork>(no), d);
  const EkfDisplacementUpdater* view = updater.get();
  ekf.AddUpdater(std::move(updater));
  NavState s;
  s.t_ns = 0;
  s.q_W_I = Eigen::Quaterniond(so3::Rz(0.3));
  const int less_probable = 1 - m.mode;
  const Eigen::Vector3d v_H = m.modes[less_probable].d;  // per second
  s.v_W_I = so3::Rz(0.3) * v_H;
  const Eigen::Vector3d gravity_up(0, 0, 9.81);
  ekf.AddImu(Sample(0, Eigen::Vector3d::Zero(), gravity_up));
  ekf.InitializeFromState(s);
  const Timestamp dt = FromSeconds(1.0 / 400.0);
  for (int k = 1; k <= 440; ++k) ekf.AddImu(Sample(k * dt, Eigen::Vector3d::Zero(), gravity_up));
  ASSERT_FALSE(view->records().empty());
  const DisplacementRecord& r = view->records().front();
  EXPECT_LT((r.predicted - v_H).norm(), 1e-6 * (1 + v_H.norm()));
  ASSERT_EQ(SelectDisplacementMode(m, r.predicted, d.mode_prediction_sigma_m), less_probable);
  EXPECT_LT((r.d_network - m.modes[less_probable].d).norm(), 1e-5);
  EXPECT_LT((r.sigma - m.modes[less_probable].log_sigma.array().exp().matrix()).norm(), 1e-5);
  double overridden = -1.0;
  for (const auto& [key, value] : view->Counters()) {
    if (key == "modes_overridden") overridden = value;
  }
  EXPECT_GE(overridden, 1.0);
}

// The oracle in the filter: at constant velocity with the true displacement (no injected
// error, a claimed σ of 1 cm) every update measures exactly the truth, in the truth's heading
// frame, and is accepted; without ground truth no update is made and each is counted.
TEST(EkfDisplacement, OracleMeasuresTheTruthAndNeedsGroundTruth) {
  const Eigen::Vector3d v_H(0.4, -0.1, 0.0);
  const double yaw = 0.3;
  for (bool with_truth : {true, false}) {
    EkfOptions o;
    o.use_leg_odometry = false;
    ErrorStateEkf ekf{o, ImuNoiseParams()};
    EkfDisplacementOptions d;
    d.oracle.enabled = true;
    d.oracle.sigma_xyz_m = Eigen::Vector3d(0.01, 0.01, 0.01);
    DisplacementNetworkOptions no;
    no.model_path = testing::SourcePath("test/learning/fixtures/tiny.onnx");
    auto updater =
        std::make_unique<EkfDisplacementUpdater>(std::make_unique<DisplacementNetwork>(no), d);
    if (with_truth) {
      updater->SetGroundTruth([&](Timestamp t, Eigen::Vector3d* p, Eigen::Quaterniond* q) {
        *p = so3::Rz(yaw) * (ToSeconds(t) * v_H);
        *q = Eigen::Quaterniond(so3::Rz(yaw));
        return true;
      });
    }
    const EkfDisplacementUpdater* view = updater.get();
    ekf.AddUpdater(std::move(updater));
    NavState s;
    s.t_ns = 0;
    s.q_W_I = Eigen::Quaterniond(so3::Rz(yaw));
    s.v_W_I = so3::Rz(yaw) * v_H;
    const Eigen::Vector3d gravity_up(0, 0, 9.81);
    ekf.AddImu(Sample(0, Eigen::Vector3d::Zero(), gravity_up));
    ekf.InitializeFromState(s);
    const Timestamp dt = FromSeconds(1.0 / 400.0);
    for (int k = 1; k <= 800; ++k) ekf.AddImu(Sample(k * dt, Eigen::Vector3d::Zero(), gravity_up));
    double updates = -1.0, no_truth = -1.0;
    for (const auto& [key, value] : view->Counters()) {
      if (key == "updates") updates = value;
      if (key == "skipped_no_truth") no_truth = value;
    }
    if (!with_truth) {
      EXPECT_TRUE(view->records().empty());
      EXPECT_EQ(updates, 0.0);
      EXPECT_GE(no_truth, 20.0);  // 20 Hz over the second after the first window
      continue;
    }
    ASSERT_GE(view->records().size(), 20u);
    EXPECT_EQ(no_truth, 0.0);
    EXPECT_EQ(updates, static_cast<double>(view->records().size()));
    for (const DisplacementRecord& r : view->records()) {
      ASSERT_TRUE(r.has_truth);
      EXPECT_TRUE(r.accepted);
      EXPECT_LT((r.d - r.d_true).norm(), 1e-12);
      EXPECT_LT((r.d_true - v_H * ToSeconds(r.t_end_ns - r.t_start_ns)).norm(), 1e-9);
      EXPECT_LT((r.sigma - Eigen::Vector3d::Constant(0.01)).norm(), 1e-12);
    }
  }
}

}  // namespace
}  // namespace vikd
