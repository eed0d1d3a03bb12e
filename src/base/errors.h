// The exception for bad user input (GUIDE.md, "errors in three tiers"): a
// message that names the file and, where known, the line, column and field.
// The command layer maps it to exit status 2.
#ifndef RTW_SRC_BASE_ERRORS_H_
#define RTW_SRC_BASE_ERRORS_H_

#include <stdexcept>
#include <string>

namespace rtw {

// Bad user input, located in a file. what() is "file:line:column: message"
// (line and column are 1-based; 0 means unknown and is omitted).
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, int line, int column, const std::string& message);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  int column() const { return column_; }

 private:
  std::string file_;
  int line_;
  int column_;
};

// A bad value of an option of a library call (a field of its options
// struct): what() is "<field>: <detail>". Libraries name the field, never a
// flag; each front end names it its own way: the CLI as its flag
// ("delay_ms" -> "--delay-ms", cli/main.cc), Python as the keyword argument
// of the same name. A std::invalid_argument, so exit status 2 and ValueError.
class OptionError : public std::invalid_argument {
 public:
  OptionError(const std::string& field, const std::string& detail);
  const std::string& field() const { return field_; }
  const std::string& detail() const { return detail_; }

 private:
  std::string field_;
  std::string detail_;
};

// Throws a validator's "field: detail" message as the OptionError of that
// field (so the front ends print their flag or keyword for it); a message
// without a field becomes std::invalid_argument.
[[noreturn]] void ThrowAsOptionError(const std::string& what);

}  // namespace rtw

#endif  // RTW_SRC_BASE_ERRORS_H_
