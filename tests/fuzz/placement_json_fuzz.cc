// Placement JSON (replay/placement.cc LoadPlacement), resolved against the
// bundled synthetic trial so that the centring code runs too.
#include <fstream>
#include <string>

#include "rtwin/replay/placement.h"
#include "rtwin/replay/trial.h"
#include "rtwin/src/geometry.h"
#include "tests/fuzz/fuzz_support.h"

namespace {
const rtw::replay::Trial* g_trial = nullptr;
const rtw::SlaveGeometry* g_geometry = nullptr;
}  // namespace

// Made once, before fuzzing starts, and never changed by an input: the
// geometry, and the trial from the first 600 lines of the bundled one (3 s
// of both arms): the centring averages every sample of a stream for each
// accepted input, and the whole trial (6,000 samples an arm) made that most
// of an execution.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  std::ifstream in(std::string(RTW_SOURCE_DIR) + "/data/trials/synth_target1_seed1.csv");
  const std::string path = rtw::fuzz::WorkDir() + "/synth_head.csv";
  std::ofstream out(path);
  std::string line;
  for (int k = 0; k < 600 && std::getline(in, line); ++k) out << line << '\n';
  out.close();
  g_trial = new rtw::replay::Trial(rtw::replay::ReadRtwinTrial(path));
  g_geometry = new rtw::SlaveGeometry(rtw::ReferenceGeometry());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "placement.json");
  rtw::fuzz::ExpectCleanRejection([&] {
    const rtw::replay::Placement p = rtw::replay::LoadPlacement(path);
    rtw::replay::ResolvePlacement(p, *g_trial, *g_geometry);
  });
  return 0;
}
