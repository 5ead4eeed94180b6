// Schema-parameterized readers shared by the vikd and the EuRoC ASL formats (internal).
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/io/sequence.h"

namespace vikd::io_internal {

/// Column names of one CSV layout. `strip_units` removes EuRoC's " [unit]" suffixes from header
/// names before they are matched.
struct ImuSchema {
  std::array<std::string, 7> columns;  // t, wx, wy, wz, ax, ay, az
  bool strip_units = false;
};
struct GroundTruthSchema {
  std::array<std::string, 8> pose;      // t, px, py, pz, qw, qx, qy, qz
  std::array<std::string, 3> velocity;  // vx, vy, vz
  std::array<std::string, 6> biases;    // bgx, bgy, bgz, bax, bay, baz
  bool strip_units = false;
};
struct CameraSchema {
  std::array<std::string, 2> columns;  // t, filename
  bool strip_units = false;
};

const ImuSchema& VikdImuSchema();
const ImuSchema& EurocImuSchema();
const GroundTruthSchema& VikdGroundTruthSchema();
const GroundTruthSchema& EurocGroundTruthSchema();
const CameraSchema& VikdCameraSchema();
const CameraSchema& EurocCameraSchema();

/// IMU samples of one file with the file line of each, and the samples dropped as beyond
/// PlausibleRanges (logged with file:line:field; not in `samples`).
struct ImuRead {
  std::vector<ImuSample> samples;
  std::vector<int> lines;  // lines[i]: the line of samples[i]
  size_t dropped = 0;
};

/// Throws InputError when more than ranges.max_dropped_imu_fraction (and more than one) of the
/// samples are beyond the ranges.
ImuRead ReadImu(const std::string& path, const ImuSchema& schema, const PlausibleRanges& ranges);
std::vector<GroundTruthState> ReadGroundTruth(const std::string& path,
                                              const GroundTruthSchema& schema,
                                              const PlausibleRanges& ranges);
/// Image paths are `<folder of path>/data/<filename>`; each must exist when `check_files`.
std::vector<CameraFrame> ReadCamera(const std::string& path, int camera_id,
                                    const CameraSchema& schema, bool check_files);

/// Rejects an IMU stream with fewer than 2 samples or with a gap longer than `max_gap_s` (a gap
/// left by dropped samples included); `path` names the file the samples came from,
/// `time_field` its time column.
void CheckImuStream(const ImuRead& imu, double max_gap_s, const std::string& path,
                    const std::string& time_field);

}  // namespace vikd::io_internal
