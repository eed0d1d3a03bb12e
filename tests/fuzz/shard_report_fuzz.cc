// Shard reports of replay-merge (replay/report.cc MergeShards): the input is
// shard 1's report.json beside a valid shard 0 (a 2-shard batch of the
// bundled trial, made once), so edits that get past the schema check reach
// the batch checks and the aggregation.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "rtwin/replay/report.h"
#include "tests/fuzz/fuzz_support.h"

namespace fs = std::filesystem;

namespace {
// The shard folders, set up once: s0 is copied from RTW_FUZZ_SHARD0 (shard 0
// of the batch whose shard 1 is the seed scripts/fuzz.sh writes), s1 gets
// each input. Shard 1 is named first: the merge reads the folders in the
// order given, so an input it rejects costs its own parse only, not shard
// 0's as well; one that parses is checked against shard 0 as before.
std::vector<std::string>* g_dirs = nullptr;
std::string* g_input = nullptr;
std::string* g_out = nullptr;
}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  const std::string d = rtw::fuzz::WorkDir() + "/shards";
  fs::create_directories(d + "/s1");
  g_dirs = new std::vector<std::string>{d + "/s1"};
  const char* seed = std::getenv("RTW_FUZZ_SHARD0");
  if (seed != nullptr && fs::exists(fs::path(seed) / "report.json")) {
    fs::remove_all(d + "/s0");
    fs::copy(seed, d + "/s0", fs::copy_options::recursive);
    g_dirs->push_back(d + "/s0");
  }
  g_input = new std::string(d + "/s1/report.json");
  g_out = new std::string(d + "/out");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  rtw::fuzz::WriteFile(*g_input, data, size);
  rtw::fuzz::ExpectCleanRejection([&] { rtw::replay::MergeShards(*g_dirs, *g_out, nullptr, nullptr); });
  return 0;
}
