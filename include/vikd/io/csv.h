// CSV in vikd's EuRoC-like convention (docs/formats.md "CSV conventions"): a first line
// `#name,name,...`, then one comma-separated row per line. Strict and fast: the whole file is
// read at once and cells are parsed with std::from_chars, never with iostreams.
//
// Accepted: CRLF or LF line endings, spaces/tabs around cells, empty lines at the end.
// Rejected with InputError (file as given, 1-based line, column name, what was expected):
// a missing or unreadable file, a first line without `#`, empty or duplicate column names, an
// empty line followed by more data, a row with a different number of cells than the header,
// and (through the typed accessors) non-numeric, non-integer or non-finite cells.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "vikd/core/types.h"

namespace vikd {

/// Parses a whole cell as a double (decimal or exponent notation, optional leading '+';
/// "nan"/"inf" parse but are not finite). Returns false unless the whole cell is consumed.
bool ParseDouble(std::string_view cell, double* value);
/// Parses a whole cell as a decimal int64 (optional sign). False on overflow or trailing text.
bool ParseInt64(std::string_view cell, int64_t* value);
/// Shortest text that reads back to exactly `value` (std::to_chars round-trip form).
std::string FormatDouble(double value);
void AppendDouble(double value, std::string* out);
void AppendInt64(int64_t value, std::string* out);

class CsvReader {
 public:
  /// Reads and checks the header of `path`. Throws InputError for a missing file, an empty file
  /// or a bad header. Messages name `path` exactly as given.
  explicit CsvReader(const std::string& path);
  /// Same on text in memory; `source_name` plays the role of the path in messages.
  static CsvReader FromString(std::string text, const std::string& source_name);
  // Cells are views into the text held by the reader: not copyable or movable.
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  const std::string& path() const { return path_; }
  /// Header column names without the '#', trimmed.
  const std::vector<std::string>& columns() const { return columns_; }
  int NumColumns() const { return static_cast<int>(columns_.size()); }
  /// Removes unit suffixes in brackets from the column names, EuRoC style:
  /// "w_RS_S_x [rad s^-1]" becomes "w_RS_S_x".
  void StripColumnUnits();
  /// Index of a column, -1 when absent.
  int ColumnIndex(std::string_view name) const;

  /// Advances to the next data row. Returns false at the end of the data (trailing empty lines
  /// are skipped). Throws InputError for a wrong cell count or an empty line inside the data.
  bool Next();
  /// 1-based line of the current row (the header is line 1).
  int line() const { return line_; }
  /// Number of data rows returned by Next() so far.
  int64_t rows_read() const { return rows_read_; }

  /// The trimmed text of a cell of the current row.
  std::string_view Cell(int column) const { return cells_[column]; }
  /// Integer nanosecond timestamp (or any int64). Throws InputError.
  int64_t Int64(int column) const;
  /// A finite double. Throws InputError naming the column ("expected a finite number").
  double Double(int column) const;
  /// A non-empty text cell. Throws InputError when empty.
  std::string Text(int column) const;

  /// Throws InputError(path, line(), column name, what) for the current row.
  [[noreturn]] void Fail(int column, const std::string& what) const;
  /// Throws InputError(path, 1, column name, what) for the header.
  [[noreturn]] void FailHeader(const std::string& column, const std::string& what) const;

 private:
  CsvReader(std::string path, std::string text);
  void ParseHeader();

  std::string path_;
  std::string text_;
  size_t pos_ = 0;  // start of the next unread line in text_
  int line_ = 0;
  int next_line_ = 1;
  int64_t rows_read_ = 0;
  std::vector<std::string> columns_;
  std::vector<std::string_view> cells_;
};

/// Maps header columns to a fixed schema: `required` must all be present, every column of an
/// optional group must be present together or not at all, and no other column may appear.
/// The first column must be `required[0]` (the timestamp). Returns the column index of each
/// name in `required` followed by each optional group (-1 for an absent group). Throws
/// InputError naming the header line and the offending column.
std::vector<int> MapCsvColumns(const CsvReader& csv, const std::vector<std::string>& required,
                               const std::vector<std::vector<std::string>>& optional_groups = {});

/// Checks that the timestamps of one file are strictly increasing (or non-decreasing when
/// `allow_repeats`). Throws InputError naming the line, the column and both timestamps.
class TimestampOrderCheck {
 public:
  explicit TimestampOrderCheck(bool allow_repeats = false) : allow_repeats_(allow_repeats) {}
  void Check(const CsvReader& csv, int column, int64_t t);

 private:
  bool allow_repeats_;
  bool has_previous_ = false;
  int64_t previous_ = 0;
  int previous_line_ = 0;
};

/// Writes `text` to `path` (replacing it). Throws InputError(path, 0, "", ...) on failure.
void WriteTextFile(const std::string& path, const std::string& text);
/// Reads a whole file. Throws InputError(path, 0, "", "file does not exist ...") when missing.
std::string ReadTextFile(const std::string& path);

}  // namespace vikd
