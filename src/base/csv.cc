#include "rtwin/src/base/csv.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>

#include <fmt/format.h>

#include "rtwin/src/base/input_file.h"
#include "rtwin/src/base/text.h"

namespace rtw {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// Splits one line into trimmed fields with their 1-based start columns.
void SplitLine(std::string_view line, char separator, CsvRow* row) {
  const std::size_t n = line.size();
  std::size_t i = 0;
  if (separator == ' ') {
    while (i < n) {
      while (i < n && IsBlank(line[i])) ++i;
      if (i >= n) break;
      const std::size_t start = i;
      while (i < n && !IsBlank(line[i])) ++i;
      row->fields.emplace_back(line.substr(start, i - start));
      row->columns.push_back(static_cast<int>(start) + 1);
    }
    return;
  }
  while (true) {
    std::size_t end = line.find(separator, i);
    if (end == std::string_view::npos) end = n;
    std::size_t a = i, b = end;
    while (a < b && IsBlank(line[a])) ++a;
    while (b > a && IsBlank(line[b - 1])) --b;
    row->fields.emplace_back(line.substr(a, b - a));
    row->columns.push_back(static_cast<int>(a) + 1);
    if (end == n) break;
    i = end + 1;
  }
}

}  // namespace

int CsvTable::FindColumn(const std::string& name) const {
  for (std::size_t k = 0; k < header.size(); ++k) {
    if (header[k] == name) return static_cast<int>(k);
  }
  return -1;
}

int CsvTable::RequireColumn(const std::string& name) const {
  const int k = FindColumn(name);
  if (k < 0) {
    std::string have;
    for (const std::string& h : header) have += (have.empty() ? "" : ",") + h;
    throw InputError(path, header_line, 0,
                     fmt::format("missing column '{}' (header is '{}')", name, Clip(have, 160)));
  }
  return k;
}

void CsvTable::Fail(const CsvRow& row, int column,
                    const std::string& message) const {
  const std::string name =
      column >= 0 && column < static_cast<int>(header.size())
          ? fmt::format("column '{}': ", Clip(header[column]))
          : fmt::format("column {}: ", column + 1);
  throw InputError(path, row.line, row.columns.at(column), name + message);
}

bool ParseDecimal(std::string_view text, double* x) {
  // Only what a decimal literal may hold: strtod alone would also take hex
  // floats ("0x1p3"), "inf", "nan" and leading blanks.
  bool digit = false;
  for (std::size_t k = 0; k < text.size(); ++k) {
    const char c = text[k];
    if (c >= '0' && c <= '9') {
      digit = true;
    } else if (c != '.' && c != 'e' && c != 'E' && c != '+' && c != '-') {
      return false;
    }
  }
  if (!digit) return false;
  const std::string s(text);
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !std::isfinite(v)) return false;
  if (errno == ERANGE && std::abs(v) > 1.0) return false;  // overflow (underflow is 0)
  *x = v;
  return true;
}

double CsvTable::Number(const CsvRow& row, int column) const {
  const std::string& text = row.fields.at(column);
  if (text.empty()) Fail(row, column, "empty field, expected a number");
  double x = 0;
  if (ParseDecimal(text, &x)) return x;
  std::string lower;
  for (char c : text.substr(0, 8)) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower.find("nan") != std::string::npos) Fail(row, column, "NaN is not allowed");
  const bool decimal_chars = text.find_first_not_of("0123456789.eE+-") == std::string::npos;
  if (decimal_chars) {
    errno = 0;
    const double v = std::strtod(text.c_str(), nullptr);
    if (!std::isfinite(v) || errno == ERANGE) {
      Fail(row, column, fmt::format("number out of range: '{}'", Clip(text)));
    }
  }
  if (lower.find("inf") != std::string::npos) {
    Fail(row, column, fmt::format("number out of range: '{}'", Clip(text)));
  }
  Fail(row, column, fmt::format("expected a number, got '{}'", Clip(text)));
}

CsvTable ParseCsv(std::string_view text, const std::string& path, char separator,
                  bool has_header) {
  if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.remove_prefix(3);
  CsvTable table;
  table.path = path;
  int line_no = 0;
  std::size_t width = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    std::size_t first = 0;
    while (first < line.size() && IsBlank(line[first])) ++first;
    if (first == line.size()) continue;
    if (line[first] == '#') {
      table.comments.emplace_back(line_no, std::string(line.substr(first + 1)));
      continue;
    }
    CsvRow row;
    row.line = line_no;
    SplitLine(line, separator, &row);
    if (has_header && table.header.empty()) {
      table.header = row.fields;
      table.header_line = line_no;
      width = row.fields.size();
      std::map<std::string, int> seen;
      for (std::size_t k = 0; k < width; ++k) {
        if (table.header[k].empty()) {
          throw InputError(path, line_no, row.columns[k], "empty column name in header");
        }
        const auto [it, inserted] = seen.emplace(table.header[k], row.columns[k]);
        if (!inserted) {
          throw InputError(path, line_no, row.columns[k],
                           fmt::format("duplicate column '{}' in the header (first at column {})",
                                       Clip(table.header[k]), it->second));
        }
      }
      continue;
    }
    if (width == 0) width = row.fields.size();
    if (row.fields.size() != width) {
      throw InputError(path, line_no, 1,
                       fmt::format("expected {} fields{}, found {}", width,
                                   has_header ? " (as the header)" : "",
                                   row.fields.size()));
    }
    table.rows.push_back(std::move(row));
  }
  if (has_header && table.header.empty()) {
    throw InputError(path, 0, 0, "no header line (the file is empty)");
  }
  return table;
}

CsvTable ReadCsv(const std::string& path, char separator, bool has_header) {
  return ParseCsv(ReadInputFile(path, ""), path, separator, has_header);
}

}  // namespace rtw
