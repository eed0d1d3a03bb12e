// Calibration recording CSV (calibration/recording.cc ReadRecording).
#include "rtwin/calibration/recording.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "recording.csv");
  rtw::fuzz::ExpectCleanRejection([&] { rtw::calibration::ReadRecording(path); });
  return 0;
}
