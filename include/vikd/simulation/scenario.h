// Scenario, motion, gait and terrain options of the quadruped simulator (docs/simulator.md).
//
// The scenarios reproduce the paper's experiments (Buchanan et al. 2021, "Lab Experiments" and
// "Field Experiment: Underground Mine"): flat, slippery and soft ground and an obstacle course
// in a lab room, and a long walk through a mine. All ranges are sampled per sequence and over
// time from the seed, so two seeds give different robots-on-a-day, not the same loop.
#pragma once

#include <cstdint>
#include <string>

namespace vikd {
namespace sim {

enum class Scenario { kFlat, kSlippery, kSoft, kObstacle, kMine };
/// "flat", "slippery", "soft", "obstacle", "mine".
const char* ScenarioName(Scenario scenario);
/// Parses a scenario name; false for an unknown name.
bool ParseScenario(const std::string& name, Scenario* scenario);

enum class GaitType { kTrot, kWalk };
const char* GaitName(GaitType gait);
bool ParseGait(const std::string& name, GaitType* gait);

/// Velocity commands of the "operator" and how the base follows them.
struct MotionOptions {
  double min_speed_mps = 0.2;             // speed of moving segments, lower end
  double max_speed_mps = 1.0;             // speed of moving segments, upper end
  double max_lateral_speed_mps = 0.5;     // sideways segments
  double max_backward_speed_mps = 0.6;    // backward segments
  double max_yaw_rate_radps = 0.8;        // turns
  double linear_acceleration_mps2 = 0.6;  // rate limit of the commanded velocity
  double yaw_acceleration_radps2 = 1.2;   // rate limit of the commanded yaw rate
  double min_segment_s = 2.0;             // duration of one command segment
  double max_segment_s = 8.0;
  // Relative weights of the segment types (need not sum to 1).
  double weight_forward = 0.42;
  double weight_turn = 0.14;
  double weight_sideways = 0.10;
  double weight_backward = 0.08;
  double weight_diagonal = 0.12;
  double weight_stop = 0.14;
  double stand_probability = 0.6;  // a stop stands still (all feet down) instead of stepping
  double initial_stand_s = 2.0;    // standstill at the start (estimator initialization)
  double final_stand_s = 1.0;      // standstill at the end
  double gait_ramp_s = 0.8;        // gait start/stop ramp around a standstill
  double knot_spacing_s = 0.05;    // B-spline knot spacing of the base trajectory
  // Lab scenarios stay inside a room centred at the origin (walls carry camera landmarks).
  double room_length_m = 14.0;  // along x
  double room_width_m = 12.0;   // along y
  double room_margin_m = 2.5;   // the robot turns back this far from a wall
  bool IsValid(std::string* why) const;
};

/// Gait timing, feet and body oscillation. Ranges are sampled per sequence and drift over time.
struct GaitOptions {
  GaitType type = GaitType::kTrot;
  double min_step_frequency_hz = 1.2;  // gait cycles (strides) per second
  double max_step_frequency_hz = 2.2;
  // Speed dependence (docs/simulator.md, "Speed dependence"): as on a real robot, cadence and
  // body oscillation grow with the hip speed s = |(vx, 1.4 vy)| + |ωz|·r_hip of the plan.
  // Step frequency f = f0 + step_frequency_speed_gain·s + wander, clamped to [min, max] above;
  // f0 is drawn per sequence in [min, min + step_frequency_base_spread_hz].
  double step_frequency_speed_gain = 0.8;      // [Hz per m/s]
  double step_frequency_base_spread_hz = 0.3;  // per-sequence cadence at zero speed
  double step_frequency_wander_hz = 0.15;      // random wander of f (±, new target every Exp)
  double frequency_change_s = 6.0;             // mean time between new frequency-wander targets
  double frequency_time_constant_s = 0.5;      // low-pass of the frequency (cadence adaptation)
  // Oscillation amplitudes (bob, sway, surge): the ranges below hold at the reference speed;
  // the amplitude is scaled by r0 + (1 − r0)·min(s / reference, max_speed_factor).
  double oscillation_reference_speed_mps = 0.8;
  double oscillation_rest_fraction = 0.3;  // r0: amplitude when stepping in place
  double oscillation_max_speed_factor = 1.5;
  // Braking/propulsion: a fore-aft (along the velocity) oscillation at the stance harmonic,
  // phase-locked to the vertical bob (decelerating in the first half of each stance,
  // accelerating in the second), whose speed fluctuation is this fraction of the speed.
  double min_stride_surge_ratio = 0.04;
  double max_stride_surge_ratio = 0.10;
  double trot_min_duty = 0.58;  // stance fraction of a cycle (trot)
  double trot_max_duty = 0.70;
  double walk_min_duty = 0.76;  // (walk)
  double walk_max_duty = 0.85;
  double min_step_height_m = 0.06;  // swing apex above the higher end point
  double max_step_height_m = 0.13;
  double phase_jitter_cycles = 0.012;  // per-step random touchdown/liftoff phase offsets
  double foothold_noise_m = 0.012;     // per-step random foothold offset (σ, horizontal)
  double max_stance_stride_m = 0.30;   // hip travel during one stance; raises the frequency
  double min_bob_m = 0.006;            // vertical bob amplitude (at the reference speed)
  double max_bob_m = 0.015;
  double min_roll_sway_rad = 0.012;
  double max_roll_sway_rad = 0.03;
  double min_pitch_sway_rad = 0.008;
  double max_pitch_sway_rad = 0.02;
  double max_yaw_sway_rad = 0.01;
  double max_surge_m = 0.004;             // random-phase fore-aft and lateral sway of the base
  double body_perturbation_m = 0.002;     // σ of band-limited random base motion
  double body_perturbation_rad = 0.004;   // σ of band-limited random base rotation
  double body_height_variation_m = 0.01;  // σ of the slow change of the standing height
  double stance_height_ratio = 0.78;  // base height = ratio × foot depth at q = 0 (straight legs)
  double base_height_m = 0.0;         // > 0 overrides stance_height_ratio
  double terrain_pitch_alignment = 1.0;  // fraction of the ground slope the body follows
  // Scale in [0, 1] of the random variation of the gait's inertial signature, between and
  // within sequences: the cadence at zero speed and its wander, the bob amplitude and the
  // braking ratio (ranges shrunk to their midpoints), the random-phase fore-aft surge at the
  // stance harmonic and the phase error of bob and braking against the stances. 1 is the
  // domain randomization of the shipped data; 0 is one robot with one controller, whose body
  // oscillations are a fixed function of speed and gait phase (docs/simulator.md "Gait
  // signature variation").
  double signature_variation = 1.0;
  bool IsValid(std::string* why) const;
};

/// Terrain layout and foot perturbations.
struct TerrainOptions {
  double perturbed_fraction = 0.45;  // target share of the walk on slippery/soft/obstacle ground
  double min_patch_length_m = 2.0;   // slippery and soft patches (rectangles)
  double max_patch_length_m = 4.0;
  double min_patch_width_m = 1.5;
  double max_patch_width_m = 3.0;
  // Slippery: a stance on a slippery patch slips with this probability.
  double slip_probability = 0.7;
  double min_slip_duration_s = 0.05;
  double max_slip_duration_s = 0.3;
  double min_slip_speed_mps = 0.1;  // peak foot speed of a slip
  double max_slip_speed_mps = 0.6;
  // Soft: every stance on a soft patch sinks.
  double min_sink_m = 0.01;
  double max_sink_m = 0.04;
  double min_sink_duration_s = 0.08;
  double max_sink_duration_s = 0.25;
  // Soft: the loaded foot also shears the soil backwards over its stance (terramechanics'
  // shear deformation under traction): a horizontal foot displacement of this ratio times the
  // sink depth, opposite to the body's horizontal velocity, with a minimum-jerk profile over the
  // stance. The body does not feel it, the leg kinematics do: this is how compliant ground
  // biases leg odometry (the paper's soft-ground failure mode). 0 disables.
  double soft_shear_ratio = 1.0;
  // Slippery: board slips, the whole robot sliding with all stance feet (board_slip.h): slides
  // start at this rate while the robot walks on a slippery patch. 0 (the default) disables them.
  double board_slip_rate_hz = 0.0;
  double min_board_slip_duration_s = 0.3;
  double max_board_slip_duration_s = 0.8;
  double min_board_slip_speed_mps = 0.1;  // peak speed of a slide
  double max_board_slip_speed_mps = 0.3;
  double board_slip_max_angle_rad = 0.8;  // spread of the direction around −(planned velocity)
  // Obstacle course.
  double max_elevation_m = 0.3;      // highest (or lowest) plateau
  double max_step_rise_m = 0.1;      // one stair
  double max_ramp_slope_rad = 0.26;  // 15°
  // Mine.
  double mine_min_passage_width_m = 3.5;
  double mine_max_passage_width_m = 6.0;
  double mine_min_room_width_m = 8.0;
  double mine_max_room_width_m = 14.0;
  double mine_room_probability = 0.3;
  double mine_min_segment_m = 12.0;
  double mine_max_segment_m = 40.0;
  double mine_max_slope_rad = 0.12;  // ~7°
  double mine_slope_probability = 0.5;
  double mine_dust_patches_per_100m = 6.0;
  double mine_slip_probability = 0.4;
  // Visual blackouts (mine): no feature is tracked for 5–60 s, every 30–120 s.
  double min_blackout_s = 5.0;
  double max_blackout_s = 60.0;
  double min_blackout_gap_s = 30.0;
  double max_blackout_gap_s = 120.0;
  bool IsValid(std::string* why) const;
};

struct ScenarioOptions {
  Scenario scenario = Scenario::kFlat;
  double duration_s = 120.0;
  uint32_t seed = 1;
  MotionOptions motion;
  GaitOptions gait;
  TerrainOptions terrain;
  bool IsValid(std::string* why) const;
};

}  // namespace sim
}  // namespace vikd
