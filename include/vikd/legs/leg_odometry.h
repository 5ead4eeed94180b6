// Leg odometry: the velocity of the IMU frame from the legs in stance (docs/conventions.md: the
// estimated body is I, so measurements are the velocity of I expressed in I, comparable with
// R_W_Iᵀ v_W_I).
//
// Per stance leg (foot fixed in W, r_I(q) the foot position in I, ω_I the bias-corrected gyro):
//   v_I = −R_B_Iᵀ J(q) q̇ − ω_I × r_I(q),        r_I = R_B_Iᵀ (p_B_foot(q) − p_B_I)
// or, from forward kinematics at two samples (no q̇ needed), the displacement of I over
// [t₀, t₁] in I(t₀):  d = r_I(q₀) − ΔR r_I(q₁),  ΔR = R_I₀_I₁ = Exp(ω̄ Δt), reported as d/Δt.
// Covariance per leg: joint position noise through ∂v/∂q, joint velocity noise through J, gyro
// noise through [r]×, a model-noise floor, and an impact term after touchdown. Legs are fused by
// their information-weighted mean after a chi-square slip test (against an IMU-predicted velocity
// when given, and leave-one-out against the other legs). Details in docs/legs.md.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/legs/contact.h"
#include "vikd/robot/robot_model.h"

namespace vikd {

/// Noise of one leg's kinematic measurement (1-σ, per sample).
struct LegNoise {
  double joint_position = 1.0e-3;  // rad (or m)
  double joint_velocity = 2.0e-2;  // rad/s (or m/s)
  /// Covariance of the ω_I given with the sample [(rad/s)²]; zero: ω treated as exact.
  Eigen::Matrix3d omega_cov = Eigen::Matrix3d::Zero();
};

/// Velocity of I in I from one stance leg using the recorded joint velocities. Optionally its
/// covariance (joint position and velocity noise, gyro noise; no model or impact terms).
Eigen::Vector3d StanceVelocityInImu(const RobotModel& robot, int leg,
                                    const Eigen::Isometry3d& T_B_I, const Eigen::VectorXd& q_leg,
                                    const Eigen::VectorXd& dq_leg, const Eigen::Vector3d& omega_I,
                                    const LegNoise* noise = nullptr,
                                    Eigen::Matrix3d* cov = nullptr);

/// Displacement of I over [t₀, t₁] (dt_s = t₁ − t₀), expressed in I(t₀), from one foot fixed in
/// W, with R_I0_I1 the rotation of I over the interval. Optionally its covariance from the joint
/// position noise at both ends and, when noise->omega_cov is set, from the rotation vector of
/// R_I0_I1 (covariance omega_cov·dt²).
Eigen::Vector3d StanceDisplacementInImu(
    const RobotModel& robot, int leg, const Eigen::Isometry3d& T_B_I, const Eigen::VectorXd& q0_leg,
    const Eigen::VectorXd& q1_leg, const Eigen::Matrix3d& R_I0_I1, double dt_s,
    const LegNoise* noise = nullptr, Eigen::Matrix3d* cov = nullptr);

/// Chi-square quantile for 3 degrees of freedom: x with P(χ²₃ ≤ x) = p, p in (0, 1).
double ChiSquare3Quantile(double p);

struct LegOdometryOptions {
  enum class VelocitySource {
    kJointVelocity,        // recorded dq (joints.csv dq_ columns)
    kKinematicDifference,  // FK of q at consecutive samples (foothold displacement)
  };
  VelocitySource source = VelocitySource::kJointVelocity;
  LegNoise noise;  // joint noise (from calibration.yaml joints:), gyro noise of ω
  /// Per-leg isotropic floor for unmodelled effects (foot rolling, compliance, timing) [m/s].
  double model_noise_mps = 0.01;
  /// Extra isotropic sigma for stance samples flagged `impact` (just after touchdown) [m/s].
  double impact_noise_mps = 0.25;
  /// Probability of the chi-square slip gate (3 dof): a leg whose velocity disagrees with the
  /// reference beyond the p-quantile is excluded. p = 0.999 gives a gate of 16.27.
  double slip_gate_probability = 0.999;
  /// Test each leg against the fused velocity of the other legs (needs >= 3 legs in stance to
  /// decide which one slipped; with 2 disagreeing legs see inflate_on_disagreement).
  bool leave_one_out = true;
  /// Scale the fused covariance by χ²/dof of the legs' spread when it exceeds 1 (Birge ratio):
  /// the slip inflation for disagreements that the gate cannot attribute to one leg.
  bool inflate_on_disagreement = true;
  /// kKinematicDifference: the largest sample interval that is differenced [s].
  double max_difference_dt_s = 0.05;
  bool IsValid(std::string* why) const;
};

/// One leg's contribution to a measurement.
struct LegVelocityContribution {
  int leg = -1;
  Eigen::Vector3d v_I = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity();
  bool impact = false;
  /// Largest chi-square statistic of the slip tests applied to it (0 when none applied).
  double slip_chi2 = 0.0;
  bool rejected = false;
};

/// Fused velocity of I in I at t_ns (kJointVelocity), or the mean velocity over
/// [t_ns, t_ns + dt_s] expressed in I(t_ns) (kKinematicDifference).
struct LegVelocityMeasurement {
  Timestamp t_ns = 0;
  double dt_s = 0.0;  // kKinematicDifference: the interval; 0 for kJointVelocity
  Eigen::Vector3d v_I = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity();
  int num_legs_used = 0;
  double inflation = 1.0;                     // factor applied by inflate_on_disagreement
  std::vector<LegVelocityContribution> legs;  // every stance leg evaluated, rejected ones too
};

/// An independent velocity of I in I to test legs against (e.g. IMU-propagated state).
struct VelocityPrior {
  Eigen::Vector3d v_I = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity();
};

/// Counters over a run (a sequence). A leg-sample is one stance leg at one sample.
struct LegOdometryStats {
  int64_t samples = 0;                 // joint samples processed
  int64_t measurements = 0;            // measurements produced
  int64_t samples_without_stance = 0;  // no leg in stance
  int64_t samples_all_rejected = 0;    // stance legs, but all rejected
  int64_t samples_skipped_gap = 0;     // kKinematicDifference: interval > max_difference_dt_s
  int64_t leg_samples_evaluated = 0;   // stance leg-samples that went through the slip tests
  int64_t leg_samples_rejected = 0;    // of those, excluded as slipping
  int64_t leg_samples_impact = 0;      // stance leg-samples flagged impact
  int64_t inflated_measurements = 0;   // measurements with inflation > 1
  std::vector<int64_t> evaluated_per_leg;
  std::vector<int64_t> rejected_per_leg;
};

/// Streaming leg odometry over joint samples (any order of joints.csv columns, mapped by name).
class LegOdometry {
 public:
  /// `joint_names`: the columns of the joint samples. Throws InputError (via MapJoints) when a
  /// chain joint is missing; CHECK-fails on invalid options (validate with IsValid first).
  LegOdometry(const RobotModel& robot, const Eigen::Isometry3d& T_B_I,
              const std::vector<std::string>& joint_names, const LegOdometryOptions& options);

  /// Processes one joint sample with the legs' contact states at that time and the
  /// bias-corrected angular velocity of I (in I). `prior` (optional) adds the IMU-prediction slip
  /// test. Returns true and fills `out` when a measurement is available: for kJointVelocity the
  /// measurement at this sample; for kKinematicDifference the one of the interval that ends here
  /// (stamped at its start). Throws InputError for a timestamp not after the previous one.
  bool Process(const JointState& sample, const std::vector<LegContact>& contacts,
               const Eigen::Vector3d& omega_I, LegVelocityMeasurement* out,
               const VelocityPrior* prior = nullptr);

  const LegOdometryStats& stats() const { return stats_; }
  const RobotModel& robot() const { return robot_; }
  const Eigen::Isometry3d& T_B_I() const { return T_B_I_; }
  void Reset();

  /// Slip tests and information-weighted fusion of per-leg velocities (exposed for tests and for
  /// callers with their own per-leg velocities). Updates the stats' leg counters.
  bool Fuse(std::vector<LegVelocityContribution>* legs, const VelocityPrior* prior,
            Eigen::Vector3d* v_I, Eigen::Matrix3d* cov, double* inflation);

 private:
  RobotModel robot_;
  Eigen::Isometry3d T_B_I_;
  JointIndexMap map_;
  LegOdometryOptions options_;
  double gate_;
  LegOdometryStats stats_;
  bool has_previous_ = false;
  JointState previous_;
  std::vector<LegContact> previous_contacts_;
  Eigen::Vector3d previous_omega_I_ = Eigen::Vector3d::Zero();
};

}  // namespace vikd
