// rtwin._rtwin: the nanobind extension behind the Python package rtwin.
// C++ exceptions keep their messages: rtw::InputError becomes
// rtwin.InputError (a ValueError), std::invalid_argument ValueError,
// rtw::twin::SimulationError rtwin.SimulationError (a RuntimeError).
#include <mujoco/mujoco.h>

#include "calibration/solver_logging.h"
#include "python/src/bindings.h"
#include "src/base/csv.h"
#include "twin/model.h"

namespace rtw::python {

nb::object JsonToPython(const nlohmann::json& json) {
  return nb::module_::import_("json").attr("loads")(json.dump());
}

std::string PathArgument(const nb::handle& o) {
  return o.is_none() ? std::string() : nb::cast<std::string>(nb::str(o));
}

std::string MjcfDir() { return nb::cast<std::string>(nb::module_::import_("rtwin").attr("MJCF_DIR")); }

nlohmann::json PythonToJson(const nb::handle& object) {
  const std::string text =
      nb::cast<std::string>(nb::module_::import_("json").attr("dumps")(object));
  return nlohmann::json::parse(text);
}

// python/src/provenance_bindings.cc
void BindProvenance(nb::module_& m);

}  // namespace rtw::python

NB_MODULE(_rtwin, m) {
  namespace nb = nanobind;
  m.doc() =
      "C++ core of the rtwin package (digital twin of the RTW slave robot). Use the "
      "names re-exported by `rtwin`; units are SI (m, rad, s).";
  // Ceres' glog lines never reach stderr raw; the fits report them in their
  // "status" and "reasons".
  rtw::calibration::InitSolverLogging();
  nb::exception<rtw::InputError>(m, "InputError", PyExc_ValueError);
  nb::exception<rtw::twin::SimulationError>(m, "SimulationError", PyExc_RuntimeError);
  m.attr("MUJOCO_VERSION") = mj_versionString();
  rtw::python::BindKinematics(m);
  rtw::python::BindReplay(m);
  rtw::python::BindTwin(m);
  rtw::python::BindCalibration(m);
  rtw::python::BindTeleop(m);
  rtw::python::BindTeleopTrials(m);
  rtw::python::BindTeleopServe(m);
  rtw::python::BindHaptics(m);
  rtw::python::BindMedia(m);
  rtw::python::BindIndentation(m);
  rtw::python::BindProvenance(m);
}
