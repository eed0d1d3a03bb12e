// Minimal, strict CSV reading and atomic file writing for rtwin's text
// formats (docs/formats.md).
//
// Reading: `#` lines are comments (kept with their line numbers), blank lines
// are skipped, the first other line is the header, every row must have the
// header's field count. Errors are InputError with file:line:column.
// Writing: AtomicFile writes to a temporary file beside the target and renames
// it on Commit(), so a failed run leaves no half-written output.
#ifndef RTW_SRC_CSV_H_
#define RTW_SRC_CSV_H_

#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace rtw {

// Bad user input, located in a file. what() is "file:line:column: message"
// (line and column are 1-based; 0 means unknown and is omitted).
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, int line, int column,
             const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  int column() const { return column_; }

 private:
  std::string file_;
  int line_;
  int column_;
};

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
  // column name for text that is not a number, NaN or infinite.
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

// Writes a file atomically: to `path.tmp-<pid>` first, renamed over `path` on
// Commit(). Destroying an uncommitted AtomicFile removes the temporary file.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  // Flushes, checks for write errors and renames; throws std::runtime_error.
  void Commit();

 private:
  std::string path_;
  std::string tmp_path_;
  std::ofstream out_;
  bool committed_ = false;
};

}  // namespace rtw

#endif  // RTW_SRC_CSV_H_
