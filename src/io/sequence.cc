#include "vikd/io/sequence.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <system_error>
#include <utility>

#include "readers_internal.h"
#include "vikd/core/error.h"
#include "vikd/io/csv.h"
#include "vikd/io/yaml_utils.h"
#include "vikd/robot/robot_model.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;

// Data row i (0-based) of a file read by CsvReader is on line i + 2: the header is line 1 and
// empty lines are only accepted at the end.
int LineOfRow(size_t i) { return static_cast<int>(i) + 2; }

// Cells are read into locals first: an exception thrown inside an Eigen comma initializer
// would trip its "too few coefficients" assertion in builds with assertions enabled, and
// function-argument evaluation order would make the reported column unspecified.
Eigen::Vector3d ReadVector3(const CsvReader& csv, int x, int y, int z) {
  const double vx = csv.Double(x);
  const double vy = csv.Double(y);
  const double vz = csv.Double(z);
  return Eigen::Vector3d(vx, vy, vz);
}

// What a value beyond a plausible range is told: the limit, its unit and the option.
std::string RangeWhat(double value, double limit, const std::string& unit,
                      const std::string& option) {
  return "expected |value| <= " + FormatDouble(limit) + " " + unit +
         " (a physically plausible value: ReadOptions::ranges." + option +
         ", docs/robustness.md), got " + FormatDouble(value);
}

// A finite cell within ±limit; beyond it is an InputError naming the line and the column.
double ReadBounded(const CsvReader& csv, int column, double limit, const std::string& unit,
                   const std::string& option) {
  const double value = csv.Double(column);
  if (!(std::abs(value) <= limit)) csv.Fail(column, RangeWhat(value, limit, unit, option));
  return value;
}

Eigen::Vector3d ReadBoundedVector3(const CsvReader& csv, const int* columns, double limit,
                                   const std::string& unit, const std::string& option) {
  const double x = ReadBounded(csv, columns[0], limit, unit, option);
  const double y = ReadBounded(csv, columns[1], limit, unit, option);
  const double z = ReadBounded(csv, columns[2], limit, unit, option);
  return Eigen::Vector3d(x, y, z);
}

// Index 0..5 (wx..az) of the first IMU value beyond the plausible ranges, -1 when none.
int FirstImplausibleImuValue(const ImuSample& s, const PlausibleRanges& ranges) {
  for (int k = 0; k < 3; ++k) {
    if (!(std::abs(s.gyro[k]) <= ranges.max_abs_gyro_rad_s)) return k;
  }
  for (int k = 0; k < 3; ++k) {
    if (!(std::abs(s.accel[k]) <= ranges.max_abs_accel_m_s2)) return 3 + k;
  }
  return -1;
}

// Dropped IMU samples logged one by one; the rest only in the summary line.
constexpr size_t kMaxLoggedImuDrops = 5;

std::vector<std::string> ToVector(const std::string* begin, const std::string* end) {
  return std::vector<std::string>(begin, end);
}

void CheckTextCell(const std::string& text, const std::string& path, const std::string& field) {
  if (text.empty() || text.find_first_of(",\n\r") != std::string::npos) {
    throw InputError(path, 0, field,
                     "cannot write '" + text +
                         "': expected a non-empty text without ',' or "
                         "line breaks");
  }
}

// Writers refuse NaN/Inf: the readers would reject the file they produce.
void RequireFinite(bool finite, const std::string& path, size_t row) {
  if (!finite) {
    throw InputError(path, LineOfRow(row), "",
                     "refusing to write a non-finite value (NaN or Inf) in this row");
  }
}

std::string JoinedPath(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

}  // namespace

namespace io_internal {

const ImuSchema& VikdImuSchema() {
  static const ImuSchema schema{{"t_ns", "wx", "wy", "wz", "ax", "ay", "az"}, false};
  return schema;
}

const GroundTruthSchema& VikdGroundTruthSchema() {
  static const GroundTruthSchema schema{{"t_ns", "px", "py", "pz", "qw", "qx", "qy", "qz"},
                                        {"vx", "vy", "vz"},
                                        {"bgx", "bgy", "bgz", "bax", "bay", "baz"},
                                        false};
  return schema;
}

const CameraSchema& VikdCameraSchema() {
  static const CameraSchema schema{{"t_ns", "filename"}, false};
  return schema;
}

ImuRead ReadImu(const std::string& path, const ImuSchema& schema, const PlausibleRanges& ranges) {
  CsvReader csv(path);
  if (schema.strip_units) csv.StripColumnUnits();
  const std::vector<int> c =
      MapCsvColumns(csv, ToVector(schema.columns.data(), schema.columns.data() + 7));
  ImuRead read;
  TimestampOrderCheck order;
  std::string first_drop;  // the message of the first dropped sample
  int first_drop_line = 0;
  int first_drop_column = -1;
  while (csv.Next()) {
    ImuSample s;
    s.t_ns = csv.Int64(c[0]);
    order.Check(csv, c[0], s.t_ns);
    s.gyro = ReadVector3(csv, c[1], c[2], c[3]);
    s.accel = ReadVector3(csv, c[4], c[5], c[6]);
    const int bad = FirstImplausibleImuValue(s, ranges);
    if (bad < 0) {
      read.samples.push_back(s);
      read.lines.push_back(csv.line());
      continue;
    }
    // Beyond any sensor's full scale: a corrupted sample. Dropped (the estimators bridge the
    // gap it leaves), never passed on: it would make the preintegration non-finite.
    const bool gyro = bad < 3;
    const double value = gyro ? s.gyro[bad] : s.accel[bad - 3];
    const std::string what =
        "dropped this IMU sample: " +
        RangeWhat(value, gyro ? ranges.max_abs_gyro_rad_s : ranges.max_abs_accel_m_s2,
                  gyro ? "rad/s" : "m/s^2", gyro ? "max_abs_gyro_rad_s" : "max_abs_accel_m_s2");
    const std::string message =
        InputError::Format(path, csv.line(), csv.columns()[c[1 + bad]], what);
    if (++read.dropped == 1) {
      first_drop = message;
      first_drop_line = csv.line();
      first_drop_column = c[1 + bad];
    }
    if (read.dropped <= kMaxLoggedImuDrops) LOG(WARNING) << message;
  }
  const size_t rows = read.samples.size() + read.dropped;
  const double allowed =
      std::max(1.0, std::floor(ranges.max_dropped_imu_fraction * static_cast<double>(rows)));
  if (static_cast<double>(read.dropped) > allowed) {
    throw InputError(path, first_drop_line, csv.columns()[first_drop_column],
                     std::to_string(read.dropped) + " of " + std::to_string(rows) +
                         " IMU samples are beyond the plausible ranges, more than "
                         "ReadOptions::ranges.max_dropped_imu_fraction = " +
                         FormatDouble(ranges.max_dropped_imu_fraction) +
                         " (wrong units or a broken sensor?); the first: " + first_drop);
  }
  if (read.dropped > 0) {
    LOG(WARNING) << path << ": dropped " << read.dropped << " of " << rows
                 << " IMU samples beyond the plausible ranges (docs/robustness.md); first: "
                 << first_drop;
  }
  return read;
}

std::vector<GroundTruthState> ReadGroundTruth(const std::string& path,
                                              const GroundTruthSchema& schema,
                                              const PlausibleRanges& ranges) {
  CsvReader csv(path);
  if (schema.strip_units) csv.StripColumnUnits();
  const std::vector<int> c =
      MapCsvColumns(csv, ToVector(schema.pose.data(), schema.pose.data() + 8),
                    {ToVector(schema.velocity.data(), schema.velocity.data() + 3),
                     ToVector(schema.biases.data(), schema.biases.data() + 6)});
  const bool has_velocity = c[8] >= 0;
  const bool has_biases = c[11] >= 0;
  std::vector<GroundTruthState> gt;
  TimestampOrderCheck order;
  while (csv.Next()) {
    GroundTruthState& s = gt.emplace_back();
    s.t_ns = csv.Int64(c[0]);
    order.Check(csv, c[0], s.t_ns);
    s.p_W = ReadBoundedVector3(csv, &c[1], ranges.max_abs_position_m, "m", "max_abs_position_m");
    const double qw = csv.Double(c[4]);
    const Eigen::Vector3d qxyz = ReadVector3(csv, c[5], c[6], c[7]);
    Eigen::Quaterniond q(qw, qxyz.x(), qxyz.y(), qxyz.z());
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) <= kGroundTruthQuaternionTolerance)) {
      csv.Fail(c[4], "expected a unit quaternion (w, x, y, z) with | |q| - 1 | <= " +
                         FormatDouble(kGroundTruthQuaternionTolerance) +
                         ", got |q| = " + FormatDouble(norm));
    }
    // Within 1e-12 of unit norm the numbers are kept bit for bit (exact round trips).
    if (std::abs(norm - 1.0) > 1e-12) q.coeffs() /= norm;
    s.q_W = q;
    s.has_velocity = has_velocity;
    if (has_velocity) {
      s.v_W = ReadBoundedVector3(csv, &c[8], ranges.max_abs_velocity_m_s, "m/s",
                                 "max_abs_velocity_m_s");
    }
    s.has_biases = has_biases;
    if (has_biases) {
      s.b_g =
          ReadBoundedVector3(csv, &c[11], ranges.max_abs_gyro_rad_s, "rad/s", "max_abs_gyro_rad_s");
      s.b_a =
          ReadBoundedVector3(csv, &c[14], ranges.max_abs_accel_m_s2, "m/s^2", "max_abs_accel_m_s2");
    }
  }
  return gt;
}

std::vector<CameraFrame> ReadCamera(const std::string& path, int camera_id,
                                    const CameraSchema& schema, bool check_files) {
  CsvReader csv(path);
  if (schema.strip_units) csv.StripColumnUnits();
  const std::vector<int> c =
      MapCsvColumns(csv, ToVector(schema.columns.data(), schema.columns.data() + 2));
  const fs::path image_dir = fs::path(path).parent_path() / "data";
  std::vector<CameraFrame> frames;
  TimestampOrderCheck order;
  while (csv.Next()) {
    CameraFrame& f = frames.emplace_back();
    f.t_ns = csv.Int64(c[0]);
    order.Check(csv, c[0], f.t_ns);
    f.camera_id = camera_id;
    f.image_path = (image_dir / csv.Text(c[1])).string();
    std::error_code ec;  // a name the OS refuses (too long) is a missing file, not an exception
    if (check_files && !fs::is_regular_file(f.image_path, ec)) {
      csv.Fail(c[1], "image file does not exist: " + f.image_path + " (missing file)");
    }
  }
  return frames;
}

void CheckImuStream(const ImuRead& imu, double max_gap_s, const std::string& path,
                    const std::string& time_field) {
  const std::vector<ImuSample>& s = imu.samples;
  if (s.size() < 2) {
    throw InputError(path, 0, "",
                     "expected at least 2 IMU samples, got " + std::to_string(s.size()) +
                         (imu.dropped > 0 ? " (after dropping " + std::to_string(imu.dropped) +
                                                " beyond the plausible ranges)"
                                          : std::string()));
  }
  for (size_t i = 1; i < s.size(); ++i) {
    // The samples are strictly increasing, so the difference fits in uint64 even when it does
    // not in int64 (DeltaSeconds would overflow for stamps of opposite signs, e.g. -9e18, 9e18).
    const uint64_t gap_ns = static_cast<uint64_t>(s[i].t_ns) - static_cast<uint64_t>(s[i - 1].t_ns);
    const double gap = static_cast<double>(gap_ns) * 1e-9;
    if (gap > max_gap_s) {
      throw InputError(
          path, imu.lines[i], time_field,
          "IMU gap of " + FormatDouble(gap) + " s after the previous sample (line " +
              std::to_string(imu.lines[i - 1]) +
              "): expected at most ReadOptions::max_imu_gap_s = " + FormatDouble(max_gap_s) + " s");
    }
  }
}

}  // namespace io_internal

int JointTable::IndexOf(const std::string& joint) const {
  const auto it = std::find(names.begin(), names.end(), joint);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

bool PlausibleRanges::IsValid(std::string* why) const {
  const std::pair<const char*, double> limits[] = {
      {"max_abs_gyro_rad_s", max_abs_gyro_rad_s},
      {"max_abs_accel_m_s2", max_abs_accel_m_s2},
      {"max_abs_joint_position", max_abs_joint_position},
      {"max_abs_joint_velocity", max_abs_joint_velocity},
      {"max_abs_joint_torque", max_abs_joint_torque},
      {"max_abs_contact_force_n", max_abs_contact_force_n},
      {"max_abs_position_m", max_abs_position_m},
      {"max_abs_velocity_m_s", max_abs_velocity_m_s}};
  for (const auto& [name, value] : limits) {
    if (!(std::isfinite(value) && value > 0.0)) {
      if (why) *why = std::string("ReadOptions::ranges.") + name + " must be finite and > 0";
      return false;
    }
  }
  if (!(max_dropped_imu_fraction >= 0.0 && max_dropped_imu_fraction <= 1.0)) {
    if (why) *why = "ReadOptions::ranges.max_dropped_imu_fraction must be in [0, 1]";
    return false;
  }
  return true;
}

bool ReadOptions::IsValid(std::string* why) const {
  if (!(std::isfinite(max_imu_gap_s) && max_imu_gap_s > 0.0)) {
    if (why) *why = "ReadOptions::max_imu_gap_s must be a positive number of seconds";
    return false;
  }
  return ranges.IsValid(why);
}

std::vector<ImuSample> ReadImuCsv(const std::string& path, const PlausibleRanges& ranges,
                                  size_t* dropped) {
  io_internal::ImuRead read = io_internal::ReadImu(path, io_internal::VikdImuSchema(), ranges);
  if (dropped) *dropped = read.dropped;
  return std::move(read.samples);
}

std::vector<GroundTruthState> ReadGroundTruthCsv(const std::string& path,
                                                 const PlausibleRanges& ranges) {
  return io_internal::ReadGroundTruth(path, io_internal::VikdGroundTruthSchema(), ranges);
}

std::vector<CameraFrame> ReadCameraCsv(const std::string& path, int camera_id) {
  return io_internal::ReadCamera(path, camera_id, io_internal::VikdCameraSchema(), true);
}

JointTable ReadJointsCsv(const std::string& path, const PlausibleRanges& ranges) {
  CsvReader csv(path);
  const auto& columns = csv.columns();
  if (columns.front() != "t_ns") {
    csv.FailHeader(columns.front(),
                   "the first column must be 't_ns' (expected header "
                   "'#t_ns,q_<joint>...,dq_<joint>...[,tau_<joint>...]')");
  }
  JointTable table;
  // Column index of q_, dq_, tau_ of each joint, in the order of the q_ columns.
  std::map<std::string, int> q_col, dq_col, tau_col;
  for (int i = 1; i < csv.NumColumns(); ++i) {
    const std::string& name = columns[i];
    std::map<std::string, int>* target = nullptr;
    std::string joint;
    if (name.rfind("q_", 0) == 0) {
      target = &q_col;
      joint = name.substr(2);
    } else if (name.rfind("dq_", 0) == 0) {
      target = &dq_col;
      joint = name.substr(3);
    } else if (name.rfind("tau_", 0) == 0) {
      target = &tau_col;
      joint = name.substr(4);
    } else {
      csv.FailHeader(name, "unknown column: expected q_<joint>, dq_<joint> or tau_<joint>");
    }
    if (joint.empty()) csv.FailHeader(name, "expected a joint name after the prefix");
    (*target)[joint] = i;
    if (target == &q_col) table.names.push_back(joint);
  }
  if (table.names.empty()) {
    csv.FailHeader("", "expected at least one q_<joint> column");
  }
  auto check_group = [&](const std::map<std::string, int>& group, const std::string& prefix) {
    if (group.empty()) return false;
    for (const auto& [joint, col] : group) {
      if (!q_col.count(joint)) {
        csv.FailHeader(prefix + joint, "column without a matching 'q_" + joint +
                                           "': q_, dq_ and tau_ must name the same joints");
      }
    }
    for (const std::string& joint : table.names) {
      if (!group.count(joint)) {
        csv.FailHeader(prefix + joint,
                       "missing column: q_, dq_ and tau_ must name the same "
                       "joints (a group is either complete or absent)");
      }
    }
    return true;
  };
  table.has_velocity = check_group(dq_col, "dq_");
  table.has_torque = check_group(tau_col, "tau_");
  const size_t n = table.names.size();
  std::vector<int> qi(n), dqi(n, -1), taui(n, -1);
  for (size_t j = 0; j < n; ++j) {
    qi[j] = q_col[table.names[j]];
    if (table.has_velocity) dqi[j] = dq_col[table.names[j]];
    if (table.has_torque) taui[j] = tau_col[table.names[j]];
  }
  TimestampOrderCheck order;
  while (csv.Next()) {
    JointState& s = table.samples.emplace_back();
    s.t_ns = csv.Int64(0);
    order.Check(csv, 0, s.t_ns);
    s.q.resize(static_cast<Eigen::Index>(n));
    for (size_t j = 0; j < n; ++j) {
      s.q[j] = ReadBounded(csv, qi[j], ranges.max_abs_joint_position, "rad (or m)",
                           "max_abs_joint_position");
    }
    if (table.has_velocity) {
      s.dq.resize(static_cast<Eigen::Index>(n));
      for (size_t j = 0; j < n; ++j) {
        s.dq[j] = ReadBounded(csv, dqi[j], ranges.max_abs_joint_velocity, "rad/s (or m/s)",
                              "max_abs_joint_velocity");
      }
    }
    if (table.has_torque) {
      s.tau.resize(static_cast<Eigen::Index>(n));
      for (size_t j = 0; j < n; ++j) {
        s.tau[j] = ReadBounded(csv, taui[j], ranges.max_abs_joint_torque, "Nm (or N)",
                               "max_abs_joint_torque");
      }
    }
  }
  return table;
}

ContactTable ReadContactsCsv(const std::string& path, const PlausibleRanges& ranges) {
  CsvReader csv(path);
  const auto& columns = csv.columns();
  if (columns.front() != "t_ns") {
    csv.FailHeader(columns.front(),
                   "the first column must be 't_ns' (expected header '#t_ns,<foot_frame>...')");
  }
  if (csv.NumColumns() < 2) {
    csv.FailHeader("", "expected at least one foot column after t_ns");
  }
  ContactTable table;
  table.feet.assign(columns.begin() + 1, columns.end());
  const int n = csv.NumColumns() - 1;
  TimestampOrderCheck order;
  while (csv.Next()) {
    ContactState& s = table.samples.emplace_back();
    s.t_ns = csv.Int64(0);
    order.Check(csv, 0, s.t_ns);
    s.values.resize(n);
    for (int j = 0; j < n; ++j) {
      s.values[j] =
          ReadBounded(csv, j + 1, ranges.max_abs_contact_force_n, "N", "max_abs_contact_force_n");
    }
  }
  return table;
}

std::vector<FeatureObservation> ReadFeaturesCsv(const std::string& path) {
  CsvReader csv(path);
  const std::vector<int> c = MapCsvColumns(csv, {"t_ns", "camera_id", "track_id", "u", "v"});
  std::vector<FeatureObservation> features;
  TimestampOrderCheck order(/*allow_repeats=*/true);
  std::set<std::pair<int, int64_t>> seen_at_t;  // (camera, track) at the current timestamp
  Timestamp current_t = 0;
  while (csv.Next()) {
    FeatureObservation& f = features.emplace_back();
    f.t_ns = csv.Int64(c[0]);
    order.Check(csv, c[0], f.t_ns);
    const int64_t camera = csv.Int64(c[1]);
    if (camera < 0 || camera > 1000000) {
      csv.Fail(c[1], "expected a camera id >= 0, got " + std::to_string(camera));
    }
    f.camera_id = static_cast<int>(camera);
    f.track_id = csv.Int64(c[2]);
    const double u = csv.Double(c[3]);
    const double v = csv.Double(c[4]);
    f.uv = Eigen::Vector2d(u, v);
    if (features.size() == 1 || f.t_ns != current_t) {
      seen_at_t.clear();
      current_t = f.t_ns;
    }
    if (!seen_at_t.emplace(f.camera_id, f.track_id).second) {
      csv.Fail(c[2], "track " + std::to_string(f.track_id) + " of camera " +
                         std::to_string(f.camera_id) + " is observed twice at t_ns " +
                         std::to_string(f.t_ns) + " (duplicate)");
    }
  }
  return features;
}

std::vector<TerrainInterval> ReadTerrainCsv(const std::string& path) {
  CsvReader csv(path);
  const std::vector<int> c = MapCsvColumns(csv, {"t_start_ns", "t_end_ns", "terrain"});
  std::vector<TerrainInterval> terrain;
  TimestampOrderCheck order(/*allow_repeats=*/true);
  while (csv.Next()) {
    TerrainInterval& t = terrain.emplace_back();
    t.t_start_ns = csv.Int64(c[0]);
    order.Check(csv, c[0], t.t_start_ns);
    t.t_end_ns = csv.Int64(c[1]);
    if (t.t_end_ns <= t.t_start_ns) {
      csv.Fail(c[1], "expected t_end_ns > t_start_ns = " + std::to_string(t.t_start_ns) + ", got " +
                         std::to_string(t.t_end_ns));
    }
    t.terrain = csv.Text(c[2]);
  }
  return terrain;
}

std::vector<FootEvent> ReadEventsCsv(const std::string& path) {
  CsvReader csv(path);
  const std::vector<int> c =
      MapCsvColumns(csv, {"t_start_ns", "t_end_ns", "foot", "type", "magnitude"});
  std::vector<FootEvent> events;
  TimestampOrderCheck order(/*allow_repeats=*/true);
  while (csv.Next()) {
    FootEvent& e = events.emplace_back();
    e.t_start_ns = csv.Int64(c[0]);
    order.Check(csv, c[0], e.t_start_ns);
    e.t_end_ns = csv.Int64(c[1]);
    if (e.t_end_ns <= e.t_start_ns) {
      csv.Fail(c[1], "expected t_end_ns > t_start_ns = " + std::to_string(e.t_start_ns) + ", got " +
                         std::to_string(e.t_end_ns));
    }
    e.foot = csv.Text(c[2]);
    e.type = csv.Text(c[3]);
    if (e.type != "slip" && e.type != "sink" && e.type != "board_slip") {
      csv.Fail(c[3], "expected 'slip', 'sink' or 'board_slip', got '" + e.type + "'");
    }
    if ((e.type == "board_slip") != (e.foot == kAllFeet)) {
      csv.Fail(c[2], "expected foot '" + std::string(kAllFeet) +
                         "' exactly for type board_slip, got '" + e.foot + "' for " + e.type);
    }
    e.magnitude = csv.Double(c[4]);
    if (e.magnitude < 0.0) {
      csv.Fail(c[4], "expected a magnitude >= 0 (slip, board_slip: m/s, sink: m), got " +
                         FormatDouble(e.magnitude));
    }
  }
  return events;
}

SequenceInfo ReadSequenceYaml(const std::string& path) {
  const YAML::Node root = LoadYamlFile(path);
  const YamlMap map(root, path);
  SequenceInfo info;
  info.name = map.Required<std::string>("name");
  if (info.name.empty()) map.Fail("name", "expected a non-empty sequence name");
  info.description = map.Optional<std::string>("description", "");
  info.duration_s = map.Required<double>("duration_s");
  if (info.duration_s < 0.0) {
    map.Fail("duration_s", "expected a duration >= 0 [s], got " + FormatDouble(info.duration_s));
  }
  info.tags = map.Optional<std::vector<std::string>>("tags", {});
  info.calibration = map.Optional<std::string>("calibration", "calibration.yaml");
  if (info.calibration.empty()) {
    map.Fail("calibration", "expected the path of calibration.yaml, got an empty string");
  }
  return info;
}

// ---------------------------------------------------------------------------------------------
// Writers

void WriteImuCsv(const std::vector<ImuSample>& imu, const std::string& path) {
  std::string out = "#t_ns,wx,wy,wz,ax,ay,az\n";
  out.reserve(imu.size() * 120 + out.size());
  for (size_t i = 0; i < imu.size(); ++i) {
    const ImuSample& s = imu[i];
    RequireFinite(s.gyro.allFinite() && s.accel.allFinite(), path, i);
    AppendInt64(s.t_ns, &out);
    for (int k = 0; k < 3; ++k) {
      out += ',';
      AppendDouble(s.gyro[k], &out);
    }
    for (int k = 0; k < 3; ++k) {
      out += ',';
      AppendDouble(s.accel[k], &out);
    }
    out += '\n';
  }
  WriteTextFile(path, out);
}

void WriteGroundTruthCsv(const std::vector<GroundTruthState>& gt, const std::string& path) {
  const bool has_velocity = !gt.empty() && gt.front().has_velocity;
  const bool has_biases = !gt.empty() && gt.front().has_biases;
  std::string out = "#t_ns,px,py,pz,qw,qx,qy,qz";
  if (has_velocity) out += ",vx,vy,vz";
  if (has_biases) out += ",bgx,bgy,bgz,bax,bay,baz";
  out += '\n';
  auto add3 = [&out](const Eigen::Vector3d& v) {
    for (int k = 0; k < 3; ++k) {
      out += ',';
      AppendDouble(v[k], &out);
    }
  };
  for (size_t i = 0; i < gt.size(); ++i) {
    const GroundTruthState& s = gt[i];
    RequireFinite(s.p_W.allFinite() && s.q_W.coeffs().allFinite() && s.v_W.allFinite() &&
                      s.b_g.allFinite() && s.b_a.allFinite(),
                  path, i);
    CHECK_EQ(s.has_velocity, has_velocity) << "WriteGroundTruthCsv: mixed has_velocity";
    CHECK_EQ(s.has_biases, has_biases) << "WriteGroundTruthCsv: mixed has_biases";
    AppendInt64(s.t_ns, &out);
    add3(s.p_W);
    for (double v : {s.q_W.w(), s.q_W.x(), s.q_W.y(), s.q_W.z()}) {
      out += ',';
      AppendDouble(v, &out);
    }
    if (has_velocity) add3(s.v_W);
    if (has_biases) {
      add3(s.b_g);
      add3(s.b_a);
    }
    out += '\n';
  }
  WriteTextFile(path, out);
}

void WriteJointsCsv(const JointTable& joints, const std::string& path) {
  CHECK(!joints.names.empty()) << "WriteJointsCsv: no joint names";
  const Eigen::Index n = static_cast<Eigen::Index>(joints.names.size());
  std::string out = "#t_ns";
  for (const std::string& j : joints.names) out += ",q_" + j;
  if (joints.has_velocity) {
    for (const std::string& j : joints.names) out += ",dq_" + j;
  }
  if (joints.has_torque) {
    for (const std::string& j : joints.names) out += ",tau_" + j;
  }
  out += '\n';
  auto add = [&out](const Eigen::VectorXd& v) {
    for (Eigen::Index k = 0; k < v.size(); ++k) {
      out += ',';
      AppendDouble(v[k], &out);
    }
  };
  for (size_t i = 0; i < joints.samples.size(); ++i) {
    const JointState& s = joints.samples[i];
    RequireFinite(s.q.allFinite() && s.dq.allFinite() && s.tau.allFinite(), path, i);
    CHECK_EQ(s.q.size(), n) << "WriteJointsCsv: q size";
    CHECK_EQ(s.dq.size(), joints.has_velocity ? n : s.dq.size()) << "WriteJointsCsv: dq size";
    CHECK_EQ(s.tau.size(), joints.has_torque ? n : s.tau.size()) << "WriteJointsCsv: tau size";
    AppendInt64(s.t_ns, &out);
    add(s.q);
    if (joints.has_velocity) add(s.dq);
    if (joints.has_torque) add(s.tau);
    out += '\n';
  }
  WriteTextFile(path, out);
}

void WriteContactsCsv(const ContactTable& contacts, const std::string& path) {
  CHECK(!contacts.feet.empty()) << "WriteContactsCsv: no feet";
  std::string out = "#t_ns";
  for (const std::string& f : contacts.feet) out += "," + f;
  out += '\n';
  for (size_t i = 0; i < contacts.samples.size(); ++i) {
    const ContactState& s = contacts.samples[i];
    RequireFinite(s.values.allFinite(), path, i);
    CHECK_EQ(s.values.size(), static_cast<Eigen::Index>(contacts.feet.size()));
    AppendInt64(s.t_ns, &out);
    for (Eigen::Index k = 0; k < s.values.size(); ++k) {
      out += ',';
      AppendDouble(s.values[k], &out);
    }
    out += '\n';
  }
  WriteTextFile(path, out);
}

void WriteFeaturesCsv(const std::vector<FeatureObservation>& features, const std::string& path) {
  std::string out = "#t_ns,camera_id,track_id,u,v\n";
  for (size_t i = 0; i < features.size(); ++i) {
    const FeatureObservation& f = features[i];
    RequireFinite(f.uv.allFinite(), path, i);
    AppendInt64(f.t_ns, &out);
    out += ',';
    AppendInt64(f.camera_id, &out);
    out += ',';
    AppendInt64(f.track_id, &out);
    out += ',';
    AppendDouble(f.uv.x(), &out);
    out += ',';
    AppendDouble(f.uv.y(), &out);
    out += '\n';
  }
  WriteTextFile(path, out);
}

void WriteCameraCsv(const std::vector<CameraFrame>& frames, const std::string& path) {
  std::string out = "#t_ns,filename\n";
  for (const CameraFrame& f : frames) {
    const std::string name = fs::path(f.image_path).filename().string();
    CheckTextCell(name, path, "filename");
    AppendInt64(f.t_ns, &out);
    out += "," + name + "\n";
  }
  WriteTextFile(path, out);
}

void WriteTerrainCsv(const std::vector<TerrainInterval>& terrain, const std::string& path) {
  std::string out = "#t_start_ns,t_end_ns,terrain\n";
  for (const TerrainInterval& t : terrain) {
    CheckTextCell(t.terrain, path, "terrain");
    AppendInt64(t.t_start_ns, &out);
    out += ',';
    AppendInt64(t.t_end_ns, &out);
    out += "," + t.terrain + "\n";
  }
  WriteTextFile(path, out);
}

void WriteEventsCsv(const std::vector<FootEvent>& events, const std::string& path) {
  std::string out = "#t_start_ns,t_end_ns,foot,type,magnitude\n";
  for (size_t i = 0; i < events.size(); ++i) {
    const FootEvent& e = events[i];
    RequireFinite(std::isfinite(e.magnitude), path, i);
    CheckTextCell(e.foot, path, "foot");
    CheckTextCell(e.type, path, "type");
    AppendInt64(e.t_start_ns, &out);
    out += ',';
    AppendInt64(e.t_end_ns, &out);
    out += "," + e.foot + "," + e.type + ",";
    AppendDouble(e.magnitude, &out);
    out += '\n';
  }
  WriteTextFile(path, out);
}

void WriteSequenceYaml(const SequenceInfo& info, const std::string& path) {
  std::string y = "# vikd sequence (docs/formats.md), written by vikd::WriteSequenceYaml\n";
  y += "name: " + YamlQuoted(info.name) + "\n";
  y += "description: " + YamlQuoted(info.description) + "\n";
  y += "duration_s: " + FormatDouble(info.duration_s) + "\n";
  y += "tags: " + YamlFlowList(info.tags) + "\n";
  y += "calibration: " + YamlQuoted(info.calibration) + "\n";
  WriteTextFile(path, y);
}

// ---------------------------------------------------------------------------------------------
// Whole sequences

namespace {

// Checks the joint columns against the URDF: every joint known, every leg joint logged.
void CheckJointsAgainstUrdf(const JointTable& joints, const Calibration& calib,
                            const std::string& path, const std::string& calibration_path) {
  if (!calib.has_robot) {
    throw InputError(
        path, 0, "",
        "joints need a robot section (robot.urdf, base_frame, feet) in " + calibration_path);
  }
  const RobotModel robot =
      RobotModel::FromUrdfFile(calib.robot.urdf, calib.robot.base_frame, calib.robot.feet);
  for (const std::string& joint : joints.names) {
    if (!robot.HasJoint(joint)) {
      throw InputError(path, 1, "q_" + joint,
                       "expected a joint of the URDF " + calib.robot.urdf + ", got '" + joint +
                           "' (unknown joint)");
    }
  }
  // Every movable joint on a chain base -> configured foot must be logged (q_ and, when
  // present, dq_/tau_ columns come as complete groups). Checked here to name line 1.
  for (const std::string& joint : robot.AllLegJointNames()) {
    if (joints.IndexOf(joint) < 0) {
      throw InputError(path, 1, "q_" + joint,
                       "missing column: joint '" + joint +
                           "' lies on a chain from the base to a configured foot");
    }
  }
  robot.MapJoints(joints.names, path);  // the authoritative mapping; throws too
}

// Checks that the contact columns are exactly the configured feet.
void CheckContactFeet(const ContactTable& contacts, const Calibration& calib,
                      const std::string& path, const std::string& calibration_path) {
  if (!calib.has_robot) {
    throw InputError(path, 0, "", "contacts need a robot section with feet in " + calibration_path);
  }
  const std::set<std::string> feet(calib.robot.feet.begin(), calib.robot.feet.end());
  for (const std::string& foot : contacts.feet) {
    if (!feet.count(foot)) {
      std::string list;
      for (const std::string& f : calib.robot.feet) list += (list.empty() ? "" : ", ") + f;
      throw InputError(path, 1, foot,
                       "expected a configured foot (robot.feet: " + list + "), got '" + foot +
                           "' (unknown foot)");
    }
  }
  for (const std::string& foot : calib.robot.feet) {
    if (std::find(contacts.feet.begin(), contacts.feet.end(), foot) == contacts.feet.end()) {
      throw InputError(path, 1, foot,
                       "missing column: every configured foot needs a contact column");
    }
  }
}

// Checks that every contact value is a probability (contacts.type probability).
void CheckContactProbabilities(const ContactTable& contacts, const std::string& path) {
  for (size_t i = 0; i < contacts.samples.size(); ++i) {
    const Eigen::VectorXd& v = contacts.samples[i].values;
    for (Eigen::Index k = 0; k < v.size(); ++k) {
      if (!(v[k] >= 0.0 && v[k] <= 1.0)) {
        throw InputError(path, LineOfRow(i), contacts.feet[k],
                         "expected a contact probability in [0, 1] (contacts.type is "
                         "probability in the calibration), got " +
                             FormatDouble(v[k]));
      }
    }
  }
}

// Checks that every feature names a configured camera and lies inside its image.
void CheckFeatures(const std::vector<FeatureObservation>& features,
                   const std::vector<CameraCalibration>& calibrated, const std::string& path) {
  std::map<int, const CameraCalibration*> cameras;
  for (const CameraCalibration& c : calibrated) cameras[c.id] = &c;
  for (size_t i = 0; i < features.size(); ++i) {
    const FeatureObservation& f = features[i];
    const auto it = cameras.find(f.camera_id);
    if (it == cameras.end()) {
      throw InputError(path, LineOfRow(i), "camera_id",
                       "expected the id of a configured camera, got " +
                           std::to_string(f.camera_id) + " (unknown camera)");
    }
    const CameraCalibration& c = *it->second;
    if (f.uv.x() < -1.0 || f.uv.x() > c.width || f.uv.y() < -1.0 || f.uv.y() > c.height) {
      throw InputError(path, LineOfRow(i), "u",
                       "expected a pixel inside the " + std::to_string(c.width) + "x" +
                           std::to_string(c.height) + " image of camera " + std::to_string(c.id) +
                           " (1 px margin), got (" + FormatDouble(f.uv.x()) + ", " +
                           FormatDouble(f.uv.y()) + ")");
    }
  }
}

// The cam<k>/data.csv image lists of the calibrated cameras that have one, sorted by time.
std::vector<CameraFrame> ReadImages(const std::string& dir,
                                    const std::vector<CameraCalibration>& cameras) {
  std::vector<CameraFrame> images;
  for (const CameraCalibration& c : cameras) {
    const std::string path = JoinedPath(dir, "cam" + std::to_string(c.id) + "/data.csv");
    std::error_code ec;
    if (!fs::exists(path, ec)) continue;
    std::vector<CameraFrame> frames = ReadCameraCsv(path, c.id);
    images.insert(images.end(), frames.begin(), frames.end());
  }
  std::stable_sort(images.begin(), images.end(), [](const CameraFrame& a, const CameraFrame& b) {
    return a.t_ns != b.t_ns ? a.t_ns < b.t_ns : a.camera_id < b.camera_id;
  });
  return images;
}

// Checks that every foot event names a configured foot.
void CheckEventFeet(const std::vector<FootEvent>& events, const Calibration& calib,
                    const std::string& path) {
  const std::set<std::string> feet(calib.robot.feet.begin(), calib.robot.feet.end());
  for (size_t i = 0; i < events.size(); ++i) {
    if (events[i].foot != kAllFeet && !feet.count(events[i].foot)) {
      throw InputError(
          path, LineOfRow(i), "foot",
          "expected a configured foot (robot.feet), got '" + events[i].foot + "' (unknown foot)");
    }
  }
}

}  // namespace

Sequence ReadSequence(const std::string& dir, const ReadOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("ReadOptions", 0, "", why);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw InputError(dir, 0, "", "sequence directory does not exist (missing)");
  }
  Sequence seq;
  seq.dir = fs::absolute(dir).lexically_normal().string();
  const auto file = [&dir](const std::string& name) { return JoinedPath(dir, name); };
  const auto exists = [&file](const std::string& name) {
    std::error_code ec;
    return fs::exists(file(name), ec);
  };

  seq.info = ReadSequenceYaml(file("sequence.yaml"));
  const std::string calibration_path = fs::path(seq.info.calibration).is_absolute()
                                           ? seq.info.calibration
                                           : file(seq.info.calibration);
  seq.calibration = LoadCalibration(calibration_path);
  const Calibration& calib = seq.calibration;

  const std::string imu_path = file("imu.csv");
  io_internal::ImuRead imu =
      io_internal::ReadImu(imu_path, io_internal::VikdImuSchema(), options.ranges);
  io_internal::CheckImuStream(imu, options.max_imu_gap_s, imu_path, "t_ns");
  seq.imu = std::move(imu.samples);
  seq.dropped_imu_samples = imu.dropped;

  if (exists("joints.csv")) {
    const std::string path = file("joints.csv");
    seq.joints = ReadJointsCsv(path, options.ranges);
    if (options.check_urdf_names) CheckJointsAgainstUrdf(seq.joints, calib, path, calibration_path);
  }

  if (exists("contacts.csv")) {
    const std::string path = file("contacts.csv");
    seq.contacts = ReadContactsCsv(path, options.ranges);
    if (options.check_urdf_names) CheckContactFeet(seq.contacts, calib, path, calibration_path);
    if (calib.contacts.type == ContactCalibration::Type::kProbability) {
      CheckContactProbabilities(seq.contacts, path);
    }
  }

  if (exists("features.csv")) {
    const std::string path = file("features.csv");
    seq.features = ReadFeaturesCsv(path);
    CheckFeatures(seq.features, calib.cameras, path);
  }

  if (options.load_images) seq.images = ReadImages(dir, calib.cameras);

  if (exists("groundtruth.csv")) {
    seq.groundtruth = ReadGroundTruthCsv(file("groundtruth.csv"), options.ranges);
  }
  if (exists("terrain.csv")) seq.terrain = ReadTerrainCsv(file("terrain.csv"));
  if (exists("events.csv")) {
    const std::string path = file("events.csv");
    seq.events = ReadEventsCsv(path);
    if (options.check_urdf_names && calib.has_robot) CheckEventFeet(seq.events, calib, path);
  }
  return seq;
}

void WriteSequence(const Sequence& sequence, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw InputError(dir, 0, "", "cannot create the sequence directory: " + ec.message());
  }
  SequenceInfo info = sequence.info;
  if (info.calibration.empty() || fs::path(info.calibration).is_absolute()) {
    info.calibration = "calibration.yaml";
  }
  const auto file = [&dir](const std::string& name) { return JoinedPath(dir, name); };
  WriteSequenceYaml(info, file("sequence.yaml"));
  fs::create_directories(fs::path(file(info.calibration)).parent_path(), ec);
  WriteCalibration(sequence.calibration, file(info.calibration));
  WriteImuCsv(sequence.imu, file("imu.csv"));
  if (sequence.HasJoints()) WriteJointsCsv(sequence.joints, file("joints.csv"));
  if (sequence.HasContacts()) WriteContactsCsv(sequence.contacts, file("contacts.csv"));
  if (sequence.HasFeatures()) WriteFeaturesCsv(sequence.features, file("features.csv"));
  if (sequence.HasGroundTruth()) WriteGroundTruthCsv(sequence.groundtruth, file("groundtruth.csv"));
  if (!sequence.terrain.empty()) WriteTerrainCsv(sequence.terrain, file("terrain.csv"));
  if (!sequence.events.empty()) WriteEventsCsv(sequence.events, file("events.csv"));

  // Images: cam<k>/data.csv plus a copy of each image in cam<k>/data/.
  std::map<int, std::vector<CameraFrame>> by_camera;
  for (const CameraFrame& f : sequence.images) by_camera[f.camera_id].push_back(f);
  for (const auto& [id, frames] : by_camera) {
    const fs::path cam_dir = fs::path(dir) / ("cam" + std::to_string(id));
    const fs::path data_dir = cam_dir / "data";
    fs::create_directories(data_dir, ec);
    if (ec) throw InputError(data_dir.string(), 0, "", "cannot create folder: " + ec.message());
    std::set<std::string> names;
    for (const CameraFrame& f : frames) {
      const fs::path source(f.image_path);
      const std::string name = source.filename().string();
      if (!names.insert(name).second) {
        throw InputError(
            f.image_path, 0, "",
            "two images of camera " + std::to_string(id) + " share the file name " + name);
      }
      if (!fs::is_regular_file(source)) {
        throw InputError(f.image_path, 0, "", "image file does not exist (missing file)");
      }
      const fs::path target = data_dir / name;
      if (fs::exists(target) && fs::equivalent(source, target)) continue;
      fs::copy_file(source, target, fs::copy_options::overwrite_existing, ec);
      if (ec) throw InputError(target.string(), 0, "", "cannot copy image: " + ec.message());
    }
    WriteCameraCsv(frames, (cam_dir / "data.csv").string());
  }
}

}  // namespace vikd
