#include "rtwin/src/base/errors.h"

#include <fmt/format.h>

namespace rtw {
namespace {

std::string Location(const std::string& file, int line, int column) {
  if (line <= 0) return file;
  if (column <= 0) return fmt::format("{}:{}", file, line);
  return fmt::format("{}:{}:{}", file, line, column);
}

}  // namespace

InputError::InputError(const std::string& file, int line, int column,
                       const std::string& message)
    : std::runtime_error(Location(file, line, column) + ": " + message),
      file_(file),
      line_(line),
      column_(column) {}

OptionError::OptionError(const std::string& field, const std::string& detail)
    : std::invalid_argument(field + ": " + detail), field_(field), detail_(detail) {}

void ThrowAsOptionError(const std::string& what) {
  const std::size_t colon = what.find(": ");
  if (colon == std::string::npos || colon == 0) throw std::invalid_argument(what);
  throw OptionError(what.substr(0, colon), what.substr(colon + 2));
}

}  // namespace rtw
