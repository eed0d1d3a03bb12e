// rtwin.calibration_trial: one seed of the kinematic-calibration Monte Carlo
// (calibration/, docs/calibration.md): a synthetic recording with known
// truth from the twin's nominal parameters, the Ceres calibration, and the
// standardised errors (estimate - truth) / sigma of every identifiable
// parameter. rtwin.batch calibration-mc runs one task per seed.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nanobind/stl/string.h>

#include "calibration/kinematic_calibration.h"
#include "calibration/kinematic_model.h"
#include "calibration/synthetic_recording.h"
#include "python/src/bindings.h"
#include "twin/arm_binding.h"
#include "twin/model.h"

namespace rtw::python {
namespace {

using namespace rtw::calibration;  // NOLINT: this file binds that library

nb::dict CalibrationTrial(std::uint64_t seed, int samples, const std::string& model_path) {
  nlohmann::json out;
  {
    nb::gil_scoped_release release;
    // The nominal twin from the arm's MJCF, as `rtwin calibrate kinematics`.
    const twin::ModelPtr m = twin::LoadModel(model_path);
    const twin::ArmBinding arm = twin::BindArm(m.get(), "");
    const SlaveGeometry geometry = twin::GeometryFromModel(m.get(), arm);
    SynthOptions so;
    so.seed = seed;
    so.samples = samples;
    so.nominal = NominalParameters(geometry, arm.coupling);
    so.coupling = arm.coupling;
    const SynthResult synth = SynthesizeRecording(so);
    KinematicCalibrationOptions o;
    o.nominal = so.nominal;
    o.seed = seed;
    const KinematicCalibrationResult r = CalibrateKinematics(synth.recording, o);

    nlohmann::json z = nlohmann::json::object();
    const auto truth = ReportedValues(synth.truth);
    for (const ParameterEstimate& e : r.parameters) {
      if (!e.identifiable) continue;
      if (e.name == "registration.rotation") {
        // Left-multiplied tangent (tracker axes): log(R_est R_true^T).
        const Eigen::AngleAxisd aa(r.calibrated.X_XB.R * synth.truth.X_XB.R.transpose());
        const Eigen::Vector3d d = aa.angle() * aa.axis();
        const char* axes[] = {"registration.rx", "registration.ry", "registration.rz"};
        for (int k = 0; k < 3; ++k) z[axes[k]] = d[k] / e.sigma[k];
        continue;
      }
      z[e.name] = (e.value[0] - truth.at(e.name)[0]) / e.sigma[0];
    }
    out["seed"] = seed;
    out["samples"] = samples;
    out["z"] = z;
    out["outliers"] = synth.outlier_samples.size();
    out["flagged"] = r.outlier_lines.size();
    out["fit_after_rms_position"] = r.fit_after.rms_position;
    out["heldout_after_rms_position"] = r.heldout_after.rms_position;
    out["iterations"] = r.iterations;
    out["termination"] = r.termination;
  }
  return nb::cast<nb::dict>(JsonToPython(out));
}

}  // namespace

void BindCalibration(nb::module_& m) {
  m.def("calibration_trial", &CalibrationTrial, nb::arg("seed"), nb::arg("samples"),
        nb::arg("model"),
        "One Monte Carlo trial of the kinematic calibration: a synthetic recording (seed, "
        "samples poses, tracker noise and outliers; calibration/synthetic_recording.h) of the "
        "arm in `model`, calibrated with Ceres. Returns a dict: seed, samples, z {parameter: "
        "(estimate - truth) / sigma}, outliers (planted), flagged, fit_after_rms_position and "
        "heldout_after_rms_position (m), iterations, termination. The GIL is released.");
}

}  // namespace rtw::python
