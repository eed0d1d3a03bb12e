// Pose/joint CSV readers: the generic CSV layer with every field as a number
// (what `rtwin ik --in` reads), the joint-trajectory reader of `sim` and
// `render --joints` (twin/simulation.cc) and the replay joints_<arm>.csv
// reader (replay/report.cc ReadReplayJoints).
#include <string>
#include <vector>

#include "rtwin/replay/report.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/simulation.h"
#include "tests/fuzz/fuzz_support.h"

namespace {
rtw::twin::ModelPtr* g_model = nullptr;
std::vector<rtw::twin::ArmBinding>* g_arms = nullptr;
}  // namespace

// The model is compiled once before fuzzing starts, outside the per-input
// timeout (slow under ASan at -O0 on a loaded machine).
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  g_model = new rtw::twin::ModelPtr(
      rtw::twin::LoadModel(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/scene_bimanual.xml"));
  g_arms = new std::vector<rtw::twin::ArmBinding>();
  for (const std::string& p : rtw::twin::ArmPrefixes(g_model->get())) {
    g_arms->push_back(rtw::twin::BindArm(g_model->get(), p));
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<rtw::twin::ArmBinding>& arms = *g_arms;
  const std::string path = rtw::fuzz::InputFile(data, size, "joints.csv");
  rtw::fuzz::ExpectCleanRejection([&] {
    const rtw::CsvTable t = rtw::ReadCsv(path);
    for (const rtw::CsvRow& row : t.rows) {
      for (std::size_t k = 0; k < row.fields.size(); ++k) t.Number(row, static_cast<int>(k));
    }
  });
  rtw::fuzz::ExpectCleanRejection([&] {
    double t_end = 0;
    rtw::twin::ReadJointTrajectories(path, arms, &t_end);
  });
  rtw::fuzz::ExpectCleanRejection([&] { rtw::replay::ReadReplayJoints(path); });
  return 0;
}
