// rtwin trial CSV reader (replay/trial.cc ReadRtwinTrial).
#include "rtwin/replay/trial.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "trial.csv");
  rtw::fuzz::ExpectCleanRejection([&] { rtw::replay::ReadRtwinTrial(path); });
  return 0;
}
