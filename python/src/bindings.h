// Shared helpers of the rtwin._rtwin extension (docs/python.md): numpy arrays
// that own C++ buffers, JSON <-> Python objects, and the per-area binders.
#ifndef RTW_PYTHON_SRC_BINDINGS_H_
#define RTW_PYTHON_SRC_BINDINGS_H_

#include <sys/mman.h>

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <fstream>
#include <initializer_list>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nlohmann/json.hpp>

#include "rtwin/src/base/provenance.h"
#include "rtwin/src/geometry.h"

namespace rtw::python {

namespace nb = nanobind;

// A report as the CLI writes it (2-space indent, final newline).
inline void WriteReportJson(const std::string& path, const nlohmann::json& report) {
  std::ofstream f(path);
  f << report.dump(2) << "\n";
  if (!f.good()) throw std::runtime_error("cannot write " + path);
}

// A numpy array that takes over `values` (no copy): the vector lives on the
// heap until Python drops the array.
template <typename T>
nb::ndarray<nb::numpy, T> TakeArray(std::vector<T>&& values, std::initializer_list<size_t> shape) {
  auto* owned = new std::vector<T>(std::move(values));
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy, T>(owned->data(), shape, owner);
}

// A 1-D numpy array that takes `values` over.
template <typename T>
nb::ndarray<nb::numpy, T> TakeVector(std::vector<T>&& values) {
  const size_t n = values.size();
  return TakeArray(std::move(values), {n});
}

// A new numpy array of `shape`, uninitialised (the caller fills every entry):
// no zero-fill pass, and a large one is 2 MiB aligned and advised to the
// kernel as transparent huge pages, so writing it costs one page fault per
// 2 MiB instead of per 4 KiB (the output of ik over 1 M poses is 96 MB).
template <typename T>
nb::ndarray<nb::numpy, T> EmptyArray(std::initializer_list<size_t> shape) {
  size_t count = 1;
  for (size_t d : shape) count *= d;
  constexpr size_t kHuge = size_t{2} << 20;
  const size_t bytes = std::max<size_t>(count * sizeof(T), 1);
  void* p = nullptr;
  if (bytes >= kHuge) {
    p = std::aligned_alloc(kHuge, (bytes + kHuge - 1) / kHuge * kHuge);
    if (p != nullptr) madvise(p, bytes, MADV_HUGEPAGE);  // advice only: failure is harmless
  } else {
    p = std::malloc(bytes);
  }
  if (p == nullptr) throw std::bad_alloc();
  nb::capsule owner(p, [](void* q) noexcept { std::free(q); });
  return nb::ndarray<nb::numpy, T>(static_cast<T*>(p), shape, owner);
}

// nlohmann::json -> Python objects, through the json module (exact for
// everything JSON holds; NaN never occurs in rtwin's JSON).
nb::object JsonToPython(const nlohmann::json& json);
// A Python object (the argument `name`) as JSON: a value JSON cannot hold
// (NaN, inf, a set, a non-str key) raises ValueError or TypeError naming
// its path in the argument ("model['weights'][3]: not finite").
nlohmann::json PythonToJson(const nb::handle& object, const char* name);

// A path argument named `name` (its keyword): None -> "", a str, bytes or
// os.PathLike -> its text (os.fsdecode); anything else (a dict, a number)
// raises TypeError naming `name`, never read as the path str(o).
std::string PathArgument(const nb::handle& o, const char* name);
// The same for a required path: None raises TypeError too.
std::string RequiredPathArgument(const nb::handle& o, const char* name);
// The paths of a list argument `name` (each as PathArgument; None refused).
std::vector<std::string> PathListArgument(const std::vector<nb::object>& objects, const char* name);
// An optional number argument: None -> nullopt, an int or float (or a numpy
// scalar) -> its value; anything else (a str, a list) raises TypeError
// naming `name` (nanobind's own cast would raise std::bad_cast).
std::optional<double> OptionalNumberArgument(const nb::handle& o, const char* name);
// What a bad argument is, for a message, never its repr (which can be
// long): "an array of shape (7, 1) and dtype float64", "a list of length
// 3", "a dict".
std::string DescribeArgument(const nb::handle& o);
// rtwin.MJCF_DIR: the folder of the bundled models ($RTWIN_MJCF_DIR or the
// build's mjcf/rtw), the CLI's default.
std::string MjcfDir();

// The geometry a Python argument names: None (the reference geometry), a
// rtwin.Geometry, or a path to a geometry JSON file.
SlaveGeometry GeometryArgument(const nb::handle& object);

void BindKinematics(nb::module_& m);
void BindReplay(nb::module_& m);
void BindTwin(nb::module_& m);
void BindCalibration(nb::module_& m);
void BindTeleop(nb::module_& m);
void BindTeleopTrials(nb::module_& m);
void BindTeleopServe(nb::module_& m);
void BindHaptics(nb::module_& m);
void BindMedia(nb::module_& m);
void BindIndentation(nb::module_& m);

}  // namespace rtw::python

#endif  // RTW_PYTHON_SRC_BINDINGS_H_
