// Shared helpers of the rtwin._rtwin extension (docs/python.md): numpy arrays
// that own C++ buffers, JSON <-> Python objects, and the per-area binders.
#ifndef RTW_PYTHON_SRC_BINDINGS_H_
#define RTW_PYTHON_SRC_BINDINGS_H_

#include <cstddef>
#include <initializer_list>
#include <string>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nlohmann/json.hpp>

#include "src/geometry.h"

namespace rtw::python {

namespace nb = nanobind;

// A numpy array that takes over `values` (no copy): the vector lives on the
// heap until Python drops the array.
template <typename T>
nb::ndarray<nb::numpy, T> TakeArray(std::vector<T>&& values, std::initializer_list<size_t> shape) {
  auto* owned = new std::vector<T>(std::move(values));
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy, T>(owned->data(), shape, owner);
}

// nlohmann::json <-> Python objects, through the json module (exact for
// everything JSON holds; NaN never occurs in rtwin's JSON).
nb::object JsonToPython(const nlohmann::json& json);
nlohmann::json PythonToJson(const nb::handle& object);

// The geometry a Python argument names: None (the reference geometry), a
// rtwin.Geometry, or a path to a geometry JSON file.
SlaveGeometry GeometryArgument(const nb::handle& object);

void BindKinematics(nb::module_& m);
void BindReplay(nb::module_& m);
void BindTwin(nb::module_& m);
void BindCalibration(nb::module_& m);

}  // namespace rtw::python

#endif  // RTW_PYTHON_SRC_BINDINGS_H_
