#include "vikd/simulation/sensors.h"

#include <cmath>
#include <sstream>

namespace vikd {
namespace sim {
namespace {

bool Fail(std::string* why, const std::string& field, const std::string& what, double v) {
  if (why != nullptr) {
    std::ostringstream s;
    s << field << ": " << what << ", got " << v;
    *why = s.str();
  }
  return false;
}
bool NonNegative(double v) { return std::isfinite(v) && v >= 0.0; }
bool Positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

bool ImuSimOptions::IsValid(std::string* why) const {
  if (!Positive(rate_hz) || rate_hz > 10000.0) {
    return Fail(why, "imu.rate_hz", "expected a rate in (0, 10000] Hz", rate_hz);
  }
  for (auto [name, v] :
       {std::pair<const char*, double>{"gyroscope_noise_density", gyroscope_noise_density},
        {"gyroscope_random_walk", gyroscope_random_walk},
        {"accelerometer_noise_density", accelerometer_noise_density},
        {"accelerometer_random_walk", accelerometer_random_walk},
        {"min_gyro_bias", min_gyro_bias},
        {"min_accel_bias", min_accel_bias},
        {"vibration_min_amplitude", vibration_min_amplitude},
        {"vibration_gyro_ratio", vibration_gyro_ratio}}) {
    if (!NonNegative(v)) return Fail(why, std::string("imu.") + name, "expected a value >= 0", v);
  }
  if (!Positive(vibration_reference_speed_mps)) {
    return Fail(why, "imu.vibration_reference_speed_mps", "expected a speed > 0",
                vibration_reference_speed_mps);
  }
  if (!(vibration_rest_fraction >= 0.0 && vibration_rest_fraction <= 1.0)) {
    return Fail(why, "imu.vibration_rest_fraction", "expected a value in [0, 1]",
                vibration_rest_fraction);
  }
  if (!(max_gyro_bias >= min_gyro_bias)) {
    return Fail(why, "imu.max_gyro_bias", "expected >= min_gyro_bias", max_gyro_bias);
  }
  if (!(max_accel_bias >= min_accel_bias)) {
    return Fail(why, "imu.max_accel_bias", "expected >= min_accel_bias", max_accel_bias);
  }
  if (!Positive(vibration_min_hz) || !(vibration_max_hz >= vibration_min_hz)) {
    return Fail(why, "imu.vibration_min_hz", "expected 0 < vibration_min_hz <= vibration_max_hz",
                vibration_min_hz);
  }
  if (!(vibration_max_amplitude >= vibration_min_amplitude)) {
    return Fail(why, "imu.vibration_max_amplitude", "expected >= vibration_min_amplitude",
                vibration_max_amplitude);
  }
  if (!Positive(vibration_min_decay_s) || !(vibration_max_decay_s >= vibration_min_decay_s)) {
    return Fail(why, "imu.vibration_min_decay_s",
                "expected 0 < vibration_min_decay_s <= vibration_max_decay_s",
                vibration_min_decay_s);
  }
  return true;
}

bool JointSimOptions::IsValid(std::string* why) const {
  if (!NonNegative(position_noise)) {
    return Fail(why, "joints.position_noise", "expected a value >= 0", position_noise);
  }
  if (!NonNegative(encoder_offset_rad) || encoder_offset_rad > 0.1) {
    return Fail(why, "joints.encoder_offset_rad", "expected a value in [0, 0.1] rad",
                encoder_offset_rad);
  }
  if (!NonNegative(foot_radius_m) || foot_radius_m > 0.1) {
    return Fail(why, "joints.foot_radius_m", "expected a value in [0, 0.1] m", foot_radius_m);
  }
  if (!NonNegative(velocity_noise)) {
    return Fail(why, "joints.velocity_noise", "expected a value >= 0", velocity_noise);
  }
  if (!Positive(robot_mass_kg)) {
    return Fail(why, "joints.robot_mass_kg", "expected a mass > 0", robot_mass_kg);
  }
  if (!NonNegative(torque_noise)) {
    return Fail(why, "joints.torque_noise", "expected a value >= 0", torque_noise);
  }
  if (encoder_bits < 0 || encoder_bits > 30) {
    return Fail(why, "joints.encoder_bits", "expected 0 (off) to 30", encoder_bits);
  }
  return true;
}

bool ContactSimOptions::IsValid(std::string* why) const {
  if (!NonNegative(min_touchdown_delay_s) || !(max_touchdown_delay_s >= min_touchdown_delay_s) ||
      max_touchdown_delay_s > 0.1) {
    return Fail(why, "contacts.max_touchdown_delay_s",
                "expected 0 <= min_touchdown_delay_s <= max_touchdown_delay_s <= 0.1 s",
                max_touchdown_delay_s);
  }
  if (!NonNegative(min_liftoff_delay_s) || !(max_liftoff_delay_s >= min_liftoff_delay_s) ||
      max_liftoff_delay_s > 0.1) {
    return Fail(why, "contacts.max_liftoff_delay_s",
                "expected 0 <= min_liftoff_delay_s <= max_liftoff_delay_s <= 0.1 s",
                max_liftoff_delay_s);
  }
  if (!Positive(edge_time_s)) {
    return Fail(why, "contacts.edge_time_s", "expected a value > 0", edge_time_s);
  }
  if (!NonNegative(noise)) return Fail(why, "contacts.noise", "expected a value >= 0", noise);
  if (!(false_contact_probability >= 0.0 && false_contact_probability <= 1.0)) {
    return Fail(why, "contacts.false_contact_probability", "expected a value in [0, 1]",
                false_contact_probability);
  }
  if (!(dropout_probability >= 0.0 && dropout_probability <= 1.0)) {
    return Fail(why, "contacts.dropout_probability", "expected a value in [0, 1]",
                dropout_probability);
  }
  if (!Positive(min_misdetection_s) || !(max_misdetection_s >= min_misdetection_s)) {
    return Fail(why, "contacts.min_misdetection_s",
                "expected 0 < min_misdetection_s <= max_misdetection_s", min_misdetection_s);
  }
  return true;
}

bool CameraSimOptions::IsValid(std::string* why) const {
  if (!Positive(rate_hz) || rate_hz > 1000.0) {
    return Fail(why, "camera.rate_hz", "expected a rate in (0, 1000] Hz", rate_hz);
  }
  if (width <= 0 || height <= 0) {
    return Fail(why, "camera.width", "expected a positive image size", width);
  }
  if (!Positive(fx) || !Positive(fy) || !std::isfinite(cx) || !std::isfinite(cy)) {
    return Fail(why, "camera.fx", "expected finite intrinsics with fx, fy > 0", fx);
  }
  if (!distortion.allFinite()) {
    return Fail(why, "camera.distortion", "expected finite coefficients", 0.0);
  }
  if (!NonNegative(pixel_noise)) {
    return Fail(why, "camera.pixel_noise", "expected a value >= 0", pixel_noise);
  }
  if (!(outlier_fraction >= 0.0 && outlier_fraction <= 1.0)) {
    return Fail(why, "camera.outlier_fraction", "expected a value in [0, 1]", outlier_fraction);
  }
  if (!Positive(min_range_m) || !(max_range_m > min_range_m)) {
    return Fail(why, "camera.max_range_m", "expected 0 < min_range_m < max_range_m", max_range_m);
  }
  if (!NonNegative(border_px)) {
    return Fail(why, "camera.border_px", "expected a value >= 0", border_px);
  }
  if (!(min_view_cosine >= 0.0 && min_view_cosine < 1.0)) {
    return Fail(why, "camera.min_view_cosine", "expected a value in [0, 1)", min_view_cosine);
  }
  if (target_features < 0 || target_features > 100000) {
    return Fail(why, "camera.target_features", "expected 0 to 100000", target_features);
  }
  if (!(mean_track_length_frames >= 1.0)) {
    return Fail(why, "camera.mean_track_length_frames", "expected a value >= 1",
                mean_track_length_frames);
  }
  if (max_track_length_frames < 1) {
    return Fail(why, "camera.max_track_length_frames", "expected a value >= 1",
                max_track_length_frames);
  }
  if (!NonNegative(fade_s)) return Fail(why, "camera.fade_s", "expected a value >= 0", fade_s);
  if (!NonNegative(wall_landmark_density) || !NonNegative(floor_landmark_density) ||
      !NonNegative(ceiling_landmark_density) || wall_landmark_density > 100.0 ||
      floor_landmark_density > 100.0 || ceiling_landmark_density > 100.0) {
    return Fail(why, "camera.wall_landmark_density", "expected densities in [0, 100] per m²",
                wall_landmark_density);
  }
  if (room_pillars < 0 || room_pillars > 64) {
    return Fail(why, "camera.room_pillars", "expected 0 to 64 pillars", room_pillars);
  }
  if (!(min_pillar_radius_m > 0.0 && max_pillar_radius_m >= min_pillar_radius_m &&
        max_pillar_radius_m <= 2.0)) {
    return Fail(why, "camera.max_pillar_radius_m",
                "expected 0 < min_pillar_radius_m <= max_pillar_radius_m <= 2 m",
                max_pillar_radius_m);
  }
  if (!NonNegative(pillar_clearance_m)) {
    return Fail(why, "camera.pillar_clearance_m", "expected a value >= 0", pillar_clearance_m);
  }
  return true;
}

SensorOptions SensorOptions::NoiseFree() {
  SensorOptions s;
  s.imu.white_noise = false;
  s.imu.bias_random_walk = false;
  s.imu.min_gyro_bias = s.imu.max_gyro_bias = 0.0;
  s.imu.min_accel_bias = s.imu.max_accel_bias = 0.0;
  s.imu.touchdown_vibration = false;
  s.joints.position_noise = 0.0;
  s.joints.velocity_noise = 0.0;
  s.joints.encoder_bits = 0;
  s.joints.torque_noise = 0.0;
  s.contacts.min_touchdown_delay_s = s.contacts.max_touchdown_delay_s = 0.0;
  s.contacts.min_liftoff_delay_s = s.contacts.max_liftoff_delay_s = 0.0;
  s.contacts.edge_time_s = 1e-5;
  s.contacts.noise = 0.0;
  s.contacts.false_contact_probability = 0.0;
  s.contacts.dropout_probability = 0.0;
  s.camera.pixel_noise = 0.0;
  s.camera.outlier_fraction = 0.0;
  return s;
}

bool SensorOptions::IsValid(std::string* why) const {
  return imu.IsValid(why) && joints.IsValid(why) && contacts.IsValid(why) && camera.IsValid(why);
}

bool OutputOptions::IsValid(std::string* why) const {
  for (int d : {imu_decimals, joint_position_decimals, joint_velocity_decimals, contact_decimals,
                pixel_decimals, position_decimals, quaternion_decimals, bias_decimals}) {
    if (d < 0 || d > 15) return Fail(why, "output.*_decimals", "expected 0 to 15 decimals", d);
  }
  return true;
}

}  // namespace sim
}  // namespace vikd
