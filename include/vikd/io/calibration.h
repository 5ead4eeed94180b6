// Reading and writing calibration.yaml (docs/formats.md) into the structs of
// vikd/core/calibration.h.
//
// LoadCalibration parses standard YAML
// with yaml-cpp, resolves relative paths against the YAML file's directory, resolves URDF
// link names (`imu.frame`, `cameras[].frame`) to extrinsics through the robot's URDF, and
// throws InputError naming the file, the field and what was expected.
#pragma once

#include <string>

#include "vikd/core/calibration.h"

namespace vikd {

/// Reads and validates calibration.yaml. Throws InputError.
Calibration LoadCalibration(const std::string& path);
/// Writes a calibration.yaml that LoadCalibration reads back to the same values. Extrinsics are
/// written as URDF frames when `frame` is set, else as 16 row-major numbers. `urdf` is written
/// relative to the output file's directory when possible.
void WriteCalibration(const Calibration& calibration, const std::string& path);

}  // namespace vikd
