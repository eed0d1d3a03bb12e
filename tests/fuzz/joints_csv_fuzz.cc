// Pose/joint CSV readers: the generic CSV layer with every field as a number
// (what `rtwin ik --in` reads), the joint-trajectory reader of `sim` and
// `render --joints` (twin/simulation.cc) and the replay joints_<arm>.csv
// reader (replay/report.cc ReadReplayJoints).
#include "replay/report.h"
#include "src/csv.h"
#include "tests/fuzz/fuzz_support.h"
#include "twin/arm_binding.h"
#include "twin/model.h"
#include "twin/simulation.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const rtw::twin::ModelPtr model =
      rtw::twin::LoadModel(std::string(RTW_MJCF_DIR) + "/scene_bimanual.xml");
  static const std::vector<rtw::twin::ArmBinding> arms = [] {
    std::vector<rtw::twin::ArmBinding> a;
    for (const std::string& p : rtw::twin::ArmPrefixes(model.get())) {
      a.push_back(rtw::twin::BindArm(model.get(), p));
    }
    return a;
  }();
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
