// Every numeric option states its range in its help (issue 28, point 1): the
// test walks `rtwin --help` and every subcommand's --help, recursively, and
// fails for a numeric option (CLI11 type INT, UINT or FLOAT, or a number as the
// default) whose line names no range: an interval ("[1, 256]", "(0, 5]", "in
// [0 - 90]" of CLI::Range), a bound (">= 0", "> --amplitude", "at most 600") or
// the list of allowed values ("8, 10, 12 or 14").
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw {
namespace {

using testing::RunResult;
using testing::RunRtwin;

struct HelpPage {
  std::vector<std::string> options;      // one entry per option, continuation lines joined
  std::vector<std::string> subcommands;  // names
};

// The options and subcommands of a CLI11 help page: a section starts with an
// unindented "Name:" line; an option with "  -", its description may go on
// on more deeply indented lines; a subcommand is "  name  description".
HelpPage ParseHelp(const std::string& text) {
  HelpPage page;
  std::istringstream in(text);
  std::string line, section;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line[0] != ' ' && line.back() == ':') {
      section = line.substr(0, line.size() - 1);
    } else if (section == "Options" && line.rfind("  -", 0) == 0) {
      page.options.push_back(line.substr(2));
    } else if (section == "Options" && line.rfind("    ", 0) == 0 && !page.options.empty()) {
      page.options.back() += " " + line.substr(line.find_first_not_of(' '));
    } else if (section == "Subcommands" && line.size() > 2 && line.rfind("  ", 0) == 0 && line[2] != ' ') {
      page.subcommands.push_back(line.substr(2, line.find(' ', 2) - 2));
    }
  }
  return page;
}

// The option's type column ("INT=11", "FLOAT:FLOAT in [0 - 90]=10", "TEXT=10")
// names a numeric option.
bool IsNumeric(const std::string& option) {
  static const std::regex kType(R"(^\S+\s+(INT|UINT|FLOAT)\b)");
  static const std::regex kNumberDefault(R"(^\S+\s+[A-Z]+=[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?(\s|$))");
  return std::regex_search(option, kType) || std::regex_search(option, kNumberDefault);
}

bool StatesRange(const std::string& option) {
  static const std::regex kRange(
      // An interval whose lower end is a number or -inf: [0, 1), (0, --haptic-rate], [0, 2^64 - 1].
      R"([\[(]\s*[-+]?(\d|\.\d|inf)[^,\[\]()]*,\s*[^\[\]]*?[\])])"
      // CLI::Range's "[lo - hi]".
      R"(|\[\s*[-+]?[\d.]+([eE][-+]?\d+)? - [-+]?[\d.]+([eE][-+]?\d+)?\])"
      // One bound: ">= 0", "> --amplitude", "<= 1e6".
      R"(|(>=?|<=?)\s*([-+]?\d|--[a-z]))"
      R"(|at (most|least) \d)"
      // A list of the values: "8, 10, 12 or 14".
      R"(|\d+(, \d+)+,? or \d+)");
  return std::regex_search(option, kRange);
}

// Appends to *missing "<command>: <option line>" for each numeric option of
// `command` (and its subcommands) whose help states no range.
void Walk(const std::string& command, std::vector<std::string>* missing, int* pages) {
  const RunResult r = RunRtwin(command + " --help");
  ASSERT_EQ(r.status, 0) << command << ": " << r.err;
  ++*pages;
  const HelpPage page = ParseHelp(r.out);
  for (const std::string& option : page.options) {
    if (IsNumeric(option) && !StatesRange(option)) missing->push_back(command + ": " + option);
  }
  for (const std::string& sub : page.subcommands) Walk(command.empty() ? sub : command + " " + sub, missing, pages);
}

TEST(HelpRangesTest, ParsesAndClassifies) {
  const HelpPage page = ParseHelp(
      "Usage: rtwin x [OPTIONS]\n\nOptions:\n  -h,--help   Print this help\n"
      "  --jobs INT:INT in [1 - 1024]\n                              Threads\n"
      "  --seed UINT=1   Seed\n\nSubcommands:\n  run    Run it\n  compare   Compare\n");
  ASSERT_EQ(page.options.size(), 3u);
  EXPECT_EQ(page.options[1], "--jobs INT:INT in [1 - 1024] Threads");
  EXPECT_EQ(page.subcommands, (std::vector<std::string>{"run", "compare"}));
  EXPECT_TRUE(IsNumeric("--points INT=11  Points"));
  EXPECT_TRUE(IsNumeric("--sample TEXT=10  Gel sample"));
  EXPECT_FALSE(IsNumeric("--listen TEXT=127.0.0.1:47000  Address"));
  EXPECT_FALSE(IsNumeric("--out TEXT REQUIRED  Output folder"));
  for (const char* ok : {"--t INT=0 Worker threads in [0, 256] (0: all cores)", "--l FLOAT=0 Loss in [0, 1)",
                         "--f FLOAT=1 Push, N, in (0, 5]", "--a FLOAT:FLOAT in [1e-06 - 60] Timeout",
                         "--d FLOAT=0 Damper, >= 0", "--x FLOAT=0.003 Mean indentation (m), > --amplitude",
                         "--d FLOAT=4 Duration (s), at most 600", "--s TEXT=10 Rod depth 8, 10, 12 or 14 mm",
                         "--s UINT=1 Seed, in [0, 2^64 - 1]"}) {
    EXPECT_TRUE(StatesRange(ok)) << ok;
  }
  for (const char* bad : {"--s UINT=1 Random seed", "--w FLOAT=0.22 Weber fraction",
                          "--r FLOAT=0.001 the order with 2 sum(tail HSV) <= this x max(|G(1)|, |G(-1)|)",
                          "--m FLOAT=10 Slow model update rate (Hz)"}) {
    EXPECT_FALSE(StatesRange(bad)) << bad;
  }
}

TEST(HelpRangesTest, EveryNumericOptionStatesItsRange) {
  std::vector<std::string> missing;
  int pages = 0;
  Walk("", &missing, &pages);
  EXPECT_GE(pages, 30) << "the walk missed the subcommands";  // 37 pages in 2024-12
  std::string list;
  for (const std::string& m : missing) list += "\n  " + m;
  EXPECT_TRUE(missing.empty()) << missing.size() << " numeric options state no range:" << list;
}

}  // namespace
}  // namespace rtw
