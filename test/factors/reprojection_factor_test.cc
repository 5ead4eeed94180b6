#include "vikd/factors/reprojection_factor.h"

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

using Pose = Eigen::Matrix<double, 7, 1>;
using Jac27 = Eigen::Matrix<double, 2, 7, Eigen::RowMajor>;
using Jac23 = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;

Pose MakePose(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  Pose x;
  x.head<3>() = p;
  x.tail<4>() = q.normalized().coeffs();
  return x;
}

Eigen::Isometry3d IsometryOf(const Pose& x) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(Eigen::Vector4d(x.tail<4>())).normalized().toRotationMatrix();
  T.translation() = x.head<3>();
  return T;
}

// The simulator's default camera (sensors.h: 720×540, f = 430 px, radtan), looking forward
// from the IMU (optical z along IMU x), slightly rotated and offset so that every term of the
// extrinsics enters.
PinholeRadtanCamera MakeCamera() {
  return PinholeRadtanCamera(720, 540, 430.0, 431.5, 359.5, 269.5,
                             Eigen::Vector4d(-0.12, 0.02, 2e-4, -1e-4));
}

Eigen::Isometry3d MakeExtrinsics() {
  Eigen::Matrix3d R_I_C;
  R_I_C.col(0) = Eigen::Vector3d(0, -1, 0);  // x_C right = −y_I
  R_I_C.col(1) = Eigen::Vector3d(0, 0, -1);  // y_C down = −z_I
  R_I_C.col(2) = Eigen::Vector3d(1, 0, 0);   // z_C forward = x_I
  Eigen::Isometry3d T_I_C = Eigen::Isometry3d::Identity();
  T_I_C.linear() = R_I_C * so3::Exp(Eigen::Vector3d(0.05, -0.03, 0.02));
  T_I_C.translation() = Eigen::Vector3d(0.25, 0.03, 0.1);
  return T_I_C;
}

std::shared_ptr<const ReprojectionModel> MakeModel() {
  return std::make_shared<const ReprojectionModel>(MakeCamera(), MakeExtrinsics());
}

Pose RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d axis(u(rng), u(rng), u(rng));
  return MakePose(
      Eigen::Vector3d(3 * u(rng), 3 * u(rng), u(rng)),
      Eigen::Quaterniond(so3::Exp(Eigen::Vector3d(0.9 * M_PI * u(rng) * axis.normalized()))));
}

// A point of camera frame C in front of the camera that projects into the image.
Eigen::Vector3d RandomVisiblePoint_C(const PinholeRadtanCamera& camera, std::mt19937& rng,
                                     double min_z = 0.5, double max_z = 20.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(min_z, max_z);
  for (;;) {
    const double z = depth(rng);
    const Eigen::Vector3d p_C(u(rng) * 0.8 * z, u(rng) * 0.6 * z, z);
    Eigen::Vector2d uv;
    if (camera.Project(p_C, &uv) && camera.IsInImage(uv)) return p_C;
  }
}

Eigen::Vector3d WorldPointOf(const ReprojectionModel& model, const Pose& x,
                             const Eigen::Vector3d& p_C) {
  return IsometryOf(x) * model.T_I_C() * p_C;
}

// Projection written independently of the model: p_C = (T_W_I T_I_C)⁻¹ p_W.
Eigen::Vector2d ProjectDirect(const ReprojectionModel& model, const Pose& x,
                              const Eigen::Vector3d& p_W) {
  Eigen::Vector2d uv;
  EXPECT_TRUE(model.camera().Project((IsometryOf(x) * model.T_I_C()).inverse() * p_W, &uv));
  return uv;
}

bool Evaluate(const ReprojectionFactor& f, const Pose& x, const Eigen::Vector3d& p_W,
              Eigen::Vector2d* r, Jac27* J_pose = nullptr, Jac23* J_p_W = nullptr) {
  const double* params[2] = {x.data(), p_W.data()};
  double* jac[2] = {J_pose ? J_pose->data() : nullptr, J_p_W ? J_p_W->data() : nullptr};
  return f.Evaluate(params, r->data(), (J_pose || J_p_W) ? jac : nullptr);
}

bool Evaluate(const InverseDepthReprojectionFactor& f, const Pose& xa, const Pose& xo, double rho,
              Eigen::Vector2d* r, Jac27* J_a = nullptr, Jac27* J_o = nullptr,
              Eigen::Vector2d* J_rho = nullptr) {
  const double* params[3] = {xa.data(), xo.data(), &rho};
  double* jac[3] = {J_a ? J_a->data() : nullptr, J_o ? J_o->data() : nullptr,
                    J_rho ? J_rho->data() : nullptr};
  return f.Evaluate(params, r->data(), (J_a || J_o || J_rho) ? jac : nullptr);
}

// Ridders' differences through the manifolds against the analytic tangent Jacobians, with a
// mixed tolerance |a − b| ≤ tol·(1 + |b|) (as displacement_factor_test: Ceres' purely relative
// test reports round-off on entries that are zero by structure as 100 % errors).
void ExpectJacobiansMatchNumeric(const ceres::CostFunction& factor,
                                 const std::vector<const ceres::Manifold*>& manifolds,
                                 const std::vector<const double*>& params, const std::string& what,
                                 double initial_step = 1e-4) {
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = initial_step;
  ceres::GradientChecker checker(&factor, &manifolds, numeric);
  ceres::GradientChecker::ProbeResults results;
  checker.Probe(params.data(), 1e-7, &results);
  ASSERT_TRUE(results.return_value) << what;
  ASSERT_EQ(results.local_jacobians.size(), params.size());
  for (size_t b = 0; b < params.size(); ++b) {
    const Eigen::MatrixXd& J = results.local_jacobians[b];
    const Eigen::MatrixXd& N = results.local_numeric_jacobians[b];
    const Eigen::MatrixXd err = (J - N).cwiseAbs();
    const Eigen::MatrixXd tol = 1e-6 * (1.0 + N.array().abs()).matrix();
    EXPECT_TRUE((err.array() <= tol.array()).all()) << what << " block " << b << "\nanalytic\n"
                                                    << J << "\nnumeric\n"
                                                    << N << "\n"
                                                    << results.error_log;
  }
}

// An observing node near the anchor (rotated a little) that sees p_W at least 1 m in front.
Pose NearbyObservingPose(const ReprojectionModel& model, const Pose& xa, const Eigen::Vector3d& p_W,
                         std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  for (;;) {
    const Eigen::Vector3d step = 0.5 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Eigen::Vector3d tilt = 0.1 * Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Pose xo =
        MakePose(xa.head<3>() + step, Eigen::Quaterniond(IsometryOf(xa).linear() * so3::Exp(tilt)));
    if (((IsometryOf(xo) * model.T_I_C()).inverse() * p_W).z() > 1.0) return xo;
  }
}

TEST(ReprojectionFactor, GradientCheckerWithPoseManifold) {
  std::mt19937 rng(31);
  const auto model = MakeModel();
  PoseManifold manifold;
  std::uniform_real_distribution<double> noise(-3.0, 3.0);
  for (int trial = 0; trial < 40; ++trial) {
    const Pose x = RandomPose(rng);
    // Near (0.3 m) to far (60 m) points, and a measurement a few pixels off the prediction.
    const double max_z = trial < 30 ? 20.0 : 60.0;
    const Eigen::Vector3d p_W =
        WorldPointOf(*model, x, RandomVisiblePoint_C(model->camera(), rng, 0.3, max_z));
    const Eigen::Vector2d z =
        ProjectDirect(*model, x, p_W) + Eigen::Vector2d(noise(rng), noise(rng));
    ReprojectionFactor factor(model, z, 0.8);
    ExpectJacobiansMatchNumeric(factor, {&manifold, nullptr}, {x.data(), p_W.data()},
                                "trial " + std::to_string(trial));
  }
}

// Fixed-bearing inverse depth, and the anchored point (α, β, ρ) with its bearing factor.
TEST(InverseDepthReprojectionFactor, GradientCheckerWithPoseManifold) {
  std::mt19937 rng(32);
  const auto model = MakeModel();
  PoseManifold manifold;
  std::normal_distribution<double> n(0.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const Pose xa = RandomPose(rng);
    const Eigen::Vector3d p_Ca = RandomVisiblePoint_C(model->camera(), rng, 0.5, 30.0);
    const Eigen::Vector3d p_W = WorldPointOf(*model, xa, p_Ca);
    const Pose xo = NearbyObservingPose(*model, xa, p_W, rng);
    // Far points (ρ down to 1e-3, a kilometre) keep their Jacobians exact, too.
    const double rho = trial < 30 ? 1.0 / p_Ca.z() : 1e-3 * (1 + trial % 3);
    const Eigen::Vector3d bearing = p_Ca / p_Ca.z();
    const Eigen::Vector2d z = Eigen::Vector2d(360, 270) + 20 * Eigen::Vector2d(n(rng), n(rng));
    InverseDepthReprojectionFactor factor(model, bearing, z, 0.8);
    // Ridders' first step is 2⁵ × max(initial_step, initial_step·|x|): with 1e-4 it would reach
    // ρ < 0 (behind the anchor, the penalty) from ρ = 1e-3, so start smaller.
    ExpectJacobiansMatchNumeric(factor, {&manifold, &manifold, nullptr},
                                {xa.data(), xo.data(), &rho}, "trial " + std::to_string(trial),
                                1e-5);
    // The anchored point λ = (α, β, ρ) on the same geometry, and its anchor's bearing factor.
    const Eigen::Vector3d lambda(bearing.x(), bearing.y(), rho);
    ExpectJacobiansMatchNumeric(AnchoredPointReprojectionFactor(model, z, 0.8),
                                {&manifold, &manifold, nullptr},
                                {xa.data(), xo.data(), lambda.data()},
                                "anchored point, trial " + std::to_string(trial), 1e-5);
    ExpectJacobiansMatchNumeric(AnchorBearingFactor(model, z, 0.8), {nullptr}, {lambda.data()},
                                "bearing, trial " + std::to_string(trial));
  }
}

// Known value and whitening of the bearing factor: (α, β) = (0, 0) is the principal point, so
// r = ((cx, cy) − z)/σ; d uv/d (α, β) there is diag(fx, fy) (no distortion at the centre), and
// the depth column is zero.
TEST(AnchorBearingFactor, KnownValueAndWhitening) {
  const auto model = MakeModel();
  const AnchorBearingFactor factor(model, Eigen::Vector2d(355.5, 275.5), 2.0);
  const Eigen::Vector3d lambda(0.0, 0.0, 0.25);
  const double* params[1] = {lambda.data()};
  Eigen::Vector2d r;
  Jac23 J;
  double* jac[1] = {J.data()};
  ASSERT_TRUE(factor.Evaluate(params, r.data(), jac));
  EXPECT_NEAR(r.x(), (359.5 - 355.5) / 2.0, 1e-12);
  EXPECT_NEAR(r.y(), (269.5 - 275.5) / 2.0, 1e-12);
  EXPECT_NEAR(J(0, 0), 430.0 / 2.0, 1e-9);
  EXPECT_NEAR(J(1, 1), 431.5 / 2.0, 1e-9);
  EXPECT_NEAR(J(0, 1), 0.0, 1e-9);
  EXPECT_NEAR(J(1, 0), 0.0, 1e-9);
  EXPECT_EQ(J.col(2).norm(), 0.0);
  const Eigen::Vector3d bad(NAN, 0.0, 0.25);
  const double* bad_params[1] = {bad.data()};
  EXPECT_FALSE(factor.Evaluate(bad_params, r.data(), nullptr));
}

// The Jacobians are w.r.t. the stored coordinates as such (the rotation is the sandwich form,
// a function of any non-zero quaternion): central differences in the 7 ambient coordinates, off
// the unit sphere.
TEST(ReprojectionFactor, AmbientJacobianOffTheUnitSphere) {
  std::mt19937 rng(33);
  const auto model = MakeModel();
  for (int trial = 0; trial < 10; ++trial) {
    Pose x = RandomPose(rng);
    const Eigen::Vector3d p_W =
        WorldPointOf(*model, x, RandomVisiblePoint_C(model->camera(), rng, 2.0, 10.0));
    x.tail<4>() *= 1.02;
    ReprojectionFactor factor(model, Eigen::Vector2d(300, 200), 0.8);
    Eigen::Vector2d r;
    Jac27 J;
    Jac23 J_p;
    ASSERT_TRUE(Evaluate(factor, x, p_W, &r, &J, &J_p));
    ASSERT_FALSE(J.isZero(0.0)) << "landmark must stay in front off the sphere";
    const double h = 1e-6;
    for (int k = 0; k < 7; ++k) {
      Pose p = x, m = x;
      p[k] += h;
      m[k] -= h;
      Eigen::Vector2d rp, rm;
      ASSERT_TRUE(Evaluate(factor, p, p_W, &rp));
      ASSERT_TRUE(Evaluate(factor, m, p_W, &rm));
      EXPECT_LT((J.col(k) - (rp - rm) / (2 * h)).norm(), 1e-5 * (1 + J.col(k).norm())) << k;
    }
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d p = p_W, m = p_W;
      p[k] += h;
      m[k] -= h;
      Eigen::Vector2d rp, rm;
      ASSERT_TRUE(Evaluate(factor, x, p, &rp));
      ASSERT_TRUE(Evaluate(factor, x, m, &rm));
      EXPECT_LT((J_p.col(k) - (rp - rm) / (2 * h)).norm(), 1e-5 * (1 + J_p.col(k).norm())) << k;
    }
  }
}

// Ground truth: the pixel of the true landmark gives a zero residual.
TEST(ReprojectionFactor, ZeroResidualAtGroundTruth) {
  std::mt19937 rng(34);
  const auto model = MakeModel();
  for (int trial = 0; trial < 20; ++trial) {
    const Pose x = RandomPose(rng);
    const Eigen::Vector3d p_W = WorldPointOf(*model, x, RandomVisiblePoint_C(model->camera(), rng));
    ReprojectionFactor factor(model, ProjectDirect(*model, x, p_W), 0.8);
    Eigen::Vector2d r;
    ASSERT_TRUE(Evaluate(factor, x, p_W, &r));
    EXPECT_LT(r.norm(), 1e-9) << trial;
  }
}

TEST(InverseDepthReprojectionFactor, ZeroResidualAtGroundTruth) {
  std::mt19937 rng(35);
  const auto model = MakeModel();
  for (int trial = 0; trial < 20; ++trial) {
    const Pose xa = RandomPose(rng);
    const Eigen::Vector3d p_Ca = RandomVisiblePoint_C(model->camera(), rng);
    const Eigen::Vector3d p_W = WorldPointOf(*model, xa, p_Ca);
    const Pose xo = NearbyObservingPose(*model, xa, p_W, rng);
    // The bearing of the anchor's pixel, as the front-end gets it.
    Eigen::Vector2d uv_a;
    Eigen::Vector3d bearing;
    ASSERT_TRUE(model->camera().Project(p_Ca, &uv_a));
    ASSERT_TRUE(model->camera().Unproject(uv_a, &bearing));
    InverseDepthReprojectionFactor factor(model, bearing, ProjectDirect(*model, xo, p_W), 0.8);
    Eigen::Vector2d r;
    ASSERT_TRUE(Evaluate(factor, xa, xo, 1.0 / p_Ca.z(), &r));
    EXPECT_LT(r.norm(), 1e-8) << trial;
    // The anchored point of the same landmark: both of its factors vanish, and off the truth its
    // observation factor is the world-point factor of the same point.
    const Eigen::Vector3d lambda(p_Ca.x() / p_Ca.z(), p_Ca.y() / p_Ca.z(), 1.0 / p_Ca.z());
    const double* lambda_only[1] = {lambda.data()};
    ASSERT_TRUE(AnchorBearingFactor(model, uv_a, 0.8).Evaluate(lambda_only, r.data(), nullptr));
    EXPECT_LT(r.norm(), 1e-9) << trial;
    const double* anchored[3] = {xa.data(), xo.data(), lambda.data()};
    ASSERT_TRUE(AnchoredPointReprojectionFactor(model, ProjectDirect(*model, xo, p_W), 0.8)
                    .Evaluate(anchored, r.data(), nullptr));
    EXPECT_LT(r.norm(), 1e-8) << trial;
    Eigen::Vector2d r_w;
    const Eigen::Vector2d z_off(350.0, 250.0);
    ASSERT_TRUE(Evaluate(ReprojectionFactor(model, z_off, 0.8), xo, p_W, &r_w));
    ASSERT_TRUE(
        AnchoredPointReprojectionFactor(model, z_off, 0.8).Evaluate(anchored, r.data(), nullptr));
    EXPECT_LT((r - r_w).norm(), 1e-8 * (1 + r_w.norm())) << trial;
    // The model's conversion gives the same landmark.
    Eigen::Vector3d bearing_conv;
    double rho = 0.0;
    ASSERT_TRUE(model->WorldToInverseDepth(xa.data(), p_W, &bearing_conv, &rho));
    EXPECT_LT((bearing_conv - bearing).norm(), 1e-9);
    EXPECT_NEAR(rho, 1.0 / p_Ca.z(), 1e-12);
    Eigen::Vector3d p_W_back;
    ASSERT_TRUE(model->InverseDepthToWorld(bearing_conv, xa.data(), rho, &p_W_back));
    EXPECT_LT((p_W_back - p_W).norm(), 1e-9 * (1 + p_W.norm()));
  }
}

// The two parametrizations are one model: at p_W(ρ) = T_W_Ia T_I_C b/ρ the residuals agree, so
// do d r/d pose_o, and d r/d ρ = d r/d p_W · d p_W/d ρ with d p_W/d ρ = −R_W_Ia R_I_C b/ρ².
TEST(InverseDepthReprojectionFactor, AgreesWithTheWorldPointFactor) {
  std::mt19937 rng(36);
  const auto model = MakeModel();
  for (int trial = 0; trial < 20; ++trial) {
    const Pose xa = RandomPose(rng);
    const Eigen::Vector3d p_Ca = RandomVisiblePoint_C(model->camera(), rng);
    const Eigen::Vector3d bearing = p_Ca / p_Ca.z();
    const double rho = 1.0 / p_Ca.z() * (trial % 2 == 0 ? 1.0 : 1.3);
    Eigen::Vector3d p_W;
    ASSERT_TRUE(model->InverseDepthToWorld(bearing, xa.data(), rho, &p_W));
    const Pose xo = NearbyObservingPose(*model, xa, p_W, rng);
    const Eigen::Vector2d z(350.0, 250.0);
    ReprojectionFactor world(model, z, 0.8);
    InverseDepthReprojectionFactor inverse_depth(model, bearing, z, 0.8);
    Eigen::Vector2d r_w, r_i, J_rho;
    Jac27 J_pose_w, J_a, J_o;
    Jac23 J_p_W;
    ASSERT_TRUE(Evaluate(world, xo, p_W, &r_w, &J_pose_w, &J_p_W));
    ASSERT_TRUE(Evaluate(inverse_depth, xa, xo, rho, &r_i, &J_a, &J_o, &J_rho));
    EXPECT_LT((r_w - r_i).norm(), 1e-8 * (1 + r_w.norm())) << trial;
    EXPECT_LT((J_pose_w - J_o).norm(), 1e-8 * (1 + J_o.norm())) << trial;
    const Eigen::Vector3d d_p_W_d_rho =
        -(IsometryOf(xa).linear() * model->T_I_C().linear() * bearing) / (rho * rho);
    EXPECT_LT((J_p_W * d_p_W_d_rho - J_rho).norm(), 1e-8 * (1 + J_rho.norm())) << trial;
  }
}

// Hand-computed: pinhole (fx 500, fy 400, c (320, 240)), camera = IMU frame, yaw 90°:
// p_I = Rz(90°)ᵀ ((1.5, 1, 2) − (1, 0, 0)) = (1, −0.5, 2), so uv = (320 + 500·0.5, 240 − 400·0.25)
// = (570, 140); with z = (565, 142) and σ = 2, r = (2.5, −1).
// d uv/d p_C = [fx/Z, 0, −fx X/Z²; 0, fy/Z, −fy Y/Z²] = [250, 0, −125; 0, 200, 50], and
// d p_C/d p_W = Rz(90°)ᵀ, so d r/d p_W = [0, 250, −125; −200, 0, 50]/2 = −d r/d p_W_I.
TEST(ReprojectionFactor, KnownValue) {
  const PinholeRadtanCamera camera(640, 480, 500.0, 400.0, 320.0, 240.0, Eigen::Vector4d::Zero());
  const auto model =
      std::make_shared<const ReprojectionModel>(camera, Eigen::Isometry3d::Identity());
  const Pose x = MakePose(Eigen::Vector3d(1, 0, 0), Eigen::Quaterniond(so3::Rz(M_PI / 2)));
  const Eigen::Vector3d p_W(1.5, 1.0, 2.0);
  ReprojectionFactor factor(model, Eigen::Vector2d(565, 142), 2.0);
  Eigen::Vector2d r;
  Jac27 J_pose;
  Jac23 J_p_W;
  ASSERT_TRUE(Evaluate(factor, x, p_W, &r, &J_pose, &J_p_W));
  EXPECT_NEAR(r.x(), 2.5, 1e-12);
  EXPECT_NEAR(r.y(), -1.0, 1e-12);
  Jac23 expected;
  expected << 0.0, 125.0, -62.5, -100.0, 0.0, 25.0;
  EXPECT_LT((J_p_W - expected).norm(), 1e-10);
  EXPECT_LT((J_pose.leftCols<3>() + expected).norm(), 1e-10);
  // The extrinsics enter: a camera 0.5 m ahead along the IMU x axis sees p_C = (0.5, −0.5, 2),
  // u = 320 + 500·0.25 = 445.
  Eigen::Isometry3d T_I_C = Eigen::Isometry3d::Identity();
  T_I_C.translation() = Eigen::Vector3d(0.5, 0, 0);
  ReprojectionFactor offset(std::make_shared<const ReprojectionModel>(camera, T_I_C),
                            Eigen::Vector2d(441, 150), 2.0);
  ASSERT_TRUE(Evaluate(offset, x, p_W, &r));
  EXPECT_NEAR(r.x(), 2.0, 1e-12);
  EXPECT_NEAR(r.y(), -5.0, 1e-12);
}

// Hand-computed: anchor at the origin (camera = IMU), b = (0.5, −0.25, 1), ρ = 0.5, so
// p_W = (1, −0.5, 2); seen from (1, 0, 0): p_Co = (0, −0.5, 2), uv = (320, 140). At ρ = 0 the
// point is at infinity: a pure translation leaves it at the anchor's pixel (570, 140), the
// positions do not enter (zero columns), and d h/d ρ = p_a − p_o = (−1, 0, 0) gives
// d uv/d ρ = d π/d h · (−1, 0, 0) = (−fx/h_z, 0) = (−500, 0).
TEST(InverseDepthReprojectionFactor, KnownValue) {
  const PinholeRadtanCamera camera(640, 480, 500.0, 400.0, 320.0, 240.0, Eigen::Vector4d::Zero());
  const auto model =
      std::make_shared<const ReprojectionModel>(camera, Eigen::Isometry3d::Identity());
  const Pose xa = MakePose(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
  const Pose xo = MakePose(Eigen::Vector3d(1, 0, 0), Eigen::Quaterniond::Identity());
  const Eigen::Vector3d bearing(0.5, -0.25, 1.0);
  InverseDepthReprojectionFactor factor(model, bearing, Eigen::Vector2d(318, 141), 2.0);
  Eigen::Vector2d r, J_rho;
  Jac27 J_a, J_o;
  ASSERT_TRUE(Evaluate(factor, xa, xo, 0.5, &r));
  EXPECT_NEAR(r.x(), 1.0, 1e-12);
  EXPECT_NEAR(r.y(), -0.5, 1e-12);
  InverseDepthReprojectionFactor at_infinity(model, bearing, Eigen::Vector2d(570, 140), 2.0);
  ASSERT_TRUE(Evaluate(at_infinity, xa, xo, 0.0, &r, &J_a, &J_o, &J_rho));
  EXPECT_LT(r.norm(), 1e-12);
  EXPECT_TRUE(J_a.leftCols<3>().isZero(0.0));
  EXPECT_TRUE(J_o.leftCols<3>().isZero(0.0));
  EXPECT_FALSE(J_o.rightCols<4>().isZero(0.0));  // rotations still do
  EXPECT_NEAR(J_rho.x(), -250.0, 1e-10);
  EXPECT_NEAR(J_rho.y(), 0.0, 1e-10);
  // A bearing given at another scale is the same ray.
  InverseDepthReprojectionFactor scaled(model, 3.0 * bearing, Eigen::Vector2d(318, 141), 2.0);
  ASSERT_TRUE(Evaluate(scaled, xa, xo, 0.5, &r));
  EXPECT_NEAR(r.x(), 1.0, 1e-12);
}

// The residual is whitened: Ceres' cost is ½‖r‖², r = (π − z)/σ, and r and J scale with 1/σ.
TEST(ReprojectionFactor, WhiteningCostIsHalfSquaredNorm) {
  std::mt19937 rng(37);
  const auto model = MakeModel();
  Pose x = RandomPose(rng);
  Eigen::Vector3d p_W = WorldPointOf(*model, x, RandomVisiblePoint_C(model->camera(), rng));
  const Eigen::Vector2d z = ProjectDirect(*model, x, p_W) + Eigen::Vector2d(4.0, -2.5);
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  ReprojectionFactor factor(model, z, 0.8);
  PoseManifold manifold;
  problem.AddResidualBlock(&factor, nullptr, x.data(), p_W.data());
  problem.SetManifold(x.data(), &manifold);
  double cost = 0.0;
  ASSERT_TRUE(
      problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr));
  Eigen::Vector2d r, r2;
  Jac27 J, J2;
  ASSERT_TRUE(Evaluate(factor, x, p_W, &r, &J));
  EXPECT_NEAR(cost, 0.5 * r.squaredNorm(), 1e-12 * (1 + cost));
  EXPECT_LT((r - (ProjectDirect(*model, x, p_W) - z) / 0.8).norm(), 1e-9);
  ReprojectionFactor twice(model, z, 1.6);
  ASSERT_TRUE(Evaluate(twice, x, p_W, &r2, &J2));
  EXPECT_LT((r - 2.0 * r2).norm(), 1e-12 * (1 + r.norm()));
  EXPECT_LT((J - 2.0 * J2).norm(), 1e-12 * (1 + J.norm()));
}

// T_I_C = T_B_I⁻¹ T_B_C from calibration.yaml's structs, σ = the camera's pixel_noise.
TEST(ReprojectionFactor, ExtrinsicsAndPixelNoiseFromCalibration) {
  ImuCalibration imu;
  imu.T_B_I.linear() = so3::Exp(Eigen::Vector3d(0.02, -0.01, 0.3));
  imu.T_B_I.translation() = Eigen::Vector3d(0.1, -0.05, 0.02);
  CameraCalibration cam;
  cam.width = 720;
  cam.height = 540;
  cam.fx = cam.fy = 430.0;
  cam.cx = 359.5;
  cam.cy = 269.5;
  cam.distortion = Eigen::Vector4d(-0.12, 0.02, 2e-4, -1e-4);
  cam.T_B_C = Eigen::Isometry3d(MakeExtrinsics());
  cam.pixel_noise = 0.8;
  const auto model = std::make_shared<const ReprojectionModel>(imu, cam);
  EXPECT_LT((model->T_I_C().matrix() - (imu.T_B_I.inverse() * cam.T_B_C).matrix()).norm(), 1e-12);
  const Pose x = MakePose(Eigen::Vector3d(1, 2, 0.5), Eigen::Quaterniond(so3::Rz(0.4)));
  const Eigen::Vector3d p_C(0.4, -0.2, 3.0);
  // p_W through the base frame: T_W_B = T_W_I T_B_I⁻¹.
  const Eigen::Isometry3d T_W_B = IsometryOf(x) * imu.T_B_I.inverse();
  const Eigen::Vector3d p_W = T_W_B * cam.T_B_C * p_C;
  Eigen::Vector2d uv;
  ASSERT_TRUE(model->camera().Project(p_C, &uv));
  const Eigen::Vector2d z = uv + Eigen::Vector2d(0.8, -1.6);
  ReprojectionFactor factor(model, z, cam.pixel_noise);
  Eigen::Vector2d r;
  ASSERT_TRUE(Evaluate(factor, x, p_W, &r));
  EXPECT_NEAR(r.x(), -1.0, 1e-9);
  EXPECT_NEAR(r.y(), 2.0, 1e-9);
}

// Behind the camera, or closer than min_depth: a defined outcome, not a numerical failure (see
// the header): the constant penalty (image diagonal / σ, split over both components) and zero
// Jacobians, and Evaluate returns true.
TEST(ReprojectionFactor, BehindOrTooCloseGivesThePenaltyWithZeroJacobians) {
  const auto model = MakeModel();
  const Pose x = MakePose(Eigen::Vector3d(0.3, -0.2, 0.5), Eigen::Quaterniond(so3::Rz(0.7)));
  const double sigma = 0.8;
  ReprojectionFactor factor(model, Eigen::Vector2d(100, 100), sigma);
  const double penalty = std::hypot(720.0, 540.0) / sigma;
  EXPECT_DOUBLE_EQ(BehindCameraPenaltyPx(model->camera()), std::hypot(720.0, 540.0));
  const double min_depth = model->min_depth();
  EXPECT_EQ(min_depth, kDefaultMinLandmarkDepth);
  for (const Eigen::Vector3d& p_C :
       {Eigen::Vector3d(0.1, 0.2, -2.0), Eigen::Vector3d(0.0, 0.0, 0.0),
        Eigen::Vector3d(1e-3, 1e-3, 0.5 * min_depth), Eigen::Vector3d(0.0, 0.0, -1e-9)}) {
    const Eigen::Vector3d p_W = WorldPointOf(*model, x, p_C);
    Eigen::Vector2d r;
    Jac27 J_pose;
    Jac23 J_p_W;
    J_pose.setConstant(7.0);
    J_p_W.setConstant(7.0);
    ASSERT_TRUE(Evaluate(factor, x, p_W, &r, &J_pose, &J_p_W)) << p_C.transpose();
    EXPECT_NEAR(r.norm(), penalty, 1e-9 * penalty);
    EXPECT_NEAR(r.x(), r.y(), 1e-12 * penalty);
    EXPECT_TRUE(J_pose.isZero(0.0));
    EXPECT_TRUE(J_p_W.isZero(0.0));
    Eigen::Vector2d uv;
    EXPECT_EQ(model->ProjectWorldPoint(x.data(), p_W.data(), &uv),
              ReprojectionStatus::kBehindCamera);
  }
  // At min_depth (with round-off margin) the point is in front: a normal residual.
  const Eigen::Vector3d p_W = WorldPointOf(*model, x, Eigen::Vector3d(0, 0, 1.001 * min_depth));
  Eigen::Vector2d r, uv;
  Jac27 J_pose;
  ASSERT_TRUE(Evaluate(factor, x, p_W, &r, &J_pose));
  EXPECT_FALSE(J_pose.isZero(0.0));
  EXPECT_EQ(model->ProjectWorldPoint(x.data(), p_W.data(), &uv), ReprojectionStatus::kOk);
  EXPECT_STREQ(ToString(ReprojectionStatus::kBehindCamera), "behind_camera");
}

TEST(InverseDepthReprojectionFactor, BehindOrTooCloseGivesThePenalty) {
  const auto model = MakeModel();
  const Pose xa = MakePose(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
  // The observing node 0.5 m forward (IMU x = camera z).
  const Pose xo = MakePose(Eigen::Vector3d(0.5, 0, 0), Eigen::Quaterniond::Identity());
  const Eigen::Vector3d bearing(0.1, -0.05, 1.0);
  InverseDepthReprojectionFactor factor(model, bearing, Eigen::Vector2d(400, 250), 0.8);
  const double penalty = std::hypot(720.0, 540.0) / 0.8;
  const double max_rho = 1.0 / model->min_depth();
  // ρ < 0: behind the anchor; ρ > 1/min_depth: too close to it; ρ = 2.5 (0.4 m): the node 0.5 m
  // forward has passed the point, which is behind it.
  for (const double rho : {-0.1, -1e-12, 1.01 * max_rho, 2.5}) {
    Eigen::Vector2d r, J_rho;
    Jac27 J_a, J_o;
    J_rho.setConstant(7.0);
    ASSERT_TRUE(Evaluate(factor, xa, xo, rho, &r, &J_a, &J_o, &J_rho)) << rho;
    EXPECT_NEAR(r.norm(), penalty, 1e-9 * penalty) << rho;
    EXPECT_TRUE(J_a.isZero(0.0) && J_o.isZero(0.0) && J_rho.isZero(0.0)) << rho;
  }
  // In front of both, including the point at infinity.
  for (const double rho : {0.0, 1e-6, 0.5, 1.5}) {
    Eigen::Vector2d r, J_rho;
    Jac27 J_a, J_o;
    ASSERT_TRUE(Evaluate(factor, xa, xo, rho, &r, &J_a, &J_o, &J_rho)) << rho;
    EXPECT_LT(r.norm(), 0.9 * penalty) << rho;
    EXPECT_FALSE(J_o.isZero(0.0)) << rho;
  }
}

// Why the penalty: it is above the cost of every observation whose landmark projects into the
// image, so a step that moves a landmark behind a camera raises the cost (and is rejected), and
// "behind the camera" is never a minimum. Checked against landmarks at the far image corners.
TEST(ReprojectionFactor, PenaltyExceedsTheCostOfAnyInImageProjection) {
  const auto model = MakeModel();
  const Pose x = MakePose(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
  ceres::CauchyLoss cauchy(1.0);
  for (const Eigen::Vector2d& z : {Eigen::Vector2d(0, 0), Eigen::Vector2d(719.9, 539.9),
                                   Eigen::Vector2d(0, 539.9), Eigen::Vector2d(360, 270)}) {
    ReprojectionFactor factor(model, z, 0.8);
    Eigen::Vector2d r_behind;
    ASSERT_TRUE(Evaluate(factor, x, WorldPointOf(*model, x, Eigen::Vector3d(0, 0, -3)), &r_behind));
    for (const Eigen::Vector2d& uv : {Eigen::Vector2d(0, 0), Eigen::Vector2d(719.9, 539.9),
                                      Eigen::Vector2d(719.9, 0), Eigen::Vector2d(0, 539.9)}) {
      Eigen::Vector3d ray;
      ASSERT_TRUE(model->camera().Unproject(uv, &ray));
      Eigen::Vector2d r;
      ASSERT_TRUE(Evaluate(factor, x, WorldPointOf(*model, x, 4.0 * ray), &r));
      EXPECT_GT(r_behind.squaredNorm(), r.squaredNorm());
      double rho_behind[3], rho_in[3];
      cauchy.Evaluate(r_behind.squaredNorm(), rho_behind);
      cauchy.Evaluate(r.squaredNorm(), rho_in);
      EXPECT_GT(rho_behind[0], rho_in[0]);
    }
  }
}

// A landmark behind one of the cameras at the start point does not fail the solve (as false
// from Evaluate would): the other observations still move it, and the solution is usable.
TEST(ReprojectionFactor, SolveWithALandmarkBehindOneCameraDoesNotFail) {
  const auto model = MakeModel();
  std::vector<Pose> poses;
  for (int k = 0; k < 3; ++k) {
    poses.push_back(
        MakePose(Eigen::Vector3d(0.2 * k, 0.05 * k, 0), Eigen::Quaterniond(so3::Rz(0.05 * k))));
  }
  const Eigen::Vector3d p_W_true = WorldPointOf(*model, poses[0], Eigen::Vector3d(0.3, 0.1, 4.0));
  // A fourth camera looks the other way: the landmark is behind it.
  poses.push_back(MakePose(Eigen::Vector3d(0, 0, 0), Eigen::Quaterniond(so3::Rz(M_PI))));
  Eigen::Vector3d p_W = p_W_true + Eigen::Vector3d(0.3, -0.2, 0.1);
  ceres::Problem problem;
  int behind_count = 0;
  for (Pose& x : poses) {
    // The camera facing away observed something (a wrong association): any pixel.
    const bool behind = ((IsometryOf(x) * model->T_I_C()).inverse() * p_W).z() < 0.0;
    behind_count += behind ? 1 : 0;
    const Eigen::Vector2d z =
        behind ? Eigen::Vector2d(360, 270) : ProjectDirect(*model, x, p_W_true);
    problem.AddResidualBlock(new ReprojectionFactor(model, z, 0.8), new ceres::CauchyLoss(1.0),
                             x.data(), p_W.data());
    problem.SetManifold(x.data(), new PoseManifold);
    problem.SetParameterBlockConstant(x.data());
  }
  ASSERT_EQ(behind_count, 1);
  ceres::Solver::Options so;
  so.max_num_iterations = 50;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  EXPECT_NE(summary.termination_type, ceres::FAILURE) << summary.FullReport();
  EXPECT_TRUE(summary.IsSolutionUsable());
  EXPECT_LT((p_W - p_W_true).norm(), 1e-6) << summary.BriefReport();
}

TEST(ReprojectionFactor, NonFiniteInputAndZeroQuaternionReturnFalse) {
  const auto model = MakeModel();
  const Pose x = MakePose(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity());
  const Eigen::Vector3d p_W = WorldPointOf(*model, x, Eigen::Vector3d(0.1, 0.1, 3.0));
  ReprojectionFactor factor(model, Eigen::Vector2d(300, 200), 0.8);
  Eigen::Vector2d r;
  ASSERT_TRUE(Evaluate(factor, x, p_W, &r));
  for (int k = 0; k < 7; ++k) {
    Pose bad = x;
    bad[k] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_FALSE(Evaluate(factor, bad, p_W, &r)) << k;
  }
  Eigen::Vector3d bad_p = p_W;
  bad_p.y() = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(Evaluate(factor, x, bad_p, &r));
  Pose zero_q = x;
  zero_q.tail<4>().setZero();
  EXPECT_FALSE(Evaluate(factor, zero_q, p_W, &r));

  InverseDepthReprojectionFactor id(model, Eigen::Vector3d(0.1, 0.0, 1.0),
                                    Eigen::Vector2d(300, 200), 0.8);
  const Pose xo = MakePose(Eigen::Vector3d(0.2, 0, 0), Eigen::Quaterniond::Identity());
  ASSERT_TRUE(Evaluate(id, x, xo, 0.3, &r));
  EXPECT_FALSE(Evaluate(id, x, xo, std::numeric_limits<double>::quiet_NaN(), &r));
  EXPECT_FALSE(Evaluate(id, zero_q, xo, 0.3, &r));
  EXPECT_FALSE(Evaluate(id, x, zero_q, 0.3, &r));
  Pose nan_pose = xo;
  nan_pose[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(Evaluate(id, x, nan_pose, 0.3, &r));
}

// From a landmark initialized 30 % too far, Levenberg-Marquardt recovers it with either
// parametrization (poses fixed, noise-free pixels).
TEST(ReprojectionFactor, SolveRecoversTheLandmarkInBothParametrizations) {
  const auto model = MakeModel();
  std::vector<Pose> poses;
  for (int k = 0; k < 5; ++k) {
    poses.push_back(MakePose(Eigen::Vector3d(0.1 * k, 0.02 * std::sin(k), 0.01 * k),
                             Eigen::Quaterniond(so3::Rz(0.02 * k))));
  }
  const Eigen::Vector3d p_Ca(1.5, -0.4, 6.0);
  const Eigen::Vector3d p_W_true = WorldPointOf(*model, poses[0], p_Ca);
  Eigen::Vector3d p_W = WorldPointOf(*model, poses[0], 1.3 * p_Ca);
  double rho = 1.0 / (1.3 * p_Ca.z());
  ceres::Problem world, inverse_depth;
  for (size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Vector2d z = ProjectDirect(*model, poses[k], p_W_true);
    world.AddResidualBlock(new ReprojectionFactor(model, z, 0.8), nullptr, poses[k].data(),
                           p_W.data());
    world.SetParameterBlockConstant(poses[k].data());
    if (k == 0) continue;  // the anchor's observation defines the bearing
    inverse_depth.AddResidualBlock(
        new InverseDepthReprojectionFactor(model, p_Ca / p_Ca.z(), z, 0.8), nullptr,
        poses[0].data(), poses[k].data(), &rho);
    inverse_depth.SetParameterBlockConstant(poses[0].data());
    inverse_depth.SetParameterBlockConstant(poses[k].data());
  }
  ceres::Solver::Options so;
  so.max_num_iterations = 50;
  so.function_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &world, &summary);
  EXPECT_LT((p_W - p_W_true).norm(), 1e-6) << summary.BriefReport();
  ceres::Solve(so, &inverse_depth, &summary);
  EXPECT_NEAR(rho, 1.0 / p_Ca.z(), 1e-8) << summary.BriefReport();
}

// ---- World point or inverse depth: a measurement (docs/estimation.md "Visual factors") ----
//
// A window of 10 keyframes of a robot walking forward at 1 m/s with 20 Hz keyframes (5 cm apart,
// 1 cm sway, 10 mrad yaw wobble), the simulator's camera (σ = 0.8 px), one landmark 25° left of
// the heading and 5° up at depth Z, seen from every keyframe; the first keyframe anchors it.
struct WalkingWindow {
  std::vector<Pose> poses;
  Eigen::Vector3d p_Ca;  // the landmark in the anchor camera
  Eigen::Vector3d p_W;
  std::vector<Eigen::Vector2d> z;
};

WalkingWindow MakeWalkingWindow(const ReprojectionModel& model, double depth) {
  WalkingWindow w;
  for (int k = 0; k < 10; ++k) {
    w.poses.push_back(MakePose(Eigen::Vector3d(0.05 * k, 0.01 * std::sin(1.7 * k), 0.45),
                               Eigen::Quaterniond(so3::Rz(0.01 * std::sin(1.3 * k)))));
  }
  // Direction in the anchor camera (x right, y down, z forward): 25° left, 5° up.
  const Eigen::Vector3d dir(-std::tan(25.0 * M_PI / 180), -std::tan(5.0 * M_PI / 180), 1.0);
  w.p_Ca = depth * dir;
  w.p_W = WorldPointOf(model, w.poses[0], w.p_Ca);
  for (const Pose& x : w.poses) w.z.push_back(ProjectDirect(model, x, w.p_W));
  return w;
}

// Tangent Jacobian of a pose block from the stored one.
Eigen::Matrix<double, 2, 6> Tangent(const Jac27& J, const Pose& x) {
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
  PoseManifold().PlusJacobian(x.data(), P.data());
  return J * P;
}

// H = JᵀJ of the window in tangent coordinates (6 per pose, then the landmark's 3 or 1), with a
// prior on every pose (σ 1 cm, 2 mrad) standing in for the IMU and leg factors, at the truth.
Eigen::MatrixXd WindowInformation(const std::shared_ptr<const ReprojectionModel>& model,
                                  const WalkingWindow& w, bool inverse_depth) {
  const int n = static_cast<int>(w.poses.size());
  const int m = inverse_depth ? 1 : 3;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6 * n + m, 6 * n + m);
  for (int k = 0; k < n; ++k) {
    H.block<3, 3>(6 * k, 6 * k) += Eigen::Matrix3d::Identity() / (0.01 * 0.01);
    H.block<3, 3>(6 * k + 3, 6 * k + 3) += Eigen::Matrix3d::Identity() / (0.002 * 0.002);
  }
  const double rho = 1.0 / w.p_Ca.z();
  for (int k = inverse_depth ? 1 : 0; k < n; ++k) {
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(2, 6 * n + m);
    Eigen::Vector2d r;
    if (inverse_depth) {
      InverseDepthReprojectionFactor f(model, w.p_Ca / w.p_Ca.z(), w.z[k], 0.8);
      Jac27 J_a, J_o;
      Eigen::Vector2d J_rho;
      EXPECT_TRUE(Evaluate(f, w.poses[0], w.poses[k], rho, &r, &J_a, &J_o, &J_rho));
      J.block<2, 6>(0, 0) += Tangent(J_a, w.poses[0]);
      J.block<2, 6>(0, 6 * k) += Tangent(J_o, w.poses[k]);
      J.col(6 * n) = J_rho;
    } else {
      ReprojectionFactor f(model, w.z[k], 0.8);
      Jac27 J_pose;
      Jac23 J_p_W;
      EXPECT_TRUE(Evaluate(f, w.poses[k], w.p_W, &r, &J_pose, &J_p_W));
      J.block<2, 6>(0, 6 * k) = Tangent(J_pose, w.poses[k]);
      J.block<2, 3>(0, 6 * n) = J_p_W;
    }
    H += J.transpose() * J;
  }
  return H;
}

double ConditionNumber(const Eigen::MatrixXd& H) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H);
  return eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff();
}

// Gauss-Newton on the landmark alone (poses at the truth) from the anchor's ray at `scale` ×
// the true depth, as the window solver's undamped step would move it.
struct GaussNewtonRun {
  double error_after_one_step = 0.0;  // |Z/Z_true − 1|; infinity: behind a camera (lost)
  int steps_to_converge = -1;         // to |Z/Z_true − 1| < 1e-6; −1: not within 20 steps
};

GaussNewtonRun LandmarkGaussNewton(const std::shared_ptr<const ReprojectionModel>& model,
                                   const WalkingWindow& w, bool inverse_depth, double scale) {
  Eigen::Vector3d p_W = WorldPointOf(*model, w.poses[0], scale * w.p_Ca);
  double rho = 1.0 / (scale * w.p_Ca.z());
  GaussNewtonRun run;
  for (int it = 1; it <= 20; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (size_t k = inverse_depth ? 1 : 0; k < w.poses.size(); ++k) {
      Eigen::Vector2d r, J_rho;
      Jac27 J_a, J_o;
      Jac23 J_p_W;
      Eigen::Matrix<double, 2, 3> J = Eigen::Matrix<double, 2, 3>::Zero();
      if (inverse_depth) {
        InverseDepthReprojectionFactor f(model, w.p_Ca / w.p_Ca.z(), w.z[k], 0.8);
        EXPECT_TRUE(Evaluate(f, w.poses[0], w.poses[k], rho, &r, &J_a, &J_o, &J_rho));
        J.col(0) = J_rho;
      } else {
        ReprojectionFactor f(model, w.z[k], 0.8);
        EXPECT_TRUE(Evaluate(f, w.poses[k], p_W, &r, &J_o, &J_p_W));
        J = J_p_W;
      }
      H += J.transpose() * J;
      g += J.transpose() * r;
    }
    const bool lost = inverse_depth ? !(H(0, 0) > 0.0) : !(H.determinant() > 0.0);
    if (inverse_depth && !lost) rho -= g(0) / H(0, 0);
    if (!inverse_depth && !lost) p_W -= H.ldlt().solve(g);
    const double depth =
        inverse_depth ? 1.0 / rho : ((IsometryOf(w.poses[0]) * model->T_I_C()).inverse() * p_W).z();
    const double error = lost || !(depth > 0.0) ? std::numeric_limits<double>::infinity()
                                                : std::abs(depth / w.p_Ca.z() - 1.0);
    if (it == 1) run.error_after_one_step = error;
    if (error < 1e-6) {
      run.steps_to_converge = it;
      break;
    }
    if (!std::isfinite(error)) break;
  }
  return run;
}

std::string Describe(const GaussNewtonRun& run) {
  char text[64];
  if (!std::isfinite(run.error_after_one_step)) return "behind (lost)";
  std::snprintf(text, sizeof(text), "%.2e, %d", run.error_after_one_step, run.steps_to_converge);
  return text;
}

// Prints the table of docs/estimation.md "Visual factors" and checks its conclusions: the world
// point's window information grows ill-conditioned like Z⁴ (its depth information falls like
// 1/Z⁴ against a lateral one of 1/Z²) while inverse depth's stays bounded, and Gauss-Newton from
// a wrong depth converges faster with ρ (the projection is nearly linear in ρ for far points).
TEST(ReprojectionParametrization, ConditioningAndGaussNewtonConvergence) {
  const auto model = std::make_shared<const ReprojectionModel>(
      PinholeRadtanCamera(720, 540, 430.0, 430.0, 359.5, 269.5,
                          Eigen::Vector4d(-0.12, 0.02, 2e-4, -1e-4)),
      MakeExtrinsics());
  std::printf(
      "depth | cond(H): xyz, rho | Gauss-Newton from 3x, 1.5x, 0.5x the depth: xyz | rho "
      "(error after 1 step, steps to 1e-6)\n");
  for (const double depth : {2.0, 5.0, 15.0, 50.0, 200.0}) {
    const WalkingWindow w = MakeWalkingWindow(*model, depth);
    const double cond_xyz = ConditionNumber(WindowInformation(model, w, false));
    const double cond_rho = ConditionNumber(WindowInformation(model, w, true));
    std::printf("%3.0f m | %.2e, %.2e", depth, cond_xyz, cond_rho);
    if (depth >= 15.0) {
      EXPECT_GT(cond_xyz, 100.0 * cond_rho) << depth;
    }
    for (const double scale : {3.0, 1.5, 0.5}) {
      const GaussNewtonRun xyz = LandmarkGaussNewton(model, w, false, scale);
      const GaussNewtonRun rho = LandmarkGaussNewton(model, w, true, scale);
      std::printf(" | %s | %s", Describe(xyz).c_str(), Describe(rho).c_str());
      EXPECT_LT(rho.error_after_one_step, xyz.error_after_one_step) << depth << " " << scale;
      ASSERT_GT(rho.steps_to_converge, 0) << depth << " " << scale;
      if (xyz.steps_to_converge > 0) {
        EXPECT_LE(rho.steps_to_converge, xyz.steps_to_converge) << depth << " " << scale;
      }
    }
    std::printf("\n");
  }
}

}  // namespace
}  // namespace vikd
