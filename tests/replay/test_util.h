// Small helpers shared by the replay tests: temporary files and folders,
// literal messages as regular expressions.
#ifndef RTW_TESTS_REPLAY_TEST_UTIL_H_
#define RTW_TESTS_REPLAY_TEST_UTIL_H_

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::replay::testing {

// A fresh folder under the test temp dir, unique per process (CTest runs
// tests in parallel).
inline std::string TempDir(const std::string& name) {
  const std::string dir = fmt::format("{}replay_{}_{}", ::testing::TempDir(),
                                      static_cast<long>(getpid()), name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string WriteFile(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

inline std::string ReadFile(const std::string& path) {
  std::stringstream s;
  s << std::ifstream(path, std::ios::binary).rdbuf();
  return s.str();
}

// The literal-message helpers of tests/test_support.h.
using rtw::testing::Exactly;
using rtw::testing::RegexQuote;

}  // namespace rtw::replay::testing

#endif  // RTW_TESTS_REPLAY_TEST_UTIL_H_
