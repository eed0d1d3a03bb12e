// Teleoperator model JSON (teleop/model.cc LoadModel), what `rtwin teleop ...
// --model FILE` reads; an accepted model is written back and read again, so
// that ModelToJson and the SI conversion run on what the reader let through.
#include "rtwin/teleop/model.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "model.json");
  rtw::fuzz::ExpectCleanRejection([&] {
    const rtw::teleop::Model m = rtw::teleop::LoadModel(path);
    rtw::teleop::ModelFromJson(rtw::teleop::ModelToJson(m), "round trip");
  });
  return 0;
}
