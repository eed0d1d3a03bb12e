// Tissue force curves, both formats (calibration/tissue.cc ReadForceCurve).
#include "rtwin/calibration/tissue.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "curve.csv");
  rtw::fuzz::ExpectCleanRejection([&] { rtw::calibration::ReadForceCurve(path); });
  return 0;
}
