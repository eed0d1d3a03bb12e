// Helpers shared by the test files: temporary files, error messages, and
// running the rtwin executable as a real process.
#ifndef RTW_TESTS_TEST_SUPPORT_H_
#define RTW_TESTS_TEST_SUPPORT_H_

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

// Expects `expression` to throw `exception` (or a subclass) whose what()
// contains a match of the ECMAScript regular expression `regexp`; like
// Drake's DRAKE_EXPECT_THROWS_MESSAGE.
#define RTW_EXPECT_THROWS_MESSAGE(expression, exception, regexp)                        \
  do {                                                                                  \
    try {                                                                               \
      expression;                                                                       \
      ADD_FAILURE() << "Expected " #expression " to throw " #exception ".";             \
    } catch (const exception& rtw_expect_error) {                                       \
      const std::string rtw_what = rtw_expect_error.what();                            \
      EXPECT_TRUE(std::regex_search(rtw_what, std::regex(regexp)))                       \
          << "what() of " #expression ":\n  " << rtw_what << "\ndoes not match:\n  " \
          << (regexp);                                                                  \
    }                                                                                   \
  } while (false)

namespace rtw::testing {

// `text` as an ECMAScript regular expression that matches it literally, for
// RTW_EXPECT_THROWS_MESSAGE with a message built from a path or a value.
inline std::string RegexQuote(const std::string& text) {
  static const std::string kSpecial = "\\^$.|?*+()[]{}";
  std::string out;
  for (char c : text) {
    if (kSpecial.find(c) != std::string::npos) out += '\\';
    out += c;
  }
  return out;
}

// A regular expression matching exactly `message`, the whole what().
inline std::string Exactly(const std::string& message) { return "^" + RegexQuote(message) + "$"; }

// The bundled MJCF folder of the source tree, with a trailing slash.
inline const std::string kMjcf = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/";

// The JSON document in the file `path`; a test failure if it does not open.
inline nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return nlohmann::json::parse(in);
}

// The process id keeps two test runs on one machine (two build trees, say)
// from writing the same file at once.
inline std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "rtwin-" + std::to_string(::getpid()) + "-" + name;
}

// Writes `text` to a file in the test's temporary directory; returns its path.
inline std::string WriteTemp(const std::string& name, const std::string& text) {
  const std::string path = TempPath(name);
  std::ofstream(path) << text;
  return path;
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

// Writes `dir`/unstable_scene.xml: the bundled bimanual scene with one more
// body that is unstable by construction, a slider of 1 g with a negative
// stiffness of -10 N/m (gravity pulls it off its rest point and it runs away
// as e^(100 t)), so that a run stops on the twin's state check after about
// 0.19 s of simulated time. Returns the path. For the tests of faults during
// runs (docs/twin.md).
inline std::string WriteUnstableScene(const std::string& dir) {
  std::stringstream in;
  in << std::ifstream(kMjcf + "scene_bimanual.xml").rdbuf();
  std::string xml = in.str();
  const auto replace = [&xml](const std::string& from, const std::string& to) {
    const std::size_t at = xml.find(from);
    if (at == std::string::npos) {
      ADD_FAILURE() << "scene_bimanual.xml has no '" << from << "'";
      return;
    }
    xml.replace(at, from.size(), to);
  };
  replace("file=\"rtw_arm.xml\"", "file=\"" + kMjcf + "rtw_arm.xml\"");
  // The scene is thin: its shared parts are included relative to its folder.
  const std::string include = "<include file=\"";
  for (std::size_t at = xml.find(include); at != std::string::npos;
       at = xml.find(include, at + include.size())) {
    xml.insert(at + include.size(), kMjcf);
  }
  // After the arms (the last body, so the home keyframe's qpos still fits).
  replace("<keyframe>",
          "<worldbody>\n"
          "    <body name=\"unstable_probe\" pos=\"0 0 -1\">\n"
          "      <joint name=\"unstable_probe\" type=\"slide\" axis=\"0 0 1\" stiffness=\"-10\"/>\n"
          "      <geom type=\"sphere\" size=\"0.01\" mass=\"0.001\" contype=\"0\" "
          "conaffinity=\"0\"/>\n"
          "    </body>\n  </worldbody>\n  <keyframe>");
  const std::string path = dir + "/unstable_scene.xml";
  std::ofstream(path) << xml;
  return path;
}

}  // namespace rtw::testing

#endif  // RTW_TESTS_TEST_SUPPORT_H_
