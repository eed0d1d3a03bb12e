// rtwin._rtwin.ProvenanceScope: the Python side of src/base/provenance.h.
// rtwin's wrappers (python/rtwin/__init__.py, rtwin.batch.output_set) hold
// one around each call that writes an output set, so its reports carry the
// call, the inputs' SHA-256 and the seeds as the CLI's do.
#include <memory>

#include <nanobind/stl/vector.h>

#include "python/src/bindings.h"
#include "rtwin/src/base/provenance.h"

namespace rtw::python {
namespace {

class PyProvenanceScope {
 public:
  PyProvenanceScope(std::vector<std::string> command, const std::vector<std::string>& inputs,
                    const nb::handle& seeds) {
    p_.command = std::move(command);
    p_.started_utc = UtcNowIso8601();
    for (const std::string& path : inputs) AddProvenanceInput(&p_, path);
    if (!seeds.is_none()) p_.seeds = PythonToJson(seeds, "seeds");
    if (!p_.seeds.is_object()) throw std::invalid_argument("seeds: must be a dict (name -> seed)");
  }
  void Enter() {
    if (scope_) throw std::logic_error("ProvenanceScope entered twice");
    scope_ = std::make_unique<ProvenanceScope>(p_);
  }
  void Exit() { scope_.reset(); }
  nlohmann::json Json() const { return ProvenanceJson(p_); }

 private:
  Provenance p_;
  std::unique_ptr<ProvenanceScope> scope_;
};

}  // namespace

void BindProvenance(nb::module_& m) {
  nb::class_<PyProvenanceScope>(m, "ProvenanceScope",
                                "Context manager: while held (on this thread), every output set "
                                "rtwin commits puts this provenance into its JSON reports "
                                "(docs/formats.md, 'Provenance').")
      .def(nb::init<std::vector<std::string>, const std::vector<std::string>&, nb::handle>(),
           nb::arg("command"), nb::arg("inputs") = std::vector<std::string>(),
           nb::arg("seeds").none() = nb::none())
      .def("__enter__", [](PyProvenanceScope& s) -> PyProvenanceScope& { s.Enter(); return s; },
           nb::rv_policy::reference)
      .def("__exit__", [](PyProvenanceScope& s, nb::args) { s.Exit(); })
      .def_prop_ro("json", [](const PyProvenanceScope& s) { return JsonToPython(s.Json()); },
                   "The provenance block, as a dict.");
  m.attr("RTWIN_GIT_DESCRIBE") = GitDescribe();
}

}  // namespace rtw::python
