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

}  // namespace rtw

#endif  // RTW_SRC_BASE_ERRORS_H_
