// Slave geometry JSON (src/geometry_io.cc LoadGeometry).
#include "rtwin/src/geometry_io.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "geometry.json");
  rtw::fuzz::ExpectCleanRejection([&] { rtw::LoadGeometry(path); });
  return 0;
}
