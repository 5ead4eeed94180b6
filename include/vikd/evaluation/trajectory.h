// Trajectories for evaluation, and their file formats (docs/evaluation.md, "Formats").
//
// A Trajectory is a list of stamped poses T_W_B (the pose of the evaluated body frame in the
// world frame of its file). Readers are strict about malformed content: it throws InputError with
// "file:line: field 'x': what was expected" (docs/conventions.md "Errors and bad input"); a row
// repeating the previous timestamp is dropped and counted, as evo tolerates it. Supported
// formats:
//   TUM    `t tx ty tz qx qy qz qw`, t in seconds, whitespace separated, '#' comment lines.
//   KITTI  12 numbers per line, the row-major 3x4 matrix [R | t]; no timestamps (associated by
//          index); the reader sets t_ns = index · 1 s and has_timestamps = false.
//   EuRoC  CSV `#t_ns,px,py,pz,qw,qx,qy,qz[,...]` (vikd groundtruth.csv, or EuRoC's original
//          state_groundtruth_estimate0/data.csv header); extra columns are ignored.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <string>
#include <vector>

#include "vikd/core/types.h"

namespace vikd::evaluation {

/// Largest accepted |‖q‖ − 1| of a quaternion read from a file or given in memory; accepted
/// quaternions are normalised. Catches zero or garbage quaternions, not rounding of printed
/// values (files with 4 decimals have errors of ~1e-4).
inline constexpr double kMaxQuaternionNormError = 1e-2;
/// Largest accepted max|RᵀR − I| of a KITTI rotation block; accepted ones are orthonormalised.
inline constexpr double kMaxRotationOrthonormalityError = 1e-2;

struct StampedPose {
  Timestamp t_ns = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();            // p_W_B [m]
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // R_W_B, unit

  Eigen::Isometry3d T() const;
  static StampedPose FromIsometry(Timestamp t_ns, const Eigen::Isometry3d& T);
};

/// Rows a trajectory reader dropped because their timestamp equals the previous row's
/// (docs/evaluation.md "Formats"). Exact duplicates repeat the previous pose number for number;
/// conflicting ones have another pose, and the earlier row is kept (the pose evo's nearest-time
/// association would use). Line numbers are 1-based, 0 when there is none.
struct DroppedRows {
  size_t exact = 0;
  size_t conflicting = 0;
  int first_exact_line = 0;
  int first_exact_kept_line = 0;  // the line the first exact duplicate repeats
  int first_conflicting_line = 0;
  int first_conflicting_kept_line = 0;
  double max_conflict_m = 0.0;  // largest position difference of a conflicting duplicate [m]
  size_t total() const { return exact + conflicting; }
};

struct Trajectory {
  /// File path or label, used in error messages.
  std::string name;
  /// False for KITTI files: poses are associated by index, t_ns = index · 1 s.
  bool has_timestamps = true;
  std::vector<StampedPose> poses;
  /// Rows the file reader dropped (always zero for trajectories built in memory).
  DroppedRows dropped;

  size_t size() const { return poses.size(); }
  bool empty() const { return poses.empty(); }
  std::vector<Eigen::Vector3d> Positions() const;
};

/// In-memory conversions (no validation; Evaluate validates).
Trajectory TrajectoryFromPoses(const std::vector<PoseSample>& poses, const std::string& name);
Trajectory TrajectoryFromGroundTruth(const std::vector<GroundTruthState>& groundtruth,
                                     const std::string& name);

/// Checks an in-memory trajectory: finite values, |‖q‖ − 1| ≤ kMaxQuaternionNormError, strictly
/// increasing timestamps (when has_timestamps). Throws InputError naming trajectory.name and
/// the pose index ("poses[17]").
void ValidateTrajectory(const Trajectory& trajectory);

/// A warning for the rows a reader dropped ("file: dropped 1 exact duplicate row(s) ..."), one
/// line per kind; empty when none were dropped.
std::string DroppedRowsWarning(const Trajectory& trajectory);

enum class TrajectoryFormat { kTum, kKitti, kEuroc };

/// "tum", "kitti", "euroc".
std::string ToString(TrajectoryFormat format);
/// Parses "tum" | "kitti" | "euroc" (lower case). Returns false for anything else.
bool ParseTrajectoryFormat(const std::string& name, TrajectoryFormat* format);
/// By extension: .tum/.txt → TUM, .csv → EuRoC, .kitti → KITTI. Throws InputError otherwise.
TrajectoryFormat FormatFromExtension(const std::string& path);

/// Reads a trajectory file (TUM, EuRoC CSV: with timestamps). Tolerant like evo of repeated
/// timestamps: a row whose timestamp equals the previous row's is dropped and counted in
/// `Trajectory::dropped` (exact or conflicting duplicate, see DroppedRows). Throws InputError
/// (missing file, malformed line, NaN/Inf, non-unit quaternion, decreasing timestamps, empty
/// file).
Trajectory ReadTrajectory(const std::string& path, TrajectoryFormat format);
Trajectory ReadTumTrajectory(const std::string& path);
Trajectory ReadKittiTrajectory(const std::string& path);
Trajectory ReadEurocTrajectory(const std::string& path);

/// Writes a trajectory; numbers with round-trip precision, TUM times exactly to the
/// nanosecond ("%.9f" from the integer). Throws InputError when the file cannot be written.
void WriteTrajectory(const Trajectory& trajectory, const std::string& path,
                     TrajectoryFormat format);
void WriteTumTrajectory(const Trajectory& trajectory, const std::string& path);
void WriteKittiTrajectory(const Trajectory& trajectory, const std::string& path);
void WriteEurocTrajectory(const Trajectory& trajectory, const std::string& path);

/// Parses a decimal number of seconds ("1403636579.763555527", "-0.5", "1.2e3") into exact
/// nanoseconds, rounding half away from zero below 1 ns. Returns false for anything else
/// (including nan, inf, hex and out-of-range values).
bool ParseSecondsToNs(const std::string& text, Timestamp* t_ns);
/// Exact "%.9f"-style seconds of a timestamp ("-0.000000001").
std::string FormatSeconds(Timestamp t_ns);
/// Shortest decimal text that reads back to exactly `value` (std::to_chars).
std::string FormatDouble(double value);

}  // namespace vikd::evaluation
