// Placement JSON (replay/placement.cc LoadPlacement), resolved against the
// bundled synthetic trial so that the centring code runs too.
#include "replay/placement.h"
#include "replay/trial.h"
#include "src/geometry.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const rtw::replay::Trial trial = rtw::replay::ReadRtwinTrial(
      std::string(RTW_SOURCE_DIR) + "/data/trials/synth_target1_seed1.csv");
  const std::string path = rtw::fuzz::InputFile(data, size, "placement.json");
  rtw::fuzz::ExpectCleanRejection([&] {
    const rtw::replay::Placement p = rtw::replay::LoadPlacement(path);
    rtw::replay::ResolvePlacement(p, trial, rtw::ReferenceGeometry());
  });
  return 0;
}
