#include "vikd/simulation/scenario.h"

#include <cmath>
#include <sstream>

namespace vikd {
namespace sim {
namespace {

// Small helper that records the first failed check.
class Checker {
 public:
  explicit Checker(std::string* why) : why_(why) {}
  Checker& Positive(const char* name, double v) {
    return Expect(std::isfinite(v) && v > 0.0, name, "expected a finite value > 0", v);
  }
  Checker& NonNegative(const char* name, double v) {
    return Expect(std::isfinite(v) && v >= 0.0, name, "expected a finite value >= 0", v);
  }
  Checker& Probability(const char* name, double v) {
    return Expect(std::isfinite(v) && v >= 0.0 && v <= 1.0, name, "expected a value in [0, 1]", v);
  }
  Checker& Range(const char* lo_name, double lo, const char* hi_name, double hi) {
    if (!ok_) return *this;
    if (!(lo <= hi)) {
      std::ostringstream s;
      s << lo_name << " (" << lo << ") must not exceed " << hi_name << " (" << hi << ")";
      Fail(s.str());
    }
    return *this;
  }
  Checker& Expect(bool cond, const char* name, const char* what, double v) {
    if (!ok_ || cond) return *this;
    std::ostringstream s;
    s << name << ": " << what << ", got " << v;
    Fail(s.str());
    return *this;
  }
  bool ok() const { return ok_; }

 private:
  void Fail(const std::string& msg) {
    ok_ = false;
    if (why_ != nullptr) *why_ = msg;
  }
  std::string* why_;
  bool ok_ = true;
};

}  // namespace

const char* ScenarioName(Scenario scenario) {
  switch (scenario) {
    case Scenario::kFlat:
      return "flat";
    case Scenario::kSlippery:
      return "slippery";
    case Scenario::kSoft:
      return "soft";
    case Scenario::kObstacle:
      return "obstacle";
    case Scenario::kMine:
      return "mine";
  }
  return "flat";
}

bool ParseScenario(const std::string& name, Scenario* scenario) {
  for (Scenario s : {Scenario::kFlat, Scenario::kSlippery, Scenario::kSoft, Scenario::kObstacle,
                     Scenario::kMine}) {
    if (name == ScenarioName(s)) {
      *scenario = s;
      return true;
    }
  }
  return false;
}

const char* GaitName(GaitType gait) { return gait == GaitType::kTrot ? "trot" : "walk"; }

bool ParseGait(const std::string& name, GaitType* gait) {
  if (name == "trot") {
    *gait = GaitType::kTrot;
  } else if (name == "walk") {
    *gait = GaitType::kWalk;
  } else {
    return false;
  }
  return true;
}

bool MotionOptions::IsValid(std::string* why) const {
  Checker c(why);
  c.Positive("min_speed_mps", min_speed_mps)
      .Range("min_speed_mps", min_speed_mps, "max_speed_mps", max_speed_mps)
      .Positive("max_lateral_speed_mps", max_lateral_speed_mps)
      .Positive("max_backward_speed_mps", max_backward_speed_mps)
      .Positive("max_yaw_rate_radps", max_yaw_rate_radps)
      .Positive("linear_acceleration_mps2", linear_acceleration_mps2)
      .Positive("yaw_acceleration_radps2", yaw_acceleration_radps2)
      .Positive("min_segment_s", min_segment_s)
      .Range("min_segment_s", min_segment_s, "max_segment_s", max_segment_s)
      .NonNegative("weight_forward", weight_forward)
      .NonNegative("weight_turn", weight_turn)
      .NonNegative("weight_sideways", weight_sideways)
      .NonNegative("weight_backward", weight_backward)
      .NonNegative("weight_diagonal", weight_diagonal)
      .NonNegative("weight_stop", weight_stop)
      .Expect(weight_forward + weight_turn + weight_sideways + weight_backward + weight_diagonal +
                      weight_stop >
                  0.0,
              "weight_*", "expected at least one positive segment weight", 0.0)
      .Probability("stand_probability", stand_probability)
      .NonNegative("initial_stand_s", initial_stand_s)
      .NonNegative("final_stand_s", final_stand_s)
      .Positive("gait_ramp_s", gait_ramp_s)
      .Expect(knot_spacing_s >= 0.005 && knot_spacing_s <= 0.2, "knot_spacing_s",
              "expected a value in [0.005, 0.2] s", knot_spacing_s)
      .Positive("room_length_m", room_length_m)
      .Positive("room_width_m", room_width_m)
      .NonNegative("room_margin_m", room_margin_m)
      .Expect(2.0 * room_margin_m + 2.0 < std::min(room_length_m, room_width_m), "room_margin_m",
              "expected a walk area of at least 2 m inside the room margins", room_margin_m);
  return c.ok();
}

bool GaitOptions::IsValid(std::string* why) const {
  Checker c(why);
  c.Positive("min_step_frequency_hz", min_step_frequency_hz)
      .Range("min_step_frequency_hz", min_step_frequency_hz, "max_step_frequency_hz",
             max_step_frequency_hz)
      .Expect(max_step_frequency_hz <= 5.0, "max_step_frequency_hz", "expected at most 5 Hz",
              max_step_frequency_hz)
      .Positive("frequency_change_s", frequency_change_s)
      .Positive("frequency_time_constant_s", frequency_time_constant_s)
      .NonNegative("step_frequency_speed_gain", step_frequency_speed_gain)
      .NonNegative("step_frequency_base_spread_hz", step_frequency_base_spread_hz)
      .NonNegative("step_frequency_wander_hz", step_frequency_wander_hz)
      .Positive("oscillation_reference_speed_mps", oscillation_reference_speed_mps)
      .Probability("oscillation_rest_fraction", oscillation_rest_fraction)
      .Expect(oscillation_max_speed_factor >= 1.0 && oscillation_max_speed_factor <= 5.0,
              "oscillation_max_speed_factor", "expected a value in [1, 5]",
              oscillation_max_speed_factor)
      .NonNegative("min_stride_surge_ratio", min_stride_surge_ratio)
      .Range("min_stride_surge_ratio", min_stride_surge_ratio, "max_stride_surge_ratio",
             max_stride_surge_ratio)
      .Expect(max_stride_surge_ratio <= 0.5, "max_stride_surge_ratio", "expected at most 0.5",
              max_stride_surge_ratio)
      .Expect(trot_min_duty > 0.5 && trot_max_duty < 0.95, "trot duty",
              "expected 0.5 < trot_min_duty <= trot_max_duty < 0.95 (double support needed)",
              trot_min_duty)
      .Range("trot_min_duty", trot_min_duty, "trot_max_duty", trot_max_duty)
      .Expect(walk_min_duty > 0.75 && walk_max_duty < 0.95, "walk duty",
              "expected 0.75 < walk_min_duty <= walk_max_duty < 0.95 (three feet down)",
              walk_min_duty)
      .Range("walk_min_duty", walk_min_duty, "walk_max_duty", walk_max_duty)
      .Positive("min_step_height_m", min_step_height_m)
      .Range("min_step_height_m", min_step_height_m, "max_step_height_m", max_step_height_m)
      .Expect(phase_jitter_cycles >= 0.0 && phase_jitter_cycles <= 0.03, "phase_jitter_cycles",
              "expected a value in [0, 0.03]", phase_jitter_cycles)
      .NonNegative("foothold_noise_m", foothold_noise_m)
      .Positive("max_stance_stride_m", max_stance_stride_m)
      .NonNegative("min_bob_m", min_bob_m)
      .Range("min_bob_m", min_bob_m, "max_bob_m", max_bob_m)
      .NonNegative("min_roll_sway_rad", min_roll_sway_rad)
      .Range("min_roll_sway_rad", min_roll_sway_rad, "max_roll_sway_rad", max_roll_sway_rad)
      .NonNegative("min_pitch_sway_rad", min_pitch_sway_rad)
      .Range("min_pitch_sway_rad", min_pitch_sway_rad, "max_pitch_sway_rad", max_pitch_sway_rad)
      .NonNegative("max_yaw_sway_rad", max_yaw_sway_rad)
      .NonNegative("max_surge_m", max_surge_m)
      .Expect(signature_variation >= 0.0 && signature_variation <= 1.0, "signature_variation",
              "expected in [0, 1]", signature_variation)
      .NonNegative("body_perturbation_m", body_perturbation_m)
      .NonNegative("body_perturbation_rad", body_perturbation_rad)
      .NonNegative("body_height_variation_m", body_height_variation_m)
      .Expect(stance_height_ratio > 0.3 && stance_height_ratio < 0.98, "stance_height_ratio",
              "expected a value in (0.3, 0.98)", stance_height_ratio)
      .NonNegative("base_height_m", base_height_m)
      .Probability("terrain_pitch_alignment", terrain_pitch_alignment);
  return c.ok();
}

bool TerrainOptions::IsValid(std::string* why) const {
  Checker c(why);
  c.Probability("perturbed_fraction", perturbed_fraction)
      .Positive("min_patch_length_m", min_patch_length_m)
      .Range("min_patch_length_m", min_patch_length_m, "max_patch_length_m", max_patch_length_m)
      .Positive("min_patch_width_m", min_patch_width_m)
      .Range("min_patch_width_m", min_patch_width_m, "max_patch_width_m", max_patch_width_m)
      .Probability("slip_probability", slip_probability)
      .Positive("min_slip_duration_s", min_slip_duration_s)
      .Range("min_slip_duration_s", min_slip_duration_s, "max_slip_duration_s", max_slip_duration_s)
      .Positive("min_slip_speed_mps", min_slip_speed_mps)
      .Range("min_slip_speed_mps", min_slip_speed_mps, "max_slip_speed_mps", max_slip_speed_mps)
      .Positive("min_sink_m", min_sink_m)
      .Range("min_sink_m", min_sink_m, "max_sink_m", max_sink_m)
      .Expect(max_sink_m <= 0.1, "max_sink_m", "expected at most 0.1 m", max_sink_m)
      .Positive("min_sink_duration_s", min_sink_duration_s)
      .Range("min_sink_duration_s", min_sink_duration_s, "max_sink_duration_s", max_sink_duration_s)
      .NonNegative("soft_shear_ratio", soft_shear_ratio)
      .Expect(soft_shear_ratio <= 5.0, "soft_shear_ratio", "expected at most 5", soft_shear_ratio)
      .NonNegative("board_slip_rate_hz", board_slip_rate_hz)
      .Expect(board_slip_rate_hz <= 5.0, "board_slip_rate_hz", "expected at most 5 Hz",
              board_slip_rate_hz)
      .Positive("min_board_slip_duration_s", min_board_slip_duration_s)
      .Range("min_board_slip_duration_s", min_board_slip_duration_s, "max_board_slip_duration_s",
             max_board_slip_duration_s)
      .NonNegative("min_board_slip_speed_mps", min_board_slip_speed_mps)
      .Positive("max_board_slip_speed_mps", max_board_slip_speed_mps)
      .Range("min_board_slip_speed_mps", min_board_slip_speed_mps, "max_board_slip_speed_mps",
             max_board_slip_speed_mps)
      .Expect(max_board_slip_speed_mps <= 2.0, "max_board_slip_speed_mps", "expected at most 2 m/s",
              max_board_slip_speed_mps)
      .Expect(board_slip_max_angle_rad >= 0.0 && board_slip_max_angle_rad <= M_PI,
              "board_slip_max_angle_rad", "expected a value in [0, pi]", board_slip_max_angle_rad)
      .NonNegative("max_elevation_m", max_elevation_m)
      .Expect(max_elevation_m <= 0.5, "max_elevation_m", "expected at most 0.5 m", max_elevation_m)
      .Positive("max_step_rise_m", max_step_rise_m)
      .Expect(max_step_rise_m <= 0.2, "max_step_rise_m", "expected at most 0.2 m", max_step_rise_m)
      .Expect(max_ramp_slope_rad > 0.0 && max_ramp_slope_rad <= 0.45, "max_ramp_slope_rad",
              "expected a value in (0, 0.45] rad", max_ramp_slope_rad)
      .Positive("mine_min_passage_width_m", mine_min_passage_width_m)
      .Range("mine_min_passage_width_m", mine_min_passage_width_m, "mine_max_passage_width_m",
             mine_max_passage_width_m)
      .Positive("mine_min_room_width_m", mine_min_room_width_m)
      .Range("mine_min_room_width_m", mine_min_room_width_m, "mine_max_room_width_m",
             mine_max_room_width_m)
      .Probability("mine_room_probability", mine_room_probability)
      .Expect(mine_min_segment_m >= 5.0, "mine_min_segment_m", "expected at least 5 m",
              mine_min_segment_m)
      .Range("mine_min_segment_m", mine_min_segment_m, "mine_max_segment_m", mine_max_segment_m)
      .Expect(mine_max_slope_rad >= 0.0 && mine_max_slope_rad <= 0.3, "mine_max_slope_rad",
              "expected a value in [0, 0.3] rad", mine_max_slope_rad)
      .Probability("mine_slope_probability", mine_slope_probability)
      .NonNegative("mine_dust_patches_per_100m", mine_dust_patches_per_100m)
      .Probability("mine_slip_probability", mine_slip_probability)
      .Positive("min_blackout_s", min_blackout_s)
      .Range("min_blackout_s", min_blackout_s, "max_blackout_s", max_blackout_s)
      .Positive("min_blackout_gap_s", min_blackout_gap_s)
      .Range("min_blackout_gap_s", min_blackout_gap_s, "max_blackout_gap_s", max_blackout_gap_s);
  return c.ok();
}

bool ScenarioOptions::IsValid(std::string* why) const {
  Checker c(why);
  c.Expect(std::isfinite(duration_s) && duration_s >= 1.0 && duration_s <= 24 * 3600.0,
           "duration_s", "expected a duration in [1, 86400] s", duration_s);
  if (!c.ok()) return false;
  std::string sub;
  if (!motion.IsValid(&sub)) {
    if (why != nullptr) *why = "motion." + sub;
    return false;
  }
  if (!gait.IsValid(&sub)) {
    if (why != nullptr) *why = "gait." + sub;
    return false;
  }
  if (!terrain.IsValid(&sub)) {
    if (why != nullptr) *why = "terrain." + sub;
    return false;
  }
  return true;
}

}  // namespace sim
}  // namespace vikd
