// Shard reports of replay-merge (replay/report.cc MergeShards): the input is
// shard 1's report.json beside a valid shard 0 (a 2-shard batch of the
// bundled trial, made once), so edits that get past the schema check reach
// the batch checks and the aggregation.
#include <filesystem>

#include "rtwin/replay/report.h"
#include "tests/fuzz/fuzz_support.h"

namespace fs = std::filesystem;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = [] {
    const std::string d = rtw::fuzz::WorkDir() + "/shards";
    fs::create_directories(d + "/s1");
    // Shard 0 of 2: the seed corpus entry written by scripts/fuzz.sh is
    // shard 1 of the same batch.
    const char* seed = std::getenv("RTW_FUZZ_SHARD0");
    if (seed != nullptr) {
      fs::remove_all(d + "/s0");
      fs::copy(seed, d + "/s0", fs::copy_options::recursive);
    }
    return d;
  }();
  {
    std::ofstream(dir + "/s1/report.json", std::ios::binary | std::ios::trunc)
        .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  const bool two = fs::exists(dir + "/s0/report.json");
  rtw::fuzz::ExpectCleanRejection([&] {
    if (two) {
      rtw::replay::MergeShards({dir + "/s0", dir + "/s1"}, dir + "/out");
    } else {
      rtw::replay::MergeShards({dir + "/s1"}, dir + "/out");
    }
  });
  return 0;
}
