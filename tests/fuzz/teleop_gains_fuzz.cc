// Gains JSON (experiments/palpation_run.cc LoadPalpationGains), what `rtwin
// teleop run|serve --gains FILE` reads (a design.json of `teleop design` or
// one design object), for each of the three controllers.
#include "rtwin/experiments/palpation_run.h"
#include "rtwin/teleop/bilateral.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "design.json");
  for (const rtw::teleop::ControllerKind kind :
       {rtw::teleop::ControllerKind::kPerr, rtw::teleop::ControllerKind::kKff,
        rtw::teleop::ControllerKind::kPff}) {
    rtw::fuzz::ExpectCleanRejection([&] { rtw::experiments::LoadPalpationGains(path, kind); });
  }
  return 0;
}
