#include "vikd/filter/ekf_models.h"

#include "vikd/core/pose_manifold.h"
#include "vikd/core/so3.h"
#include "vikd/learning/displacement_measurement.h"

namespace vikd {

void EkfImuStep(const Eigen::Vector3d& w, const Eigen::Vector3d& f, double dt,
                const ImuNoiseParams& params, NavState* state, EkfMatrix* Phi, EkfMatrix* Q) {
  const Eigen::Matrix3d R = state->q_W_I.normalized().toRotationMatrix();
  const Eigen::Vector3d phi = w * dt;
  const Eigen::Vector3d a_W = R * f + params.GravityW();
  state->p_W_I += state->v_W_I * dt + 0.5 * a_W * dt * dt;
  state->v_W_I += a_W * dt;
  state->q_W_I = (state->q_W_I * so3::ExpQuat(phi)).normalized();
  state->t_ns += FromSeconds(dt);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  if (Phi != nullptr) {
    const Eigen::Matrix3d R_f = R * so3::Skew(f);
    Phi->setIdentity();
    Phi->block<3, 3>(kEkfTheta, kEkfTheta) = so3::Exp(phi).transpose();
    Phi->block<3, 3>(kEkfTheta, kEkfBg) = -so3::RightJacobian(phi) * dt;
    Phi->block<3, 3>(kEkfV, kEkfTheta) = -R_f * dt;
    Phi->block<3, 3>(kEkfV, kEkfBa) = -R * dt;
    Phi->block<3, 3>(kEkfP, kEkfV) = I * dt;
    Phi->block<3, 3>(kEkfP, kEkfTheta) = -0.5 * R_f * dt * dt;
    Phi->block<3, 3>(kEkfP, kEkfBa) = -0.5 * R * dt * dt;
  }
  if (Q != nullptr) {
    const double sg2 = params.gyroscope_noise_density * params.gyroscope_noise_density;
    const double sa2 = params.accelerometer_noise_density * params.accelerometer_noise_density;
    Q->setZero();
    Q->block<3, 3>(kEkfTheta, kEkfTheta) = sg2 * dt * I;
    Q->block<3, 3>(kEkfV, kEkfV) = sa2 * dt * I;
    Q->block<3, 3>(kEkfP, kEkfV) = 0.5 * sa2 * dt * dt * I;
    Q->block<3, 3>(kEkfV, kEkfP) = 0.5 * sa2 * dt * dt * I;
    Q->block<3, 3>(kEkfP, kEkfP) = sa2 * dt * dt * dt / 3.0 * I;
    Q->block<3, 3>(kEkfBa, kEkfBa) =
        params.accelerometer_random_walk * params.accelerometer_random_walk * dt * I;
    Q->block<3, 3>(kEkfBg, kEkfBg) =
        params.gyroscope_random_walk * params.gyroscope_random_walk * dt * I;
  }
}

NavState EkfBoxPlus(const NavState& s, const EkfVector& dx) {
  NavState out = s;
  out.q_W_I = (s.q_W_I * so3::ExpQuat(Eigen::Vector3d(dx.segment<3>(kEkfTheta)))).normalized();
  out.p_W_I += dx.segment<3>(kEkfP);
  out.v_W_I += dx.segment<3>(kEkfV);
  out.b_a += dx.segment<3>(kEkfBa);
  out.b_g += dx.segment<3>(kEkfBg);
  return out;
}

EkfVector EkfBoxMinus(const NavState& a, const NavState& b) {
  EkfVector dx;
  dx.segment<3>(kEkfTheta) = so3::LogQuat(Eigen::Quaterniond(b.q_W_I.conjugate() * a.q_W_I));
  dx.segment<3>(kEkfP) = a.p_W_I - b.p_W_I;
  dx.segment<3>(kEkfV) = a.v_W_I - b.v_W_I;
  dx.segment<3>(kEkfBa) = a.b_a - b.b_a;
  dx.segment<3>(kEkfBg) = a.b_g - b.b_g;
  return dx;
}

Eigen::Vector3d PredictImuFrameVelocity(const NavState& s, Eigen::Matrix<double, 3, kEkfDim>* H) {
  const Eigen::Matrix3d R = s.q_W_I.normalized().toRotationMatrix();
  const Eigen::Vector3d h = R.transpose() * s.v_W_I;
  if (H != nullptr) {
    H->setZero();
    H->block<3, 3>(0, kEkfTheta) = so3::Skew(h);
    H->block<3, 3>(0, kEkfV) = R.transpose();
  }
  return h;
}

bool PredictCloneDisplacement(const Eigen::Quaterniond& q_W_Ii, const Eigen::Vector3d& p_W_Ii,
                              const Eigen::Vector3d& p_W_Ij, Eigen::Vector3d* h,
                              Eigen::Matrix<double, 3, 6>* H_clone, Eigen::Matrix3d* H_pj) {
  const Eigen::Quaterniond q = q_W_Ii.normalized();
  double pose_i[7] = {p_W_Ii.x(), p_W_Ii.y(), p_W_Ii.z(), q.x(), q.y(), q.z(), q.w()};
  double pose_j[7] = {p_W_Ij.x(), p_W_Ij.y(), p_W_Ij.z(), 0.0, 0.0, 0.0, 1.0};
  Eigen::Matrix<double, 3, 7, Eigen::RowMajor> J_i, J_j;
  Eigen::Vector3d r;
  const bool want_jacobians = H_clone != nullptr || H_pj != nullptr;
  // d̂ = 0 and û = 0: the residual is the prediction itself, unwhitened.
  if (!DisplacementResidual(pose_i, pose_j, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                            r.data(), want_jacobians ? J_i.data() : nullptr,
                            want_jacobians ? J_j.data() : nullptr)) {
    return false;
  }
  if (h != nullptr) *h = r;
  if (H_clone != nullptr) {
    Eigen::Matrix<double, 4, 3, Eigen::RowMajor> dq_dtheta;
    RightQuaternionManifold().PlusJacobian(pose_i + 3, dq_dtheta.data());
    H_clone->leftCols<3>() = J_i.rightCols<4>() * dq_dtheta;
    H_clone->rightCols<3>() = J_i.leftCols<3>();
  }
  if (H_pj != nullptr) *H_pj = J_j.leftCols<3>();
  return true;
}

}  // namespace vikd
