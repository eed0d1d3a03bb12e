// d-lfd CPose reader (replay/trial.cc ReadDlfdTrial); the second arm's file
// is absent, so the input is read as a lone stream.
#include "rtwin/replay/trial.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "Arm1_Fuzz_CPose.csv");
  rtw::fuzz::ExpectCleanRejection([&] { rtw::replay::ReadDlfdTrial(path); });
  return 0;
}
