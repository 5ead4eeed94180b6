// Contact detection per leg: from a contact probability, a measured normal force, or the normal
// force estimated from joint torques through the leg Jacobian.
//
// A ContactDetector turns one signal value per leg and sample into a stance/swing state with
//  - thresholding (probability) or threshold + hysteresis (force: stance above thr + h/2, swing
//    below thr − h/2, in between the state is kept),
//  - optional debounce: a raw change must persist for `touchdown_debounce_s` /
//    `liftoff_debounce_s` before the declared state follows,
//  - an impact flag for the first `impact_window_s` after touchdown (measured from the first raw
//    stance sample, not from the debounced declaration), which leg odometry uses to down-weight
//    the impact transient.
// See docs/legs.md ("Contact").
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/robot/robot_model.h"

namespace vikd {

struct ContactOptions {
  enum class Source {
    kProbability,  // contacts.csv holds a probability in [0, 1]
    kForce,        // contacts.csv holds a normal force [N]
    kTorque,       // normal force estimated from joint torques (EstimateFootForce)
  };
  Source source = Source::kProbability;
  /// kProbability: stance when p >= threshold.
  double probability_threshold = 0.5;
  /// kForce / kTorque [N]: stance above threshold + hysteresis/2, swing below threshold −
  /// hysteresis/2, otherwise the previous state is kept.
  double force_threshold_n = 50.0;
  double force_hysteresis_n = 20.0;
  /// A raw stance (swing) decision must last this long before the state changes [s]. 0: at once.
  double touchdown_debounce_s = 0.0;
  double liftoff_debounce_s = 0.0;
  /// Stance samples less than this after touchdown are flagged `impact` [s].
  double impact_window_s = 0.03;
  bool IsValid(std::string* why) const;
};

/// Contact state of one leg after the latest update.
struct LegContact {
  bool stance = false;
  /// True during the first impact_window_s of a stance phase.
  bool impact = false;
  /// Time of the first raw stance sample of the current stance phase; the lowest Timestamp when
  /// the leg was already in stance at the first sample (no impact then).
  Timestamp touchdown_ns = std::numeric_limits<Timestamp>::min();
  /// Time of the first raw swing sample of the latest swing phase.
  Timestamp liftoff_ns = std::numeric_limits<Timestamp>::min();
};

class ContactDetector {
 public:
  /// CHECK-fails on invalid options (programmer error; validate with IsValid first).
  ContactDetector(int num_legs, const ContactOptions& options);

  /// One sample: `signal[leg]` is a probability (kProbability) or a normal force [N] (kForce,
  /// kTorque). Throws InputError for a timestamp that is not after the previous one; a
  /// non-finite value keeps the leg's previous raw decision. Returns the states after the update.
  const std::vector<LegContact>& Update(Timestamp t_ns, const Eigen::VectorXd& signal);

  const std::vector<LegContact>& legs() const { return legs_; }
  int NumLegs() const { return static_cast<int>(legs_.size()); }
  void Reset();

 private:
  struct Raw {
    bool initialized = false;
    bool stance = false;
    Timestamp since_ns = 0;  // time of the latest raw change
  };
  bool RawDecision(bool previous, bool initialized, double value) const;

  ContactOptions options_;
  std::vector<Raw> raw_;
  std::vector<LegContact> legs_;
  bool started_ = false;
  Timestamp last_t_ns_ = 0;
};

/// Ground reaction force on the foot, in B, estimated from the leg's joint torques under a static
/// assumption (leg mass and accelerations neglected): τ = −Jᵀ f  ⇒  f = −(Jᵀ)⁺ τ, with a damped
/// pseudo-inverse (J Jᵀ + λ² I)⁻¹ J so a stretched (singular) leg gives a finite estimate.
Eigen::Vector3d EstimateFootForce(const RobotModel& robot, int leg, const Eigen::VectorXd& q_leg,
                                  const Eigen::VectorXd& tau_leg, double damping = 1e-3);

/// Normal (upward) component of a ground reaction force f_B, with `up_B` the direction opposite
/// to gravity expressed in B (R_W_Bᵀ e_z). Needs the base orientation (or at least its tilt).
double NormalForce(const Eigen::Vector3d& f_B, const Eigen::Vector3d& up_B);

}  // namespace vikd
