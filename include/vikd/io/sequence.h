// Sequence: one logged run in vikd's directory format (docs/formats.md), fully validated.
//
// Reading is strict: a malformed file throws InputError with "file:line: field 'x': what was
// expected". Policies for bad values are in docs/formats.md ("Bad input") and
// docs/robustness.md (every class of bad input, with plausibility ranges).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/io/calibration.h"

namespace vikd {

struct SequenceInfo {
  std::string name;
  std::string description;
  double duration_s = 0.0;
  std::vector<std::string> tags;
  std::string calibration = "calibration.yaml";
};

struct JointTable {
  std::vector<std::string> names;  // URDF joint names, column order of q_/dq_/tau_
  bool has_velocity = false;
  bool has_torque = false;
  std::vector<JointState> samples;
  int IndexOf(const std::string& joint) const;  // -1 if absent
};

struct ContactTable {
  std::vector<std::string> feet;  // foot frames, column order
  std::vector<ContactState> samples;
};

/// One stretch of terrain (simulator output terrain.csv: `#t_start_ns,t_end_ns,terrain`).
struct TerrainInterval {
  Timestamp t_start_ns = 0;
  Timestamp t_end_ns = 0;
  std::string terrain;  // rigid, slippery, soft, ramp, step, blackout, ...
};

/// The `foot` of an event that moves every foot together (board_slip).
constexpr const char kAllFeet[] = "all";

/// One perturbation (simulator output events.csv: `#t_start_ns,t_end_ns,foot,type,magnitude`):
/// slip of one foot [m/s peak speed], sink [m], or board_slip of the whole robot [m/s peak
/// speed; foot `all`].
struct FootEvent {
  Timestamp t_start_ns = 0;
  Timestamp t_end_ns = 0;
  std::string foot;
  std::string type;  // "slip", "sink" or "board_slip"
  double magnitude = 0.0;
};

/// Ground-truth quaternions with | |q| - 1 | above this are rejected; smaller deviations are
/// normalized (deviations below 1e-12 are kept as written, so round trips are exact).
constexpr double kGroundTruthQuaternionTolerance = 1e-3;

/// Physically plausible ranges of logged values (docs/robustness.md). A finite value beyond them
/// is not a measurement but a corrupted one (a bit flip, uninitialised memory, wrong units) that
/// would break the estimators' numerics. IMU samples beyond them are dropped and counted (an
/// isolated bad sample leaves a gap the estimators bridge); any other value beyond them is an
/// InputError naming file, line and field. Limits are per component (per axis, per joint).
struct PlausibleRanges {
  /// |ω| per axis [rad/s]: ±2000 deg/s (34.9 rad/s) is the full scale of common MEMS gyros
  /// (BMI088, ICM-42688, ADIS1646x); no sample of such a sensor can exceed it.
  double max_abs_gyro_rad_s = 35.0;
  /// |a| per axis [m/s²]: 24 g, the widest full scale of common MEMS accelerometers (BMI088;
  /// ICM-42688 and most robot IMUs have 16 g, ADIS16448 18 g).
  double max_abs_accel_m_s2 = 24.0 * 9.80665;
  /// Dropping more than this fraction of the IMU samples (and more than one) is an error:
  /// many samples beyond full scale mean wrong units or a broken sensor, not isolated outliers.
  double max_dropped_imu_fraction = 0.01;
  /// |q| per joint [rad, or m for prismatic joints]: two turns either way.
  double max_abs_joint_position = 4.0 * 3.14159265358979323846;
  /// |dq| per joint [rad/s or m/s]: ~10× the fastest legged-robot joints.
  double max_abs_joint_velocity = 100.0;
  /// |tau| per joint [Nm or N].
  double max_abs_joint_torque = 1e4;
  /// |value| of a contacts.csv cell (a force [N] or a probability) [N]: 10 t.
  double max_abs_contact_force_n = 1e5;
  /// Ground truth: |p| per axis [m], |v| per axis [m/s]. Its IMU biases are limited by the
  /// gyro and accelerometer ranges above: a bias beyond full scale could not be observed.
  double max_abs_position_m = 1e6;
  double max_abs_velocity_m_s = 100.0;
  bool IsValid(std::string* why) const;
};

struct ReadOptions {
  /// Largest accepted gap between consecutive IMU samples [s]; larger gaps are an error.
  double max_imu_gap_s = 0.5;
  /// Plausibility limits of the values in the CSV files (see PlausibleRanges).
  PlausibleRanges ranges;
  /// Validate joint and foot names against the URDF of the calibration (when it has a robot).
  bool check_urdf_names = true;
  /// Load cam<k>/data.csv image lists (images themselves are not decoded).
  bool load_images = true;
  bool IsValid(std::string* why) const;
};

struct Sequence {
  std::string dir;  // absolute
  SequenceInfo info;
  Calibration calibration;
  std::vector<ImuSample> imu;                 // always present, strictly increasing
  size_t dropped_imu_samples = 0;             // beyond ReadOptions::ranges, not in `imu`
  JointTable joints;                          // empty when joints.csv is absent
  ContactTable contacts;                      // empty when contacts.csv is absent
  std::vector<FeatureObservation> features;   // empty when features.csv is absent
  std::vector<CameraFrame> images;            // all cameras, sorted by time
  std::vector<GroundTruthState> groundtruth;  // empty when groundtruth.csv is absent
  std::vector<TerrainInterval> terrain;       // optional (simulator)
  std::vector<FootEvent> events;              // optional (simulator)

  bool HasJoints() const { return !joints.samples.empty(); }
  bool HasContacts() const { return !contacts.samples.empty(); }
  bool HasFeatures() const { return !features.empty(); }
  bool HasGroundTruth() const { return !groundtruth.empty(); }
};

/// Reads a sequence directory. Throws InputError.
Sequence ReadSequence(const std::string& dir, const ReadOptions& options = {});

/// Writes every non-empty part of a sequence (and sequence.yaml, calibration.yaml) to `dir`,
/// creating it. Numbers are written with round-trip precision. Throws InputError on I/O failure.
void WriteSequence(const Sequence& sequence, const std::string& dir);

// Single-file readers and writers (used by the above, and by tools and tests). The readers
// apply `ranges`; ReadImuCsv drops IMU samples beyond them (logged, and counted in `*dropped`
// when given) and throws when more than ranges.max_dropped_imu_fraction are.
std::vector<ImuSample> ReadImuCsv(const std::string& path, const PlausibleRanges& ranges = {},
                                  size_t* dropped = nullptr);
std::vector<GroundTruthState> ReadGroundTruthCsv(const std::string& path,
                                                 const PlausibleRanges& ranges = {});
JointTable ReadJointsCsv(const std::string& path, const PlausibleRanges& ranges = {});
ContactTable ReadContactsCsv(const std::string& path, const PlausibleRanges& ranges = {});
std::vector<FeatureObservation> ReadFeaturesCsv(const std::string& path);
std::vector<CameraFrame> ReadCameraCsv(const std::string& path, int camera_id);
SequenceInfo ReadSequenceYaml(const std::string& path);
std::vector<TerrainInterval> ReadTerrainCsv(const std::string& path);
std::vector<FootEvent> ReadEventsCsv(const std::string& path);
void WriteImuCsv(const std::vector<ImuSample>& imu, const std::string& path);
void WriteGroundTruthCsv(const std::vector<GroundTruthState>& gt, const std::string& path);
void WriteJointsCsv(const JointTable& joints, const std::string& path);
void WriteContactsCsv(const ContactTable& contacts, const std::string& path);
void WriteFeaturesCsv(const std::vector<FeatureObservation>& features, const std::string& path);
void WriteSequenceYaml(const SequenceInfo& info, const std::string& path);
/// Writes `#t_ns,filename` rows for the frames of one camera (file names only, no folders).
void WriteCameraCsv(const std::vector<CameraFrame>& frames, const std::string& path);
void WriteTerrainCsv(const std::vector<TerrainInterval>& terrain, const std::string& path);
void WriteEventsCsv(const std::vector<FootEvent>& events, const std::string& path);

/// Reads an EuRoC ASL folder (the one holding mav0/, or mav0 itself): imu0, cam0/cam1 and
/// state_groundtruth_estimate0 when present, with sensor.yaml noise and T_BS. B is EuRoC's body
/// frame; the ground truth describes the IMU (groundtruth.frame: imu). Only `max_imu_gap_s`,
/// `ranges` and `load_images` of the options apply. Throws InputError.
Sequence ReadEurocAsl(const std::string& dir, const ReadOptions& options = {});

}  // namespace vikd
