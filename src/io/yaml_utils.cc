#include "vikd/io/yaml_utils.h"

#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <set>

#include "vikd/io/csv.h"

namespace vikd {
namespace {

std::string Shown(const std::string& s) {
  std::string shown = s.substr(0, 60);
  if (s.size() > 60) shown += "...";
  return "'" + shown + "'";
}

const std::string& ScalarOrThrow(const YAML::Node& node, const std::string& file,
                                 const std::string& field, const std::string& expected) {
  if (!node.IsDefined() || node.IsNull()) {
    throw InputError(file, YamlLine(node), field, "expected " + expected + ", got no value");
  }
  if (!node.IsScalar()) {
    throw InputError(file, YamlLine(node), field,
                     "expected " + expected + ", got a " + (node.IsMap() ? "map" : "list"));
  }
  return node.Scalar();
}

// Replaces an OpenCV FileStorage directive ("%YAML:1.0"), which yaml-cpp rejects, by a comment
// so that line numbers stay the same.
std::string WithoutOpenCvDirective(const std::string& text) {
  if (text.rfind("%YAML:", 0) == 0) return "#" + text.substr(1);
  return text;
}

YAML::Node Parse(const std::string& text, const std::string& source_name) {
  try {
    return YAML::Load(WithoutOpenCvDirective(text));
  } catch (const YAML::ParserException& e) {
    throw InputError(source_name, e.mark.line >= 0 ? e.mark.line + 1 : 0, "",
                     "malformed YAML: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw InputError(source_name, e.mark.line >= 0 ? e.mark.line + 1 : 0, "",
                     std::string("cannot parse YAML: ") + e.msg);
  }
}

}  // namespace

YAML::Node LoadYamlFile(const std::string& path) { return Parse(ReadTextFile(path), path); }

YAML::Node LoadYamlString(const std::string& text, const std::string& source_name) {
  return Parse(text, source_name);
}

int YamlLine(const YAML::Node& node) {
  if (!node.IsDefined()) return 0;
  const YAML::Mark mark = node.Mark();
  return mark.line >= 0 ? mark.line + 1 : 0;
}

void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              double* value) {
  const std::string& s = ScalarOrThrow(node, file, field, "a finite number");
  if (!ParseDouble(s, value) || !std::isfinite(*value)) {
    throw InputError(file, YamlLine(node), field, "expected a finite number, got " + Shown(s));
  }
}

void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              int64_t* value) {
  const std::string& s = ScalarOrThrow(node, file, field, "an integer");
  if (!ParseInt64(s, value)) {
    throw InputError(file, YamlLine(node), field, "expected an integer, got " + Shown(s));
  }
}

void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              int* value) {
  int64_t wide = 0;
  FromYaml(node, file, field, &wide);
  if (wide < std::numeric_limits<int>::min() || wide > std::numeric_limits<int>::max()) {
    throw InputError(file, YamlLine(node), field,
                     "expected an integer in the range of int, got " + std::to_string(wide));
  }
  *value = static_cast<int>(wide);
}

void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              bool* value) {
  const std::string& s = ScalarOrThrow(node, file, field, "true or false");
  if (s == "true" || s == "True" || s == "TRUE") {
    *value = true;
  } else if (s == "false" || s == "False" || s == "FALSE") {
    *value = false;
  } else {
    throw InputError(file, YamlLine(node), field, "expected true or false, got " + Shown(s));
  }
}

void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              std::string* value) {
  *value = ScalarOrThrow(node, file, field, "a string");
}

bool RigidTransformFromRowMajor(const std::vector<double>& m, Eigen::Isometry3d* T,
                                std::string* why, double tolerance) {
  auto fail = [why](const std::string& what) {
    if (why) *why = what;
    return false;
  };
  if (m.size() != 16) {
    return fail("expected 16 numbers (4x4, row-major), got " + std::to_string(m.size()));
  }
  for (double v : m) {
    if (!std::isfinite(v)) return fail("expected finite numbers");
  }
  if (std::abs(m[12]) > 1e-9 || std::abs(m[13]) > 1e-9 || std::abs(m[14]) > 1e-9 ||
      std::abs(m[15] - 1.0) > 1e-9) {
    return fail("expected the last row to be 0 0 0 1, got " + FormatDouble(m[12]) + " " +
                FormatDouble(m[13]) + " " + FormatDouble(m[14]) + " " + FormatDouble(m[15]));
  }
  Eigen::Matrix3d R;
  R << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10];
  const double deviation = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(deviation <= tolerance)) {
    return fail(
        "expected a rigid transform: the rotation block is not orthonormal (max |R^T R - "
        "I| = " +
        FormatDouble(deviation) + " > " + FormatDouble(tolerance) + ")");
  }
  if (R.determinant() <= 0.0) {
    return fail("expected a rigid transform: the rotation block has det < 0 (a reflection)");
  }
  if (deviation > 1e-12) {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
    R = svd.matrixU() * svd.matrixV().transpose();
  }
  T->setIdentity();
  T->linear() = R;
  T->translation() << m[3], m[7], m[11];
  return true;
}

std::vector<double> RowMajor(const Eigen::Isometry3d& T) {
  std::vector<double> m(16, 0.0);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[4 * r + c] = T.linear()(r, c);
    m[4 * r + 3] = T.translation()(r);
  }
  m[15] = 1.0;
  return m;
}

std::string YamlQuoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        out += c;
    }
  }
  return out + "\"";
}

std::string YamlFlowList(const std::vector<double>& values) {
  std::string s = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    if (i) s += ", ";
    AppendDouble(values[i], &s);
  }
  return s + "]";
}

std::string YamlFlowList(const std::vector<std::string>& values) {
  std::string s = "[";
  for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + YamlQuoted(values[i]);
  return s + "]";
}

YamlMap::YamlMap(const YAML::Node& node, std::string file, std::string path)
    : node_(node), file_(std::move(file)), path_(std::move(path)) {
  if (!node_.IsMap()) {
    const std::string got = !node_.IsDefined() || node_.IsNull() ? "nothing"
                            : node_.IsSequence()                 ? "a list"
                                                                 : "a scalar";
    throw InputError(file_, YamlLine(node_), path_, "expected a map (key: value), got " + got);
  }
}

std::string YamlMap::Field(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

bool YamlMap::Has(const std::string& key) const {
  if (queried_ != nullptr) queried_->push_back(key);
  const YAML::Node& self = node_;
  return self[key].IsDefined();
}

int YamlMap::Line(const std::string& key) const {
  if (Has(key)) {
    const YAML::Node& self = node_;
    const int line = YamlLine(self[key]);
    if (line > 0) return line;
  }
  return YamlLine(node_);
}

std::vector<std::string> YamlMap::Keys() const {
  std::vector<std::string> keys;
  for (const auto& entry : node_) {
    if (!entry.first.IsScalar()) {
      throw InputError(file_, YamlLine(entry.first), path_, "expected plain text keys");
    }
    keys.push_back(entry.first.Scalar());
  }
  return keys;
}

double YamlMap::RequiredPositive(const std::string& key) const {
  const double v = Required<double>(key);
  if (!(v > 0.0)) Fail(key, "expected a positive number, got " + FormatDouble(v));
  return v;
}

double YamlMap::OptionalPositive(const std::string& key, double default_value) const {
  const double v = Optional<double>(key, default_value);
  if (!(v > 0.0)) Fail(key, "expected a positive number, got " + FormatDouble(v));
  return v;
}

Eigen::Isometry3d YamlMap::RequiredRigidTransform(const std::string& key, double tolerance) const {
  const std::vector<double> m = RequiredFixedList<double>(key, 16);
  Eigen::Isometry3d T;
  std::string why;
  if (!RigidTransformFromRowMajor(m, &T, &why, tolerance)) Fail(key, why);
  return T;
}

YamlMap YamlMap::RequiredMap(const std::string& key) const {
  if (!Has(key)) FailMissing(key, "a map (key: value)");
  const YAML::Node& self = node_;
  return YamlMap(self[key], file_, Field(key));
}

std::optional<YamlMap> YamlMap::OptionalMap(const std::string& key) const {
  if (!Has(key)) return std::nullopt;
  const YAML::Node& self = node_;
  return YamlMap(self[key], file_, Field(key));
}

std::vector<YamlMap> YamlMap::RequiredMapList(const std::string& key) const {
  if (!Has(key)) FailMissing(key, "a list of maps");
  const YAML::Node& self = node_;
  const YAML::Node list = self[key];
  if (!list.IsSequence()) Fail(key, "expected a list of maps (- key: value ...)");
  std::vector<YamlMap> maps;
  for (size_t i = 0; i < list.size(); ++i) {
    maps.emplace_back(list[i], file_, Field(key) + "[" + std::to_string(i) + "]");
  }
  return maps;
}

void YamlMap::RejectUnknownKeys(const std::vector<std::string>& known) const {
  const std::set<std::string> allowed(known.begin(), known.end());
  for (const auto& entry : node_) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    if (!allowed.count(key)) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      throw InputError(file_, YamlLine(entry.first), Field(key),
                       "unknown field (expected one of: " + list + ")");
    }
  }
}

void YamlMap::Fail(const std::string& key, const std::string& what) const {
  throw InputError(file_, Line(key), Field(key), what);
}

void YamlMap::FailMissing(const std::string& key, const std::string& expected) const {
  throw InputError(file_, YamlLine(node_), Field(key),
                   "required field is missing (expected " + expected + ")");
}

}  // namespace vikd
