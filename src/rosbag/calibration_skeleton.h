// The calibration.yaml of an imported bag (internal): what the topic config and the bag give,
// placeholders marked "FILL IN" for what neither knows (IMU noise, camera intrinsics).
#pragma once

#include <string>
#include <vector>

#include "vikd/core/calibration.h"
#include "vikd/core/types.h"
#include "vikd/rosbag/topic_config.h"

namespace vikd::rosbag_internal {

struct CameraSize {
  int id = 0;
  int width = 0, height = 0;
};

struct CalibrationSkeleton {
  Calibration calibration;
  std::vector<std::string> fill_in;    // dotted fields holding placeholders
  std::vector<std::string> defaulted;  // fields at the documented default of docs/formats.md
  std::vector<std::string> measured;   // fields measured in the bag (imu.rate_hz)
};

/// Fills a calibration from the config; `imu` gives the rate when the config has none.
CalibrationSkeleton MakeCalibrationSkeleton(const RosbagTopicConfig& config,
                                            const std::vector<ImuSample>& imu,
                                            const std::vector<CameraSize>& cameras);

/// Writes it with vikd::WriteCalibration, then marks each listed field with a comment and puts
/// `header` (comment lines) on top. Throws InputError.
void WriteCalibrationSkeleton(const CalibrationSkeleton& skeleton, const std::string& header,
                              const std::string& path);

}  // namespace vikd::rosbag_internal
