// Perturbation JSON (calibration/synthetic_recording.cc LoadPerturbation),
// what `rtwin synth-recording --perturb FILE` reads.
#include "rtwin/calibration/synthetic_recording.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "perturbation.json");
  rtw::fuzz::ExpectCleanRejection([&] { rtw::calibration::LoadPerturbation(path); });
  return 0;
}
