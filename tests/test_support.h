// Helpers shared by the test files: temporary files, error messages, and
// running the rtwin executable as a real process.
#ifndef RTW_TESTS_TEST_SUPPORT_H_
#define RTW_TESTS_TEST_SUPPORT_H_

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace rtw::testing {

// Writes `text` to a file in the test's temporary directory; returns its path.
inline std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

inline std::string TempPath(const std::string& name) { return ::testing::TempDir() + name; }

// The what() of the exception `f` throws, or "(no error)".
inline std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

struct RunResult {
  int status = -1;  // exit status, -1 if killed
  std::string out, err;
};

// Runs build/rtwin with `args` (shell-quoted by the caller), stdin from
// /dev/null, `env` (VAR=value ...) prepended; files are unique per process and
// call (CTest runs in parallel).
inline RunResult RunRtwin(const std::string& args, const std::string& env = "") {
  static int calls = 0;
  const std::string stem = ::testing::TempDir() + "rtwin_run_" +
                           std::to_string(static_cast<long>(getpid())) + "_" +
                           std::to_string(calls++);
  const std::string cmd = env + " " + std::string(RTW_BINARY_DIR) + "/rtwin " + args + " >" + stem +
                          ".out 2>" + stem + ".err </dev/null";
  RunResult r;
  const int raw = std::system(cmd.c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  std::stringstream so, se;
  so << std::ifstream(stem + ".out").rdbuf();
  se << std::ifstream(stem + ".err").rdbuf();
  r.out = so.str();
  r.err = se.str();
  return r;
}

}  // namespace rtw::testing

#endif  // RTW_TESTS_TEST_SUPPORT_H_
