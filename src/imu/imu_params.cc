#include "vikd/imu/imu_params.h"

#include <cmath>

namespace vikd {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

}  // namespace

bool ImuNoiseParams::IsValid(std::string* why) const {
  const struct {
    const char* name;
    double value;
    bool allow_zero;
  } fields[] = {
      {"gyroscope_noise_density", gyroscope_noise_density, false},
      {"gyroscope_random_walk", gyroscope_random_walk, false},
      {"accelerometer_noise_density", accelerometer_noise_density, false},
      {"accelerometer_random_walk", accelerometer_random_walk, false},
      {"gravity_magnitude", gravity_magnitude, false},
      {"reintegration_threshold_ba", reintegration_threshold_ba, true},
      {"reintegration_threshold_bg", reintegration_threshold_bg, true},
  };
  for (const auto& f : fields) {
    if (!std::isfinite(f.value)) {
      return Fail(
          why, std::string(f.name) + ": expected a finite number, got " + std::to_string(f.value));
    }
    if (f.allow_zero ? f.value < 0.0 : f.value <= 0.0) {
      return Fail(why, std::string(f.name) + (f.allow_zero ? ": expected ≥ 0" : ": expected > 0") +
                           ", got " + std::to_string(f.value));
    }
  }
  if (scheme != ImuIntegrationScheme::kEuler && scheme != ImuIntegrationScheme::kMidpoint) {
    return Fail(why, "scheme: unknown integration scheme");
  }
  return true;
}

}  // namespace vikd
