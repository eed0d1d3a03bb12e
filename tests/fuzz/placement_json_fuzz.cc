// Placement JSON (replay/placement.cc LoadPlacement), resolved against the
// bundled synthetic trial so that the centring code runs too.
#include "rtwin/replay/placement.h"
#include "rtwin/replay/trial.h"
#include "rtwin/src/geometry.h"
#include "tests/fuzz/fuzz_support.h"

namespace {
const rtw::replay::Trial* g_trial = nullptr;
}  // namespace

// The trial (1.4 MB) is read once before fuzzing starts, outside the
// per-input timeout: on a loaded machine, under ASan at -O0, reading it in
// the first input took longer than the timeout.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  g_trial = new rtw::replay::Trial(rtw::replay::ReadRtwinTrial(
      std::string(RTW_SOURCE_DIR) + "/data/trials/synth_target1_seed1.csv"));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const rtw::replay::Trial& trial = *g_trial;
  const std::string path = rtw::fuzz::InputFile(data, size, "placement.json");
  rtw::fuzz::ExpectCleanRejection([&] {
    const rtw::replay::Placement p = rtw::replay::LoadPlacement(path);
    rtw::replay::ResolvePlacement(p, trial, rtw::ReferenceGeometry());
  });
  return 0;
}
