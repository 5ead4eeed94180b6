// Helpers shared by the evaluation tests: files, synthetic trajectories, a strict JSON parser.
#pragma once

#include <sys/wait.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "vikd/evaluation/trajectory.h"

namespace vikd::evaluation::testing {

inline void WriteTextFile(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::out | std::ios::trunc | std::ios::binary);
  out << content;
}

inline std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Runs a shell command; returns its exit status (-1 if it did not exit normally).
inline int RunCommand(const std::string& command) {
  const int status = std::system(command.c_str());
  if (status == -1 || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

inline Eigen::Quaterniond Rz(double yaw) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
}

/// A legged-robot-like 3D path: a slow spiral with vertical bobbing, heading along the motion,
/// some roll and pitch. Non-collinear and non-planar, so every alignment is well determined.
inline Trajectory MakeSpiral(size_t n, Timestamp dt_ns, Timestamp t0_ns = 1600000000000000000) {
  Trajectory trajectory;
  trajectory.name = "spiral";
  for (size_t k = 0; k < n; ++k) {
    const double s = 0.01 * static_cast<double>(k);
    StampedPose pose;
    pose.t_ns = t0_ns + static_cast<Timestamp>(k) * dt_ns;
    pose.p = Eigen::Vector3d((3.0 + s) * std::cos(s), (3.0 + s) * std::sin(s),
                             0.5 + 0.3 * std::sin(5.0 * s) + 0.05 * s);
    pose.q =
        Rz(s + 1.5707963267948966) *
        Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * std::sin(3.0 * s), Eigen::Vector3d::UnitY())) *
        Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * std::cos(2.0 * s), Eigen::Vector3d::UnitX()));
    trajectory.poses.push_back(pose);
  }
  return trajectory;
}

/// A strict JSON value and parser (RFC 8259 syntax; no extensions), for checking our output.
struct JsonValue {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };
  Type type = Type::kNull;
  bool boolean = false;
  double number = 0.0;
  std::string string;
  std::vector<JsonValue> array;
  std::map<std::string, JsonValue> object;

  const JsonValue& operator[](const std::string& key) const {
    static const JsonValue kNull;
    const auto it = object.find(key);
    return it == object.end() ? kNull : it->second;
  }
  bool Has(const std::string& key) const { return object.count(key) > 0; }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string& text) : s_(text) {}

  bool Parse(JsonValue* value, std::string* error) {
    if (!ParseValue(value)) {
      *error = error_ + " at offset " + std::to_string(i_);
      return false;
    }
    SkipSpace();
    if (i_ != s_.size()) {
      *error = "trailing characters at offset " + std::to_string(i_);
      return false;
    }
    return true;
  }

 private:
  void SkipSpace() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\t' || s_[i_] == '\r'))
      ++i_;
  }
  bool Fail(const std::string& what) {
    error_ = what;
    return false;
  }
  bool Literal(const char* word) {
    const std::string w(word);
    if (s_.compare(i_, w.size(), w) != 0) return false;
    i_ += w.size();
    return true;
  }
  bool ParseString(std::string* out) {
    if (i_ >= s_.size() || s_[i_] != '"') return Fail("expected string");
    ++i_;
    while (i_ < s_.size() && s_[i_] != '"') {
      const char c = s_[i_];
      if (static_cast<unsigned char>(c) < 0x20) return Fail("control character in string");
      if (c == '\\') {
        ++i_;
        if (i_ >= s_.size()) return Fail("bad escape");
        const char e = s_[i_];
        if (e == 'u') {
          if (i_ + 4 >= s_.size()) return Fail("bad \\u escape");
          for (int k = 1; k <= 4; ++k) {
            if (!std::isxdigit(static_cast<unsigned char>(s_[i_ + k]))) return Fail("bad \\u");
          }
          out->push_back('?');
          i_ += 4;
        } else if (std::string("\"\\/bfnrt").find(e) != std::string::npos) {
          out->push_back(e);
        } else {
          return Fail("bad escape");
        }
        ++i_;
      } else {
        out->push_back(c);
        ++i_;
      }
    }
    if (i_ >= s_.size()) return Fail("unterminated string");
    ++i_;
    return true;
  }
  bool ParseNumber(double* out) {
    const size_t start = i_;
    if (i_ < s_.size() && s_[i_] == '-') ++i_;
    if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_])))
      return Fail("bad number");
    if (s_[i_] == '0') {
      ++i_;
    } else {
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_])))
        return Fail("bad fraction");
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      ++i_;
      if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) ++i_;
      if (i_ >= s_.size() || !std::isdigit(static_cast<unsigned char>(s_[i_])))
        return Fail("bad exponent");
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
    }
    *out = std::strtod(s_.substr(start, i_ - start).c_str(), nullptr);
    return true;
  }
  bool ParseValue(JsonValue* v) {
    SkipSpace();
    if (i_ >= s_.size()) return Fail("unexpected end");
    const char c = s_[i_];
    if (c == '{') {
      v->type = JsonValue::Type::kObject;
      ++i_;
      SkipSpace();
      if (i_ < s_.size() && s_[i_] == '}') {
        ++i_;
        return true;
      }
      while (true) {
        SkipSpace();
        std::string key;
        if (!ParseString(&key)) return false;
        if (v->object.count(key)) return Fail("duplicate key " + key);
        SkipSpace();
        if (i_ >= s_.size() || s_[i_] != ':') return Fail("expected ':'");
        ++i_;
        if (!ParseValue(&v->object[key])) return false;
        SkipSpace();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < s_.size() && s_[i_] == '}') {
          ++i_;
          return true;
        }
        return Fail("expected ',' or '}'");
      }
    }
    if (c == '[') {
      v->type = JsonValue::Type::kArray;
      ++i_;
      SkipSpace();
      if (i_ < s_.size() && s_[i_] == ']') {
        ++i_;
        return true;
      }
      while (true) {
        v->array.emplace_back();
        if (!ParseValue(&v->array.back())) return false;
        SkipSpace();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < s_.size() && s_[i_] == ']') {
          ++i_;
          return true;
        }
        return Fail("expected ',' or ']'");
      }
    }
    if (c == '"') {
      v->type = JsonValue::Type::kString;
      return ParseString(&v->string);
    }
    if (Literal("true")) {
      v->type = JsonValue::Type::kBool;
      v->boolean = true;
      return true;
    }
    if (Literal("false")) {
      v->type = JsonValue::Type::kBool;
      return true;
    }
    if (Literal("null")) {
      v->type = JsonValue::Type::kNull;
      return true;
    }
    v->type = JsonValue::Type::kNumber;
    return ParseNumber(&v->number);
  }

  const std::string& s_;
  size_t i_ = 0;
  std::string error_;
};

}  // namespace vikd::evaluation::testing
