// Rolling of a rounded foot (JointSimOptions::foot_radius_m). A real foot is a rubber ball of a
// few centimetres, and leg kinematics measure its centre. In stance the ball rolls on the ground
// without slipping: the contact point stays put, but the centre moves by r (Δφ × n) whenever the
// foot link turns by the rotation vector Δφ (n: the ground normal, here up). Walking forward
// turns the shank forward over the foothold, so the centre rolls forward and leg odometry,
// which takes the centre for fixed, under-reads the speed by about r / (hip-to-foot length):
// a few per cent, the systematic scale error of a real robot's legs that no slip test rejects.
//
// Over the following swing the accumulated offset blends back to zero (minimum jerk), so the
// next touchdown lands on its planned foothold. The roll of one sample is applied from the next
// one (one sample of lag, 2.5 ms at 400 Hz), so the joint angles come from one IK per sample.
#pragma once

#include <Eigen/Core>

namespace vikd {
namespace sim {

class FootRoll {
 public:
  explicit FootRoll(double radius_m);

  /// Offset of the foot centre from the planned foot point at t and its rate. `t_lo`, `t_td`:
  /// liftoff and next touchdown of the current swing (used only when not in stance).
  Eigen::Vector3d Offset(bool stance, double t, double t_lo, double t_td,
                         Eigen::Vector3d* rate) const;

  /// Accumulates the roll after the sample at t, from the foot link's orientation R_W_F there.
  void Advance(bool stance, double t, const Eigen::Matrix3d& R_W_F);

 private:
  double radius_m_;
  bool has_prev_ = false;
  bool prev_stance_ = false;
  double t_prev_ = 0.0;
  Eigen::Matrix3d R_W_F_prev_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d offset_ = Eigen::Vector3d::Zero();     // accumulated in this stance
  Eigen::Vector3d rate_ = Eigen::Vector3d::Zero();       // of the last stance increment
  Eigen::Vector3d offset_lo_ = Eigen::Vector3d::Zero();  // at liftoff, blended out in swing
};

}  // namespace sim
}  // namespace vikd
