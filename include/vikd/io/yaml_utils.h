// Typed, validated access to YAML (yaml-cpp) for configuration files.
//
// Every failure throws InputError(file, line, field, what was expected), e.g.
//   calibration.yaml:7: field 'imu.rate_hz': expected a finite number, got 'fast'
// Field names are dotted paths from the document root ("cameras[1].intrinsics[2]"); lines are
// 1-based (the line of the offending value, or of the enclosing map when a key is missing).
//
// Supported value types: double (finite only), int, int64_t, bool, std::string, and
// std::vector of those (a YAML sequence).
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vikd/core/error.h"

namespace vikd {

/// Parses a YAML file. Throws InputError for a missing file and for malformed YAML (the
/// yaml-cpp ParserException's line and message). An OpenCV-style first line "%YAML:1.0" (as in
/// EuRoC sensor.yaml files) is ignored.
YAML::Node LoadYamlFile(const std::string& path);
/// Same on text in memory; `source_name` plays the role of the path in messages.
YAML::Node LoadYamlString(const std::string& text, const std::string& source_name);
/// 1-based line of a node in its document; 0 when unknown (e.g. a node built in code).
int YamlLine(const YAML::Node& node);

// Conversions of one node, one overload per supported type. `field` names the value in
// messages. Scalars are parsed strictly: "1.5x", "nan", ".inf" are rejected for numbers.
void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              double* value);
void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              int* value);
void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              int64_t* value);
void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              bool* value);
void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              std::string* value);
template <typename T>
void FromYaml(const YAML::Node& node, const std::string& file, const std::string& field,
              std::vector<T>* value) {
  if (!node.IsSequence()) {
    throw InputError(file, YamlLine(node), field, "expected a list [a, b, ...]");
  }
  value->clear();
  value->reserve(node.size());
  for (size_t i = 0; i < node.size(); ++i) {
    T element{};
    FromYaml(node[i], file, field + "[" + std::to_string(i) + "]", &element);
    value->push_back(std::move(element));
  }
}

/// Builds a rigid transform from 16 row-major numbers. The last row must be 0 0 0 1 (to 1e-9),
/// the rotation block orthonormal (max |RᵀR − I| <= `tolerance`) with det R > 0. A rotation
/// that deviates by more than 1e-12 is re-orthonormalized (nearest rotation, SVD); below that the
/// numbers are kept bit for bit, so that writing and reading back is exact. Returns false and
/// says why otherwise.
bool RigidTransformFromRowMajor(const std::vector<double>& m, Eigen::Isometry3d* T,
                                std::string* why, double tolerance = 1e-6);
/// The 16 row-major numbers of a transform (last row 0 0 0 1).
std::vector<double> RowMajor(const Eigen::Isometry3d& T);

// Writing YAML by hand (plain, predictable output; doubles in shortest round-trip form).
/// A double-quoted YAML scalar with escapes (\", \\, \n, \t, \r).
std::string YamlQuoted(const std::string& text);
/// A flow list "[a, b, c]" of round-trip doubles.
std::string YamlFlowList(const std::vector<double>& values);
/// A flow list "["a", "b"]" of quoted strings.
std::string YamlFlowList(const std::vector<std::string>& values);

/// One YAML map with the file it came from and its dotted path, for typed field access.
class YamlMap {
 public:
  /// Throws InputError unless `node` is a map. `path` prefixes field names ("imu" gives
  /// "imu.rate_hz"); empty for the document root.
  YamlMap(const YAML::Node& node, std::string file, std::string path = "");

  const YAML::Node& node() const { return node_; }
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  /// Dotted name of a key of this map, as used in messages.
  std::string Field(const std::string& key) const;
  /// Line of a key's value, or of this map when the key is absent.
  int Line(const std::string& key) const;
  /// Whether the key is present (with any value, including null).
  bool Has(const std::string& key) const;
  /// Every key asked for through Has (and so through Required, Optional and the other typed
  /// readers) is appended to `sink` from now on; nullptr stops. Lets a reader derive its schema
  /// from the code that reads it: run it on an empty map and collect what it asked for.
  void RecordQueriedKeys(std::vector<std::string>* sink) const { queried_ = sink; }
  /// Keys of the map in document order (non-scalar keys are rejected).
  std::vector<std::string> Keys() const;

  template <typename T>
  T Required(const std::string& key) const {
    if (!Has(key)) FailMissing(key, ExpectedName(static_cast<T*>(nullptr)));
    T value{};
    FromYaml(node_[key], file_, Field(key), &value);
    return value;
  }

  template <typename T>
  T Optional(const std::string& key, const T& default_value) const {
    if (!Has(key)) return default_value;
    T value{};
    FromYaml(node_[key], file_, Field(key), &value);
    return value;
  }

  /// A finite number > 0 (noise densities, rates, thresholds).
  double RequiredPositive(const std::string& key) const;
  double OptionalPositive(const std::string& key, double default_value) const;

  /// A list of exactly `size` elements.
  template <typename T>
  std::vector<T> RequiredFixedList(const std::string& key, size_t size) const {
    if (!Has(key)) {
      FailMissing(
          key, "a list of " + std::to_string(size) + " " + ElementName(static_cast<T*>(nullptr)));
    }
    return FixedList<T>(key, size);
  }
  template <typename T>
  std::vector<T> OptionalFixedList(const std::string& key, size_t size,
                                   const std::vector<T>& default_value) const {
    if (!Has(key)) return default_value;
    return FixedList<T>(key, size);
  }

  /// A rigid transform given as 16 row-major numbers (see RigidTransformFromRowMajor).
  Eigen::Isometry3d RequiredRigidTransform(const std::string& key, double tolerance = 1e-6) const;

  /// A sub-map; throws when absent or not a map.
  YamlMap RequiredMap(const std::string& key) const;
  /// A sub-map when present; throws when present but not a map.
  std::optional<YamlMap> OptionalMap(const std::string& key) const;
  /// A list of maps (e.g. `cameras`); throws when absent, not a list, or an element is not a
  /// map. Elements are named "key[i]".
  std::vector<YamlMap> RequiredMapList(const std::string& key) const;

  /// Rejects keys that are not in `known` (catches misspelled optional fields, which would
  /// otherwise silently fall back to their defaults).
  void RejectUnknownKeys(const std::vector<std::string>& known) const;

  /// Throws InputError(file, Line(key), Field(key), what).
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const;
  /// Throws "required field is missing (expected <expected>)".
  [[noreturn]] void FailMissing(const std::string& key, const std::string& expected) const;

 private:
  template <typename T>
  std::vector<T> FixedList(const std::string& key, size_t size) const {
    std::vector<T> value;
    FromYaml(node_[key], file_, Field(key), &value);
    if (value.size() != size) {
      Fail(key, "expected a list of " + std::to_string(size) + " " +
                    ElementName(static_cast<T*>(nullptr)) + ", got " +
                    std::to_string(value.size()) + " elements");
    }
    return value;
  }

  static std::string ExpectedName(double*) { return "a finite number"; }
  static std::string ExpectedName(int*) { return "an integer"; }
  static std::string ExpectedName(int64_t*) { return "an integer"; }
  static std::string ExpectedName(bool*) { return "true or false"; }
  static std::string ExpectedName(std::string*) { return "a string"; }
  template <typename T>
  static std::string ExpectedName(std::vector<T>*) {
    return "a list of " + ElementName(static_cast<T*>(nullptr));
  }
  static std::string ElementName(double*) { return "numbers"; }
  static std::string ElementName(int*) { return "integers"; }
  static std::string ElementName(int64_t*) { return "integers"; }
  static std::string ElementName(bool*) { return "booleans"; }
  static std::string ElementName(std::string*) { return "strings"; }

  YAML::Node node_;
  std::string file_;
  std::string path_;
  mutable std::vector<std::string>* queried_ = nullptr;
};

}  // namespace vikd
