#include "rtwin/src/base/json_file.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/input_file.h"
#include "rtwin/src/base/text.h"

namespace rtw {
namespace {

using nlohmann::json;

// 1-based line and column of byte `offset` of `text`.
std::pair<int, int> LineColumn(std::string_view text, std::size_t offset) {
  int line = 1, column = 1;
  for (std::size_t k = 0; k < offset && k < text.size(); ++k) {
    if (text[k] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return {line, column};
}

[[noreturn]] void FailAt(std::string_view text, std::size_t offset, const std::string& source,
                         const std::string& message) {
  const auto [line, column] = LineColumn(text, offset);
  throw InputError(source, line, column, message);
}

// One pass over the text before nlohmann parses it: nesting depth,
// duplicate keys and overflowing numbers, with their positions. Malformed
// syntax is left for the parser to report.
void PreScan(std::string_view text, const std::string& source) {
  struct Level {
    bool object = false;
    bool expect_key = false;
    std::map<std::string, std::size_t> keys;  // key -> byte offset
  };
  std::vector<Level> stack;
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n; ++i) {
    const char c = text[i];
    if (c == '{' || c == '[') {
      if (static_cast<int>(stack.size()) >= kMaxJsonDepth) {
        FailAt(text, i, source,
               fmt::format("invalid JSON: nested deeper than {} levels", kMaxJsonDepth));
      }
      stack.push_back(Level{c == '{', c == '{', {}});
    } else if (c == '}' || c == ']') {
      if (!stack.empty()) stack.pop_back();
    } else if (c == ',') {
      if (!stack.empty() && stack.back().object) stack.back().expect_key = true;
    } else if (c == '"') {
      const std::size_t start = i;
      bool escaped = false;
      ++i;
      for (; i < n; ++i) {
        if (text[i] == '\\' && !escaped) {
          escaped = true;
        } else if (text[i] == '"' && !escaped) {
          break;
        } else {
          escaped = false;
        }
      }
      if (i >= n) return;  // unterminated: the parser says so
      if (stack.empty() || !stack.back().object || !stack.back().expect_key) continue;
      stack.back().expect_key = false;
      std::string key(text.substr(start + 1, i - start - 1));
      if (key.find('\\') != std::string::npos) {
        try {
          key = json::parse(text.substr(start, i - start + 1)).get<std::string>();
        } catch (const json::exception&) {
          return;  // a bad escape: the parser reports it
        }
      }
      const auto [it, inserted] = stack.back().keys.emplace(key, start);
      if (!inserted) {
        const auto [line, column] = LineColumn(text, it->second);
        FailAt(text, start, source,
               fmt::format("invalid JSON: duplicate key \"{}\" (first at line {}, column {})",
                           Clip(key), line, column));
      }
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      const std::size_t start = i;
      while (i + 1 < n && (std::isdigit(static_cast<unsigned char>(text[i + 1])) ||
                           text[i + 1] == '.' || text[i + 1] == 'e' || text[i + 1] == 'E' ||
                           text[i + 1] == '+' || text[i + 1] == '-')) {
        ++i;
      }
      const std::string number(text.substr(start, i - start + 1));
      errno = 0;
      const double x = std::strtod(number.c_str(), nullptr);
      if (std::isinf(x)) {
        FailAt(text, start, source,
               fmt::format("invalid JSON: number {} is out of the range of a double",
                           Clip(number)));
      }
    }
  }
}

}  // namespace

json ParseJson(std::string_view text, const std::string& source) {
  if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.remove_prefix(3);
  PreScan(text, source);
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    // e.byte is the 1-based offset just past the error.
    const std::size_t at = e.byte > 0 ? e.byte - 1 : 0;
    std::string what = e.what();
    const std::size_t tag = what.find("] ");
    if (tag != std::string::npos) what = what.substr(tag + 2);
    // "parse error at line 1, column 13: syntax error ...": the position is
    // ours, in front.
    if (what.rfind("parse error", 0) == 0 && what.find(": ") != std::string::npos) {
      what = what.substr(what.find(": ") + 2);
    }
    FailAt(text, at, source, "invalid JSON: " + Clip(what, 160));
  } catch (const json::exception& e) {
    throw InputError(source, 0, 0, "invalid JSON: " + Clip(e.what(), 160));
  }
}

json ReadJsonFile(const std::string& path, const std::string& what) {
  return ParseJson(ReadInputFile(path, what), path);
}

void JsonFieldError(const std::string& source, const std::string& field,
                    const std::string& what) {
  throw InputError(source, 0, 0, fmt::format("field '{}': {}", field, what));
}

std::string JsonPreview(const json& j) {
  return Clip(j.dump(-1, ' ', false, json::error_handler_t::replace), 80);
}

std::string JsonFieldPath(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

const json& JsonMember(const json& obj, const std::string& key, const std::string& source,
                       const std::string& path) {
  const std::string field = JsonFieldPath(path, key);
  if (!obj.is_object()) JsonFieldError(source, path.empty() ? "(top level)" : path, "expected an object");
  const auto it = obj.find(key);
  if (it == obj.end()) JsonFieldError(source, field, "missing");
  return *it;
}

const json& JsonObject(const json& j, const std::string& source, const std::string& field) {
  if (!j.is_object()) JsonFieldError(source, field, "expected an object, got " + JsonPreview(j));
  return j;
}

double JsonNumber(const json& j, const std::string& source, const std::string& field) {
  if (!j.is_number()) JsonFieldError(source, field, "expected a number, got " + JsonPreview(j));
  const double x = j.get<double>();
  if (!std::isfinite(x)) JsonFieldError(source, field, "not a finite number");
  return x;
}

std::int64_t JsonInteger(const json& j, const std::string& source, const std::string& field,
                         std::int64_t lo, std::int64_t hi) {
  const double x = JsonNumber(j, source, field);
  if (x != std::floor(x)) {
    JsonFieldError(source, field, "expected an integer, got " + JsonPreview(j));
  }
  if (!(x >= static_cast<double>(lo) && x <= static_cast<double>(hi))) {
    JsonFieldError(source, field, fmt::format("{:g} is out of range [{}, {}]", x, lo, hi));
  }
  return j.is_number_integer() ? j.get<std::int64_t>() : static_cast<std::int64_t>(x);
}

Eigen::Vector3d JsonVector3(const json& j, const std::string& source, const std::string& field) {
  if (!j.is_array() || j.size() != 3) {
    JsonFieldError(source, field, "expected an array of 3 numbers, got " + JsonPreview(j));
  }
  return {JsonNumber(j[0], source, field + "[0]"), JsonNumber(j[1], source, field + "[1]"),
          JsonNumber(j[2], source, field + "[2]")};
}

std::string JsonString(const json& j, const std::string& source, const std::string& field) {
  if (!j.is_string()) JsonFieldError(source, field, "expected a string, got " + JsonPreview(j));
  return j.get<std::string>();
}

bool JsonBool(const json& j, const std::string& source, const std::string& field) {
  if (!j.is_boolean()) {
    JsonFieldError(source, field, "expected true or false, got " + JsonPreview(j));
  }
  return j.get<bool>();
}

void JsonRejectUnknown(const json& obj, const std::set<std::string>& known,
                       const std::string& source, const std::string& path) {
  for (const auto& [key, value] : obj.items()) {
    if (!known.count(key)) JsonFieldError(source, JsonFieldPath(path, Clip(key)), "unknown field");
    if (key == "comment" && !value.is_string()) {
      JsonFieldError(source, JsonFieldPath(path, key),
                     "expected a string, got " + JsonPreview(value));
    }
  }
}

namespace {

void RequireFiniteAt(const nlohmann::json& j, const std::string& path, const std::string& what) {
  if (j.is_number_float()) {
    const double v = j.get<double>();
    if (!std::isfinite(v)) {
      throw std::runtime_error(
          fmt::format("{}: '{}' is not finite ({})", what, path.empty() ? "(top level)" : path, v));
    }
  } else if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) RequireFiniteAt(*it, JsonFieldPath(path, it.key()), what);
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) RequireFiniteAt(j[i], fmt::format("{}[{}]", path, i), what);
  }
}

}  // namespace

void RequireFiniteJson(const nlohmann::json& j, const std::string& what) { RequireFiniteAt(j, "", what); }

}  // namespace rtw
