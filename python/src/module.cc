// rtwin._rtwin: the nanobind extension behind the Python package rtwin.
// C++ exceptions keep their messages: rtw::InputError becomes
// rtwin.InputError (a ValueError), std::invalid_argument ValueError,
// rtw::twin::SimulationError rtwin.SimulationError (a RuntimeError).
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "python/src/bindings.h"
#include "rtwin/calibration/solver_logging.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/twin/model.h"

namespace rtw::python {

nb::object JsonToPython(const nlohmann::json& json) {
  return nb::module_::import_("json").attr("loads")(json.dump());
}

namespace {

std::string TypeName(const nb::handle& o) {
  return Py_TYPE(o.ptr())->tp_name;
}

}  // namespace

std::string DescribeArgument(const nb::handle& o) {
  if (nb::hasattr(o, "shape") && nb::hasattr(o, "dtype")) {
    const nb::object shape = o.attr("shape"), dtype = o.attr("dtype");
    return fmt::format("an array of shape {} and dtype {}", nb::cast<std::string>(nb::str(shape)),
                       nb::cast<std::string>(nb::str(dtype)));
  }
  if (!nb::isinstance<nb::str>(o) && PySequence_Check(o.ptr()) && nb::hasattr(o, "__len__")) {
    return fmt::format("a {} of length {}", TypeName(o), nb::len(o));
  }
  return fmt::format("a value of type {}", TypeName(o));
}

std::string PathArgument(const nb::handle& o, const char* name) {
  if (o.is_none()) return std::string();
  if (nb::isinstance<nb::str>(o) || nb::isinstance<nb::bytes>(o) || nb::hasattr(o, "__fspath__")) {
    const nb::object text = nb::module_::import_("os").attr("fsdecode")(o);
    if (nb::isinstance<nb::str>(text)) return nb::cast<std::string>(text);
  }
  throw nb::type_error(
      fmt::format("{}: expected a path (str or os.PathLike), got {}", name, TypeName(o)).c_str());
}

std::string RequiredPathArgument(const nb::handle& o, const char* name) {
  if (o.is_none()) {
    throw nb::type_error(fmt::format("{}: expected a path (str or os.PathLike), got None", name).c_str());
  }
  return PathArgument(o, name);
}

std::vector<std::string> PathListArgument(const std::vector<nb::object>& objects, const char* name) {
  std::vector<std::string> out;
  out.reserve(objects.size());
  for (std::size_t k = 0; k < objects.size(); ++k) {
    const nb::object& o = objects[k];
    if (o.is_none() || !(nb::isinstance<nb::str>(o) || nb::isinstance<nb::bytes>(o) ||
                         nb::hasattr(o, "__fspath__"))) {
      throw nb::type_error(fmt::format("{}[{}]: expected a path (str or os.PathLike), got {}", name,
                                       k, TypeName(o))
                               .c_str());
    }
    out.push_back(PathArgument(o, name));
  }
  return out;
}

std::optional<double> OptionalNumberArgument(const nb::handle& o, const char* name) {
  if (o.is_none()) return std::nullopt;
  double v = 0;
  if (nb::isinstance<nb::bool_>(o) || nb::isinstance<nb::str>(o) || !nb::try_cast<double>(o, v)) {
    throw nb::type_error(
        fmt::format("{}: expected a number or None, got {}", name, TypeName(o)).c_str());
  }
  return v;
}

std::string MjcfDir() { return nb::cast<std::string>(nb::module_::import_("rtwin").attr("MJCF_DIR")); }

namespace {

// Deeper than any rtwin file; also ends a container that holds itself.
constexpr int kMaxJsonDepth = 256;

// `object` at `path` ("model['weights'][3]") as JSON: dicts with str keys,
// lists and tuples, str, bool, int (64-bit), finite float (also a numpy
// scalar), None. Anything else is refused naming its path: a NaN as
// ValueError (json.dumps wrote it as NaN, which no JSON reader takes), a
// wrong type as TypeError.
nlohmann::json ToJson(const nb::handle& o, const std::string& path, int depth) {
  if (depth > kMaxJsonDepth) {
    throw nb::value_error(fmt::format("{}: nested more than {} levels deep (or holds itself)", path,
                                      kMaxJsonDepth).c_str());
  }
  if (o.is_none()) return nullptr;
  if (PyBool_Check(o.ptr())) return o.ptr() == Py_True;
  if (PyDict_Check(o.ptr())) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [key, value] : nb::borrow<nb::dict>(o)) {
      if (!nb::isinstance<nb::str>(key)) {
        throw nb::type_error(fmt::format("{}: keys must be str (got a key of type {})", path, TypeName(key)).c_str());
      }
      const std::string k = nb::cast<std::string>(key);
      j[k] = ToJson(value, fmt::format("{}[{}]", path, nb::cast<std::string>(nb::repr(key))), depth + 1);
    }
    return j;
  }
  if (PyList_Check(o.ptr()) || PyTuple_Check(o.ptr())) {
    nlohmann::json j = nlohmann::json::array();
    std::size_t k = 0;
    for (const nb::handle item : o) j.push_back(ToJson(item, fmt::format("{}[{}]", path, k++), depth + 1));
    return j;
  }
  if (nb::isinstance<nb::str>(o)) return nb::cast<std::string>(o);
  if (PyLong_Check(o.ptr()) || (PyIndex_Check(o.ptr()) && !PyFloat_Check(o.ptr()))) {
    // An int or a numpy integer, through its __index__.
    const nb::object index = nb::steal(PyNumber_Index(o.ptr()));
    if (!index.is_valid()) throw nb::python_error();
    int overflow = 0;
    const long long i = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
    if (overflow == 0) return static_cast<int64_t>(i);
    if (overflow > 0) {
      const unsigned long long u = PyLong_AsUnsignedLongLong(index.ptr());
      if (!PyErr_Occurred()) return static_cast<uint64_t>(u);
      PyErr_Clear();
    }
    throw nb::value_error(fmt::format("{}: integer beyond 64 bits", path).c_str());
  }
  double d = 0;
  if (PyFloat_Check(o.ptr()) || (nb::hasattr(o, "dtype") && nb::try_cast<double>(o, d))) {
    d = nb::cast<double>(o);
    if (!std::isfinite(d)) throw nb::value_error(fmt::format("{}: not finite (got {})", path, d).c_str());
    return d;
  }
  throw nb::type_error(fmt::format("{}: expected a JSON value (dict, list, str, number, bool or None), got {}",
                                   path, TypeName(o)).c_str());
}

}  // namespace

nlohmann::json PythonToJson(const nb::handle& object, const char* name) {
  return ToJson(object, name, 0);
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
  // First: the functions that write reports take a Provenance.
  rtw::python::BindProvenance(m);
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
}
