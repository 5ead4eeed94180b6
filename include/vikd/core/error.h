// Error reporting for bad input (docs/conventions.md "Errors and bad input").
//
// Programmer errors are CHECKs. Bad input and configuration throw InputError, whose message
// names the file, the line (0 when not line-based), the field and what was expected:
//   "imu.csv:17: field 'ax': expected a finite number, got 'nan'"
#pragma once

#include <stdexcept>
#include <string>

namespace vikd {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, std::string field, const std::string& what)
      : std::runtime_error(Format(file, line, field, what)),
        file_(std::move(file)),
        line_(line),
        field_(std::move(field)) {}

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& field() const { return field_; }

  static std::string Format(const std::string& file, int line, const std::string& field,
                            const std::string& what) {
    std::string s = file;
    if (line > 0) s += ":" + std::to_string(line);
    s += ": ";
    if (!field.empty()) s += "field '" + field + "': ";
    return s + what;
  }

 private:
  std::string file_;
  int line_;
  std::string field_;
};

}  // namespace vikd
