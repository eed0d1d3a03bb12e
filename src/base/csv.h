// Minimal, strict CSV reading and atomic file writing for rtwin's text
// formats (docs/formats.md).
//
// Reading: a UTF-8 byte-order mark is skipped, CRLF line ends are accepted,
// `#` lines are comments (kept with their line numbers), blank lines are
// skipped, the first other line is the header (column names unique), every
// row must have the header's field count. Errors are InputError with
// file:line:column, quoting at most ~80 characters of the input.
// Writing: AtomicFile (src/base/output.h).
#ifndef RTW_SRC_BASE_CSV_H_
#define RTW_SRC_BASE_CSV_H_

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/output.h"

namespace rtw {

struct CsvRow {
  int line = 0;                     // 1-based line number in the file
  std::vector<std::string> fields;  // trimmed field texts
  std::vector<int> columns;         // 1-based character column of each field
};

struct CsvTable {
  std::string path;
  int header_line = 0;
  std::vector<std::string> header;
  std::vector<CsvRow> rows;
  std::vector<std::pair<int, std::string>> comments;  // (line, text after '#')

  // Index of a header column, or -1.
  int FindColumn(const std::string& name) const;
  // Index of a header column; throws InputError naming the header line.
  int RequireColumn(const std::string& name) const;
  // The field as a finite double; throws InputError with line, column and
  // column name for text that is not a decimal number (hex floats, "inf" and
  // "nan" are refused) or overflows.
  double Number(const CsvRow& row, int column) const;
  // Throws InputError at the row's field.
  [[noreturn]] void Fail(const CsvRow& row, int column,
                         const std::string& message) const;
};

// Reads a CSV file with `separator` (',' by default; ' ' means any run of
// spaces or tabs). Throws InputError for a missing file, no header, or a row
// whose field count differs from the header's. With has_header = false every
// non-comment line is a row and all rows must have the same field count.
CsvTable ReadCsv(const std::string& path, char separator = ',',
                 bool has_header = true);
// The same for text in memory; `path` names it in errors.
CsvTable ParseCsv(std::string_view text, const std::string& path, char separator = ',',
                  bool has_header = true);

// Parses a decimal number (optional sign, digits, '.', exponent) as a finite
// double; false for anything else, for hex floats, inf, nan and overflow.
bool ParseDecimal(std::string_view text, double* x);

}  // namespace rtw

#endif  // RTW_SRC_BASE_CSV_H_
