#include "src/csv.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

namespace rtw {
namespace {

std::string Location(const std::string& file, int line, int column) {
  if (line <= 0) return file;
  if (column <= 0) return fmt::format("{}:{}", file, line);
  return fmt::format("{}:{}:{}", file, line, column);
}

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r'; }

// Splits one line into trimmed fields with their 1-based start columns.
void SplitLine(const std::string& line, char separator, CsvRow* row) {
  const std::size_t n = line.size();
  std::size_t i = 0;
  if (separator == ' ') {
    while (i < n) {
      while (i < n && IsBlank(line[i])) ++i;
      if (i >= n) break;
      const std::size_t start = i;
      while (i < n && !IsBlank(line[i])) ++i;
      row->fields.push_back(line.substr(start, i - start));
      row->columns.push_back(static_cast<int>(start) + 1);
    }
    return;
  }
  while (true) {
    std::size_t end = line.find(separator, i);
    if (end == std::string::npos) end = n;
    std::size_t a = i, b = end;
    while (a < b && IsBlank(line[a])) ++a;
    while (b > a && IsBlank(line[b - 1])) --b;
    row->fields.push_back(line.substr(a, b - a));
    row->columns.push_back(static_cast<int>(a) + 1);
    if (end == n) break;
    i = end + 1;
  }
}

}  // namespace

InputError::InputError(const std::string& file, int line, int column,
                       const std::string& message)
    : std::runtime_error(Location(file, line, column) + ": " + message),
      file_(file),
      line_(line),
      column_(column) {}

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
                     fmt::format("missing column '{}' (header is '{}')", name, have));
  }
  return k;
}

void CsvTable::Fail(const CsvRow& row, int column,
                    const std::string& message) const {
  const std::string name =
      column >= 0 && column < static_cast<int>(header.size())
          ? fmt::format("column '{}': ", header[column])
          : fmt::format("column {}: ", column + 1);
  throw InputError(path, row.line, row.columns.at(column), name + message);
}

double CsvTable::Number(const CsvRow& row, int column) const {
  const std::string& text = row.fields.at(column);
  if (text.empty()) Fail(row, column, "empty field, expected a number");
  errno = 0;
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size()) {
    Fail(row, column, fmt::format("expected a number, got '{}'", text));
  }
  if (std::isnan(x)) Fail(row, column, "NaN is not allowed");
  if (!std::isfinite(x) || errno == ERANGE) {
    Fail(row, column, fmt::format("number out of range: '{}'", text));
  }
  return x;
}

CsvTable ReadCsv(const std::string& path, char separator, bool has_header) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw InputError(path, 0, 0,
                     fmt::format("cannot open file: {}", std::strerror(errno)));
  }
  CsvTable table;
  table.path = path;
  std::string line;
  int line_no = 0;
  std::size_t width = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::size_t first = 0;
    while (first < line.size() && IsBlank(line[first])) ++first;
    if (first == line.size()) continue;
    if (line[first] == '#') {
      table.comments.emplace_back(line_no, line.substr(first + 1));
      continue;
    }
    CsvRow row;
    row.line = line_no;
    SplitLine(line, separator, &row);
    if (has_header && table.header.empty()) {
      table.header = row.fields;
      table.header_line = line_no;
      width = row.fields.size();
      for (std::size_t k = 0; k < width; ++k) {
        if (table.header[k].empty()) {
          throw InputError(path, line_no, row.columns[k], "empty column name in header");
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
  if (in.bad()) throw InputError(path, line_no, 0, "read error");
  if (has_header && table.header.empty()) {
    throw InputError(path, 0, 0, "no header line (the file is empty)");
  }
  return table;
}

AtomicFile::AtomicFile(std::string path)
    : path_(std::move(path)),
      tmp_path_(fmt::format("{}.tmp-{}", path_, static_cast<long>(getpid()))) {
  out_.open(tmp_path_, std::ios::binary | std::ios::trunc);
  if (!out_) {
    throw std::runtime_error(fmt::format("{}: cannot write: {}", path_,
                                         std::strerror(errno)));
  }
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    out_.close();
    std::remove(tmp_path_.c_str());
  }
}

void AtomicFile::Commit() {
  out_.flush();
  const bool ok = static_cast<bool>(out_);
  out_.close();
  if (!ok || out_.fail()) {
    std::remove(tmp_path_.c_str());
    committed_ = true;
    throw std::runtime_error(path_ + ": write failed");
  }
  if (std::rename(tmp_path_.c_str(), path_.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp_path_.c_str());
    committed_ = true;
    throw std::runtime_error(fmt::format("{}: cannot rename into place: {}", path_, why));
  }
  committed_ = true;
}

}  // namespace rtw
