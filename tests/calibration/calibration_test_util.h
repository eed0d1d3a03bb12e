// Shared helpers of the calibration tests: the nominal twin and Monte Carlo
// recovery statistics on synthetic recordings.
#ifndef RTW_TESTS_CALIBRATION_CALIBRATION_TEST_UTIL_H_
#define RTW_TESTS_CALIBRATION_CALIBRATION_TEST_UTIL_H_

#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "rtwin/calibration/kinematic_calibration.h"
#include "rtwin/calibration/synthetic_recording.h"
#include "rtwin/src/geometry.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"

namespace rtw::calibration::testing {

inline const std::string kArmXml = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/rtw_arm.xml";

// The nominal twin, read from the arm's MJCF as rtwin does.
struct Twin {
  SlaveGeometry geometry;
  Eigen::Matrix3d coupling;
};
inline Twin LoadTwin() {
  const twin::ModelPtr m = twin::LoadModel(kArmXml);
  const twin::ArmBinding arm = twin::BindArm(m.get(), "");
  return {twin::GeometryFromModel(m.get(), arm), arm.coupling};
}

inline SynthOptions SynthFor(const Twin& t, std::uint64_t seed, int samples) {
  SynthOptions s;
  s.seed = seed;
  s.samples = samples;
  s.nominal = NominalParameters(t.geometry, t.coupling);
  s.coupling = t.coupling;
  return s;
}

// Standardised errors (estimate - truth) / sigma of every estimated scalar;
// registration.rotation contributes its three tangent components.
inline std::map<std::string, std::vector<double>> ZScores(
    const KinematicCalibrationResult& r, const KinematicParameters& truth) {
  std::map<std::string, std::vector<double>> z;
  const auto t = ReportedValues(truth);
  for (const ParameterEstimate& e : r.parameters) {
    if (!e.identifiable) continue;
    if (e.name == "registration.rotation") {
      // Left-multiplied tangent (tracker axes): log(R_est R_true^T).
      const Eigen::AngleAxisd aa(r.calibrated.X_XB.R * truth.X_XB.R.transpose());
      const Eigen::Vector3d d = aa.angle() * aa.axis();
      const char* axes[] = {"registration.rx", "registration.ry", "registration.rz"};
      for (int k = 0; k < 3; ++k) z[axes[k]].push_back(d[k] / e.sigma[k]);
      continue;
    }
    z[e.name].push_back((e.value[0] - t.at(e.name)[0]) / e.sigma[0]);
  }
  return z;
}

}  // namespace rtw::calibration::testing

#endif  // RTW_TESTS_CALIBRATION_CALIBRATION_TEST_UTIL_H_
