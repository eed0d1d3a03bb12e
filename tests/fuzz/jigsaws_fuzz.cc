// JIGSAWS kinematics reader (replay/trial.cc ReadJigsawsTrial).
#include "rtwin/replay/trial.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = rtw::fuzz::InputFile(data, size, "Suturing_F001.txt");
  rtw::fuzz::ExpectCleanRejection([&] { rtw::replay::ReadJigsawsTrial(path); });
  return 0;
}
