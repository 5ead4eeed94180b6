#include "vikd/evaluation/trajectory.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

#include "vikd/core/error.h"
#include "vikd/core/so3.h"

namespace vikd::evaluation {
namespace {

constexpr Timestamp kNsPerSecond = 1000000000;

[[noreturn]] void Fail(const std::string& file, int line, const std::string& field,
                       const std::string& what) {
  throw InputError(file, line, field, what);
}

// Splits on any run of spaces and tabs.
std::vector<std::string> SplitWhitespace(const std::string& line) {
  std::vector<std::string> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i >= line.size()) break;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    tokens.push_back(line.substr(i, j - i));
    i = j;
  }
  return tokens;
}

std::string Trim(const std::string& s) {
  size_t b = 0;
  size_t e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

// Splits on commas; fields are trimmed of surrounding whitespace.
std::vector<std::string> SplitComma(const std::string& line) {
  std::vector<std::string> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    if (comma == std::string::npos) {
      fields.push_back(Trim(line.substr(start)));
      break;
    }
    fields.push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
  return fields;
}

// True for a line that holds only whitespace.
bool IsBlank(const std::string& line) {
  return std::all_of(line.begin(), line.end(),
                     [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; });
}

// True when the first non-blank character is '#'.
bool IsComment(const std::string& line) {
  for (char c : line) {
    if (c == ' ' || c == '\t') continue;
    return c == '#';
  }
  return false;
}

// Parses a whole token as a double (std::from_chars, a leading '+' allowed).
// A second sign after '+' ("+-1") is rejected; from_chars would read it as the sign. A number
// that underflows (a subnormal such as 5e-324, which FormatDouble writes) reads as that tiny
// value, one that overflows as infinity (rejected by the caller), as in the CSV reader.
bool ParseDoubleToken(const std::string& token, double* value) {
  const char* begin = token.data();
  const char* end = token.data() + token.size();
  if (begin != end && *begin == '+') {
    ++begin;
    if (begin != end && (*begin == '-' || *begin == '+')) return false;
  }
  if (begin == end) return false;
  const auto [ptr, ec] = std::from_chars(begin, end, *value);
  if (ec == std::errc::result_out_of_range && ptr == end) {
    *value = std::strtod(std::string(begin, end).c_str(), nullptr);
    return true;
  }
  return ec == std::errc() && ptr == end;
}

double ParseNumber(const std::string& token, const std::string& file, int line,
                   const std::string& field) {
  double value = 0.0;
  if (!ParseDoubleToken(token, &value)) {
    Fail(file, line, field, "expected a number, got '" + token + "'");
  }
  if (!std::isfinite(value)) {
    Fail(file, line, field, "expected a finite number, got '" + token + "'");
  }
  return value;
}

Eigen::Quaterniond CheckedQuaternion(double w, double x, double y, double z,
                                     const std::string& file, int line, const std::string& field) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (!(std::abs(norm - 1.0) <= kMaxQuaternionNormError)) {
    Fail(file, line, field,
         "expected a unit quaternion, got norm " + FormatDouble(norm) + " (tolerance " +
             FormatDouble(kMaxQuaternionNormError) + ")");
  }
  q.coeffs() /= norm;
  return q;
}

// Appends a pose read from a file. A row whose timestamp repeats the previous one is dropped
// and counted, as evo reads such files without complaint: its nearest-time association picks
// the earlier of equal stamps (numpy's argmin), so keeping the earlier row gives evo's pairs.
// Decreasing timestamps stay an error: evo does not sort either, and association needs order.
void AppendTimed(Trajectory* trajectory, const StampedPose& pose, std::vector<int>* lines, int line,
                 const std::string& field) {
  if (!trajectory->poses.empty()) {
    const StampedPose& prev = trajectory->poses.back();
    if (pose.t_ns == prev.t_ns) {
      DroppedRows& dropped = trajectory->dropped;
      if (pose.p == prev.p && pose.q.coeffs() == prev.q.coeffs()) {
        if (dropped.exact++ == 0) {
          dropped.first_exact_line = line;
          dropped.first_exact_kept_line = lines->back();
        }
      } else {
        if (dropped.conflicting++ == 0) {
          dropped.first_conflicting_line = line;
          dropped.first_conflicting_kept_line = lines->back();
        }
        dropped.max_conflict_m = std::max(dropped.max_conflict_m, (pose.p - prev.p).norm());
      }
      return;
    }
    if (pose.t_ns < prev.t_ns) {
      Fail(trajectory->name, line, field,
           "timestamp " + FormatSeconds(pose.t_ns) + " s goes backwards (previous " +
               FormatSeconds(prev.t_ns) + " s at line " + std::to_string(lines->back()) +
               "); timestamps must be increasing (sort the file by time)");
    }
  }
  trajectory->poses.push_back(pose);
  lines->push_back(line);
}

std::ifstream OpenForReading(const std::string& path) {
  std::ifstream in(path);
  if (!in) Fail(path, 0, "", "cannot open trajectory file for reading");
  return in;
}

void StripCarriageReturn(std::string* line) {
  if (!line->empty() && line->back() == '\r') line->pop_back();
}

std::ofstream OpenForWriting(const std::string& path) {
  std::ofstream out(path, std::ios::out | std::ios::trunc);
  if (!out) Fail(path, 0, "", "cannot open for writing");
  return out;
}

void FinishWriting(std::ofstream* out, const std::string& path) {
  out->flush();
  if (!out->good()) Fail(path, 0, "", "writing failed");
}

// Lower-cased column name without a trailing unit such as " [m]".
std::string ColumnName(const std::string& field) {
  std::string name = field;
  const size_t bracket = name.find('[');
  if (bracket != std::string::npos) name = name.substr(0, bracket);
  name = Trim(name);
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return name;
}

}  // namespace

Eigen::Isometry3d StampedPose::T() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = p;
  return T;
}

StampedPose StampedPose::FromIsometry(Timestamp t_ns, const Eigen::Isometry3d& T) {
  StampedPose pose;
  pose.t_ns = t_ns;
  pose.p = T.translation();
  pose.q = Eigen::Quaterniond(T.linear()).normalized();
  return pose;
}

Trajectory TrajectoryFromPoses(const std::vector<PoseSample>& poses, const std::string& name) {
  Trajectory t;
  t.name = name;
  t.poses.reserve(poses.size());
  for (const PoseSample& p : poses) {
    StampedPose s;
    s.t_ns = p.t_ns;
    s.p = p.p;
    s.q = p.q;
    t.poses.push_back(s);
  }
  return t;
}

Trajectory TrajectoryFromGroundTruth(const std::vector<GroundTruthState>& groundtruth,
                                     const std::string& name) {
  Trajectory t;
  t.name = name;
  t.poses.reserve(groundtruth.size());
  for (const GroundTruthState& g : groundtruth) {
    StampedPose s;
    s.t_ns = g.t_ns;
    s.p = g.p_W;
    s.q = g.q_W;
    t.poses.push_back(s);
  }
  return t;
}

std::vector<Eigen::Vector3d> Trajectory::Positions() const {
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(poses.size());
  for (const StampedPose& pose : poses) positions.push_back(pose.p);
  return positions;
}

void ValidateTrajectory(const Trajectory& trajectory) {
  const std::string& name = trajectory.name.empty() ? std::string("trajectory") : trajectory.name;
  for (size_t k = 0; k < trajectory.poses.size(); ++k) {
    const StampedPose& pose = trajectory.poses[k];
    const std::string at = "poses[" + std::to_string(k) + "]";
    if (!pose.p.allFinite()) Fail(name, 0, at + ".p", "expected finite position");
    if (!pose.q.coeffs().allFinite()) Fail(name, 0, at + ".q", "expected finite quaternion");
    const double norm = pose.q.norm();
    if (!(std::abs(norm - 1.0) <= kMaxQuaternionNormError)) {
      Fail(name, 0, at + ".q", "expected a unit quaternion, got norm " + FormatDouble(norm));
    }
    if (trajectory.has_timestamps && k > 0 && pose.t_ns <= trajectory.poses[k - 1].t_ns) {
      Fail(name, 0, at + ".t_ns",
           "timestamp " + FormatSeconds(pose.t_ns) + " s is not after the previous one (" +
               FormatSeconds(trajectory.poses[k - 1].t_ns) +
               " s); timestamps must be strictly increasing");
    }
  }
}

std::string DroppedRowsWarning(const Trajectory& trajectory) {
  const DroppedRows& d = trajectory.dropped;
  std::string text;
  if (d.exact > 0) {
    text += trajectory.name + ": dropped " + std::to_string(d.exact) +
            " exact duplicate row(s) (same timestamp and pose as the row before; first at line " +
            std::to_string(d.first_exact_line) + ", same as line " +
            std::to_string(d.first_exact_kept_line) + ")";
  }
  if (d.conflicting > 0) {
    if (!text.empty()) text += "\n";
    text += trajectory.name + ": dropped " + std::to_string(d.conflicting) +
            " row(s) repeating the previous timestamp with a different pose, keeping the earlier "
            "row as evo's association does (first at line " +
            std::to_string(d.first_conflicting_line) + ", kept line " +
            std::to_string(d.first_conflicting_kept_line) + "; largest position difference " +
            FormatDouble(d.max_conflict_m) + " m)";
  }
  return text;
}

std::string ToString(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return "tum";
    case TrajectoryFormat::kKitti:
      return "kitti";
    case TrajectoryFormat::kEuroc:
      return "euroc";
  }
  return "unknown";
}

bool ParseTrajectoryFormat(const std::string& name, TrajectoryFormat* format) {
  if (name == "tum") {
    *format = TrajectoryFormat::kTum;
  } else if (name == "kitti") {
    *format = TrajectoryFormat::kKitti;
  } else if (name == "euroc") {
    *format = TrajectoryFormat::kEuroc;
  } else {
    return false;
  }
  return true;
}

TrajectoryFormat FormatFromExtension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  std::string ext;
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) {
    ext = ColumnName(path.substr(dot + 1));
  }
  if (ext == "tum" || ext == "txt") return TrajectoryFormat::kTum;
  if (ext == "csv") return TrajectoryFormat::kEuroc;
  if (ext == "kitti") return TrajectoryFormat::kKitti;
  Fail(path, 0, "format",
       "cannot tell the format from the extension '" + ext +
           "' (.tum/.txt: tum, .csv: euroc, .kitti: kitti); give it explicitly "
           "(--format=tum|kitti|euroc)");
}

Trajectory ReadTrajectory(const std::string& path, TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return ReadTumTrajectory(path);
    case TrajectoryFormat::kKitti:
      return ReadKittiTrajectory(path);
    case TrajectoryFormat::kEuroc:
      return ReadEurocTrajectory(path);
  }
  Fail(path, 0, "format", "unknown trajectory format");
}

Trajectory ReadTumTrajectory(const std::string& path) {
  static const char* const kFields[8] = {"t", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
  std::ifstream in = OpenForReading(path);
  Trajectory trajectory;
  trajectory.name = path;
  std::vector<int> lines;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    StripCarriageReturn(&line);
    if (IsBlank(line) || IsComment(line)) continue;
    const std::vector<std::string> tokens = SplitWhitespace(line);
    if (tokens.size() != 8) {
      std::string what = "expected 8 whitespace-separated fields 't tx ty tz qx qy qz qw', got " +
                         std::to_string(tokens.size());
      if (tokens.size() == 12) what += " (a KITTI file? use --format=kitti)";
      if (tokens.size() == 1 && line.find(',') != std::string::npos) {
        what += " (a CSV file? use --format=euroc)";
      }
      Fail(path, line_number, "", what);
    }
    StampedPose pose;
    if (!ParseSecondsToNs(tokens[0], &pose.t_ns)) {
      Fail(path, line_number, "t",
           "expected a finite time in seconds (within ±292 years), got '" + tokens[0] + "'");
    }
    double v[8];
    for (int k = 1; k < 8; ++k) v[k] = ParseNumber(tokens[k], path, line_number, kFields[k]);
    pose.p = Eigen::Vector3d(v[1], v[2], v[3]);
    pose.q = CheckedQuaternion(v[7], v[4], v[5], v[6], path, line_number, "qx qy qz qw");
    AppendTimed(&trajectory, pose, &lines, line_number, "t");
  }
  if (trajectory.empty()) Fail(path, 0, "", "no poses in the file");
  return trajectory;
}

Trajectory ReadKittiTrajectory(const std::string& path) {
  static const char* const kFields[12] = {"r00", "r01", "r02", "tx",  "r10", "r11",
                                          "r12", "ty",  "r20", "r21", "r22", "tz"};
  std::ifstream in = OpenForReading(path);
  Trajectory trajectory;
  trajectory.name = path;
  trajectory.has_timestamps = false;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    StripCarriageReturn(&line);
    if (IsBlank(line) || IsComment(line)) continue;
    const std::vector<std::string> tokens = SplitWhitespace(line);
    if (tokens.size() != 12) {
      std::string what = "expected 12 whitespace-separated numbers (row-major 3x4 [R|t]), got " +
                         std::to_string(tokens.size());
      if (tokens.size() == 8) what += " (a TUM file? use --format=tum)";
      Fail(path, line_number, "", what);
    }
    Eigen::Matrix<double, 3, 4> M;
    for (int k = 0; k < 12; ++k)
      M(k / 4, k % 4) = ParseNumber(tokens[k], path, line_number, kFields[k]);
    const Eigen::Matrix3d R = M.leftCols<3>();
    const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(ortho <= kMaxRotationOrthonormalityError) || R.determinant() <= 0.0) {
      Fail(path, line_number, "r00..r22",
           "expected a rotation matrix, got max|RᵀR − I| = " + FormatDouble(ortho) +
               ", det = " + FormatDouble(R.determinant()));
    }
    StampedPose pose;
    pose.t_ns = static_cast<Timestamp>(trajectory.poses.size()) * kNsPerSecond;
    pose.p = M.col(3);
    pose.q = Eigen::Quaterniond(so3::Orthonormalize(R)).normalized();
    trajectory.poses.push_back(pose);
  }
  if (trajectory.empty()) Fail(path, 0, "", "no poses in the file");
  return trajectory;
}

Trajectory ReadEurocTrajectory(const std::string& path) {
  static const char* const kFields[8] = {"t_ns", "px", "py", "pz", "qw", "qx", "qy", "qz"};
  std::ifstream in = OpenForReading(path);
  Trajectory trajectory;
  trajectory.name = path;
  std::vector<int> lines;
  std::string line;
  int line_number = 0;
  size_t columns = 0;  // of the first data row
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++line_number;
    StripCarriageReturn(&line);
    if (IsBlank(line)) continue;
    if (IsComment(line)) {
      // The first '#' line with 8 or more columns before any data is the header: check the
      // column order. Other '#' lines are comments.
      if (!header_seen && trajectory.empty() && std::count(line.begin(), line.end(), ',') >= 7) {
        header_seen = true;
        std::vector<std::string> names = SplitComma(line.substr(line.find('#') + 1));
        static const char kSuffix[8] = {0, 'x', 'y', 'z', 'w', 'x', 'y', 'z'};
        bool ok = names.size() >= 8;
        for (size_t k = 1; ok && k < 8; ++k) {
          const std::string name = ColumnName(names[k]);
          ok = !name.empty() && name.back() == kSuffix[k];
        }
        if (!ok) {
          Fail(path, line_number, "header",
               "expected the columns t_ns,px,py,pz,qw,qx,qy,qz[,...] (quaternion w first), got '" +
                   line + "'");
        }
      }
      continue;
    }
    const std::vector<std::string> fields = SplitComma(line);
    if (fields.size() < 8) {
      Fail(path, line_number, "",
           "expected at least 8 comma-separated fields t_ns,px,py,pz,qw,qx,qy,qz, got " +
               std::to_string(fields.size()));
    }
    if (columns == 0) columns = fields.size();
    if (fields.size() != columns) {
      Fail(path, line_number, "",
           "expected " + std::to_string(columns) + " fields like the first data row, got " +
               std::to_string(fields.size()));
    }
    StampedPose pose;
    {
      const std::string& token = fields[0];
      const char* begin = token.data();
      const char* end = token.data() + token.size();
      const auto [ptr, ec] = std::from_chars(begin, end, pose.t_ns);
      if (token.empty() || ec != std::errc() || ptr != end) {
        Fail(path, line_number, "t_ns", "expected integer nanoseconds, got '" + token + "'");
      }
    }
    double v[8];
    for (int k = 1; k < 8; ++k) v[k] = ParseNumber(fields[k], path, line_number, kFields[k]);
    pose.p = Eigen::Vector3d(v[1], v[2], v[3]);
    pose.q = CheckedQuaternion(v[4], v[5], v[6], v[7], path, line_number, "qw qx qy qz");
    AppendTimed(&trajectory, pose, &lines, line_number, "t_ns");
  }
  if (trajectory.empty()) Fail(path, 0, "", "no poses in the file");
  return trajectory;
}

void WriteTrajectory(const Trajectory& trajectory, const std::string& path,
                     TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      WriteTumTrajectory(trajectory, path);
      return;
    case TrajectoryFormat::kKitti:
      WriteKittiTrajectory(trajectory, path);
      return;
    case TrajectoryFormat::kEuroc:
      WriteEurocTrajectory(trajectory, path);
      return;
  }
}

void WriteTumTrajectory(const Trajectory& trajectory, const std::string& path) {
  std::ofstream out = OpenForWriting(path);
  out << "#t tx ty tz qx qy qz qw\n";
  for (const StampedPose& pose : trajectory.poses) {
    const Eigen::Quaterniond q = pose.q.normalized();
    out << FormatSeconds(pose.t_ns) << ' ' << FormatDouble(pose.p.x()) << ' '
        << FormatDouble(pose.p.y()) << ' ' << FormatDouble(pose.p.z()) << ' ' << FormatDouble(q.x())
        << ' ' << FormatDouble(q.y()) << ' ' << FormatDouble(q.z()) << ' ' << FormatDouble(q.w())
        << '\n';
  }
  FinishWriting(&out, path);
}

void WriteKittiTrajectory(const Trajectory& trajectory, const std::string& path) {
  std::ofstream out = OpenForWriting(path);
  for (const StampedPose& pose : trajectory.poses) {
    const Eigen::Matrix3d R = pose.q.normalized().toRotationMatrix();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        if (r > 0 || c > 0) out << ' ';
        out << FormatDouble(c < 3 ? R(r, c) : pose.p(r));
      }
    }
    out << '\n';
  }
  FinishWriting(&out, path);
}

void WriteEurocTrajectory(const Trajectory& trajectory, const std::string& path) {
  std::ofstream out = OpenForWriting(path);
  out << "#t_ns,px,py,pz,qw,qx,qy,qz\n";
  for (const StampedPose& pose : trajectory.poses) {
    const Eigen::Quaterniond q = pose.q.normalized();
    out << pose.t_ns << ',' << FormatDouble(pose.p.x()) << ',' << FormatDouble(pose.p.y()) << ','
        << FormatDouble(pose.p.z()) << ',' << FormatDouble(q.w()) << ',' << FormatDouble(q.x())
        << ',' << FormatDouble(q.y()) << ',' << FormatDouble(q.z()) << '\n';
  }
  FinishWriting(&out, path);
}

bool ParseSecondsToNs(const std::string& text, Timestamp* t_ns) {
  const size_t n = text.size();
  size_t i = 0;
  bool negative = false;
  if (i < n && (text[i] == '+' || text[i] == '-')) {
    negative = text[i] == '-';
    ++i;
  }
  std::string digits;
  int64_t frac_digits = 0;
  bool seen_point = false;
  bool any_digit = false;
  for (; i < n; ++i) {
    const char c = text[i];
    if (c >= '0' && c <= '9') {
      digits.push_back(c);
      if (seen_point) ++frac_digits;
      any_digit = true;
    } else if (c == '.' && !seen_point) {
      seen_point = true;
    } else {
      break;
    }
  }
  if (!any_digit) return false;
  int64_t exponent = 0;
  if (i < n && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    bool exp_negative = false;
    if (i < n && (text[i] == '+' || text[i] == '-')) {
      exp_negative = text[i] == '-';
      ++i;
    }
    if (i >= n) return false;
    for (; i < n && text[i] >= '0' && text[i] <= '9'; ++i) {
      exponent = exponent * 10 + (text[i] - '0');
      if (exponent > 1000) return false;
    }
    if (exp_negative) exponent = -exponent;
  }
  if (i != n) return false;
  // Strip leading zeros; the value is digits · 10^(exponent − frac_digits) seconds.
  const size_t first_nonzero = digits.find_first_not_of('0');
  if (first_nonzero == std::string::npos) {
    *t_ns = 0;
    return true;
  }
  digits = digits.substr(first_nonzero);
  const int64_t shift = exponent - frac_digits + 9;  // ns = digits · 10^shift
  uint64_t value = 0;
  constexpr uint64_t kMax = static_cast<uint64_t>(std::numeric_limits<int64_t>::max());
  auto append_digit = [&value](int d) {
    if (value > (kMax - static_cast<uint64_t>(d)) / 10) return false;
    value = value * 10 + static_cast<uint64_t>(d);
    return true;
  };
  if (shift >= 0) {
    for (char c : digits) {
      if (!append_digit(c - '0')) return false;
    }
    for (int64_t k = 0; k < shift; ++k) {
      if (!append_digit(0)) return false;
    }
  } else {
    const int64_t drop = -shift;
    const int64_t size = static_cast<int64_t>(digits.size());
    if (drop > size) {
      value = 0;
    } else {
      for (int64_t k = 0; k < size - drop; ++k) {
        if (!append_digit(digits[static_cast<size_t>(k)] - '0')) return false;
      }
      if (digits[static_cast<size_t>(size - drop)] >= '5') {
        if (value == kMax) return false;
        ++value;
      }
    }
  }
  *t_ns = negative ? -static_cast<Timestamp>(value) : static_cast<Timestamp>(value);
  return true;
}

std::string FormatSeconds(Timestamp t_ns) {
  const bool negative = t_ns < 0;
  // Magnitude in unsigned arithmetic so that INT64_MIN is handled.
  const uint64_t magnitude =
      negative ? static_cast<uint64_t>(-(t_ns + 1)) + 1u : static_cast<uint64_t>(t_ns);
  const uint64_t seconds = magnitude / static_cast<uint64_t>(kNsPerSecond);
  const uint64_t fraction = magnitude % static_cast<uint64_t>(kNsPerSecond);
  std::string frac = std::to_string(fraction);
  frac.insert(0, 9 - frac.size(), '0');
  return (negative ? "-" : "") + std::to_string(seconds) + "." + frac;
}

std::string FormatDouble(double value) {
  char buffer[64];
  const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  if (ec != std::errc()) return "nan";
  return std::string(buffer, ptr);
}

}  // namespace vikd::evaluation
