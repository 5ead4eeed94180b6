#include "vikd/io/csv.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <system_error>

#include "vikd/core/error.h"

namespace vikd {
namespace {

std::string_view Trim(std::string_view s) {
  size_t b = 0;
  size_t e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}

// Shows a cell in a message, shortened so that a broken file cannot produce huge messages.
std::string Quote(std::string_view cell) {
  if (cell.empty()) return "an empty cell";
  std::string s(cell.substr(0, 40));
  if (cell.size() > 40) s += "...";
  return "'" + s + "'";
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? "," : "") + names[i];
  return s;
}

// Removes one leading '+' (from_chars takes none). False for a cell left empty or with a second
// sign ("+-1", "++1"), which from_chars would otherwise read as a signed number.
bool StripPlus(std::string_view* cell) {
  if (!cell->empty() && cell->front() == '+') {
    cell->remove_prefix(1);
    if (!cell->empty() && (cell->front() == '-' || cell->front() == '+')) return false;
  }
  return !cell->empty();
}

}  // namespace

bool ParseDouble(std::string_view cell, double* value) {
  if (!StripPlus(&cell)) return false;
  const char* end = cell.data() + cell.size();
  const auto result = std::from_chars(cell.data(), end, *value, std::chars_format::general);
  if (result.ec == std::errc::result_out_of_range) {
    // Subnormal underflow is fine (reads as a tiny number); overflow is reported as non-finite.
    // Only when the whole cell is the number: "1e-999abc" is text, not a tiny number.
    if (result.ptr != end) return false;
    *value = std::strtod(std::string(cell).c_str(), nullptr);
    return true;
  }
  return result.ec == std::errc() && result.ptr == end;
}

bool ParseInt64(std::string_view cell, int64_t* value) {
  if (!StripPlus(&cell)) return false;
  const char* end = cell.data() + cell.size();
  const auto result = std::from_chars(cell.data(), end, *value, 10);
  return result.ec == std::errc() && result.ptr == end;
}

void AppendDouble(double value, std::string* out) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

void AppendInt64(int64_t value, std::string* out) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

std::string FormatDouble(double value) {
  std::string s;
  AppendDouble(value, &s);
  return s;
}

std::string ReadTextFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw InputError(path, 0, "", "file does not exist (missing file)");
  }
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path, 0, "", "expected a file, got a directory");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "", "cannot open file for reading");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::string text(size > 0 ? static_cast<size_t>(size) : 0, '\0');
  if (size > 0 && !in.read(text.data(), size)) {
    throw InputError(path, 0, "", "cannot read file");
  }
  return text;
}

void WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path, 0, "", "cannot open file for writing");
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) throw InputError(path, 0, "", "cannot write file");
}

CsvReader::CsvReader(const std::string& path) : CsvReader(path, ReadTextFile(path)) {}

CsvReader CsvReader::FromString(std::string text, const std::string& source_name) {
  return CsvReader(source_name, std::move(text));
}

CsvReader::CsvReader(std::string path, std::string text)
    : path_(std::move(path)), text_(std::move(text)) {
  ParseHeader();
}

void CsvReader::ParseHeader() {
  if (text_.empty()) {
    throw InputError(path_, 1, "", "empty file: expected a header line starting with '#'");
  }
  // A UTF-8 byte order mark (spreadsheet exports) is skipped.
  const size_t start_of_header = text_.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;
  size_t eol = text_.find('\n');
  if (eol == std::string::npos) eol = text_.size();
  std::string_view header =
      Trim(std::string_view(text_).substr(start_of_header, eol - start_of_header));
  pos_ = eol < text_.size() ? eol + 1 : text_.size();
  line_ = 1;
  next_line_ = 2;
  if (header.empty() || header.front() != '#') {
    throw InputError(
        path_, 1, "",
        "expected a header line starting with '#' (e.g. '#t_ns,...'), got " + Quote(header));
  }
  header.remove_prefix(1);
  std::set<std::string> seen;
  size_t start = 0;
  while (true) {
    const size_t comma = header.find(',', start);
    const std::string_view name = Trim(header.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (name.empty()) {
      throw InputError(path_, 1, "",
                       "header column " + std::to_string(columns_.size() + 1) +
                           " is empty: expected a column name");
    }
    if (!seen.insert(std::string(name)).second) {
      throw InputError(path_, 1, std::string(name), "column appears twice in the header");
    }
    columns_.emplace_back(name);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  cells_.resize(columns_.size());
}

void CsvReader::StripColumnUnits() {
  for (std::string& name : columns_) {
    const size_t bracket = name.find('[');
    if (bracket != std::string::npos) name = std::string(Trim(name.substr(0, bracket)));
  }
}

int CsvReader::ColumnIndex(std::string_view name) const {
  for (size_t i = 0; i < columns_.size(); ++i) {
    if (columns_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

bool CsvReader::Next() {
  const size_t n = text_.size();
  while (pos_ < n) {
    size_t eol = text_.find('\n', pos_);
    if (eol == std::string::npos) eol = n;
    const std::string_view raw(text_.data() + pos_, eol - pos_);
    const int this_line = next_line_;
    pos_ = eol < n ? eol + 1 : n;
    ++next_line_;
    const std::string_view row = Trim(raw);
    if (row.empty()) {
      // Only trailing empty lines are allowed: look for any non-blank character after it.
      for (size_t k = pos_; k < n; ++k) {
        const char c = text_[k];
        if (c != '\n' && c != '\r' && c != ' ' && c != '\t') {
          throw InputError(path_, this_line, "",
                           "empty line inside the data (only trailing empty lines are allowed)");
        }
      }
      pos_ = n;
      return false;
    }
    line_ = this_line;
    // Split on commas into the preallocated cell array.
    const size_t expected = columns_.size();
    size_t count = 0;
    size_t start = 0;
    while (true) {
      const size_t comma = row.find(',', start);
      if (count < expected) {
        cells_[count] = Trim(row.substr(
            start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
      }
      ++count;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (count != expected) {
      throw InputError(path_, line_, "",
                       "expected " + std::to_string(expected) + " comma-separated cells (as in " +
                           "the header '#" + JoinNames(columns_) + "'), got " +
                           std::to_string(count));
    }
    ++rows_read_;
    return true;
  }
  return false;
}

int64_t CsvReader::Int64(int column) const {
  int64_t value = 0;
  const std::string_view cell = cells_[column];
  if (!ParseInt64(cell, &value)) {
    Fail(column, "expected an integer (int64), got " + Quote(cell));
  }
  return value;
}

double CsvReader::Double(int column) const {
  double value = 0.0;
  const std::string_view cell = cells_[column];
  if (!ParseDouble(cell, &value) || !std::isfinite(value)) {
    Fail(column, "expected a finite number, got " + Quote(cell));
  }
  return value;
}

std::string CsvReader::Text(int column) const {
  const std::string_view cell = cells_[column];
  if (cell.empty()) Fail(column, "expected a non-empty text, got an empty cell");
  return std::string(cell);
}

void CsvReader::Fail(int column, const std::string& what) const {
  throw InputError(path_, line_, column >= 0 ? columns_[column] : std::string(), what);
}

void CsvReader::FailHeader(const std::string& column, const std::string& what) const {
  throw InputError(path_, 1, column, what);
}

std::vector<int> MapCsvColumns(const CsvReader& csv, const std::vector<std::string>& required,
                               const std::vector<std::vector<std::string>>& optional_groups) {
  std::vector<std::string> all = required;
  for (const auto& group : optional_groups) all.insert(all.end(), group.begin(), group.end());
  const std::string expected_header = "#" + JoinNames(all);
  const auto& columns = csv.columns();
  if (!required.empty() && columns.front() != required.front()) {
    csv.FailHeader(columns.front(), "the first column must be '" + required.front() +
                                        "' (expected header '" + expected_header + "')");
  }
  for (const std::string& column : columns) {
    bool known = false;
    for (const std::string& name : all) known = known || name == column;
    if (!known) {
      csv.FailHeader(column, "unknown column (expected header '" + expected_header +
                                 "'; optional groups all or none)");
    }
  }
  std::vector<int> indices;
  for (const std::string& name : required) {
    const int index = csv.ColumnIndex(name);
    if (index < 0) {
      csv.FailHeader(name, "missing column (expected header '" + expected_header + "')");
    }
    indices.push_back(index);
  }
  for (const auto& group : optional_groups) {
    int present = 0;
    for (const std::string& name : group) present += csv.ColumnIndex(name) >= 0 ? 1 : 0;
    if (present != 0 && present != static_cast<int>(group.size())) {
      for (const std::string& name : group) {
        if (csv.ColumnIndex(name) < 0) {
          csv.FailHeader(name, "missing column: the columns " + JoinNames(group) +
                                   " must be present together or not at all");
        }
      }
    }
    for (const std::string& name : group) indices.push_back(csv.ColumnIndex(name));
  }
  return indices;
}

void TimestampOrderCheck::Check(const CsvReader& csv, int column, int64_t t) {
  if (has_previous_) {
    if (t < previous_) {
      csv.Fail(column, "timestamps go backwards: expected a value " +
                           std::string(allow_repeats_ ? ">= " : "> ") + std::to_string(previous_) +
                           " (line " + std::to_string(previous_line_) + "), got " +
                           std::to_string(t));
    }
    if (t == previous_ && !allow_repeats_) {
      csv.Fail(column, "timestamp repeats: expected a value > " + std::to_string(previous_) +
                           " (line " + std::to_string(previous_line_) +
                           "), got the same value (duplicate)");
    }
  }
  has_previous_ = true;
  previous_ = t;
  previous_line_ = csv.line();
}

}  // namespace vikd
