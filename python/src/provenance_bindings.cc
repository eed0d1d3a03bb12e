// rtwin._rtwin.Provenance: the Python side of src/base/provenance.h. rtwin's
// wrappers (python/rtwin/__init__.py, rtwin.batch.output_set) build one for
// each call that writes an output set and pass it to the function (its
// `provenance` keyword) or to OutputFolder, so its reports carry the call,
// the inputs' SHA-256 and the seeds as the CLI's do.
#include <nanobind/stl/vector.h>

#include "python/src/bindings.h"
#include "rtwin/src/base/provenance.h"

namespace rtw::python {

void BindProvenance(nb::module_& m) {
  nb::class_<Provenance>(m, "Provenance",
                         "What made an output set (docs/formats.md, 'Provenance'): the "
                         "command, the start time (now), each input file or folder's files "
                         "with size and SHA-256, the seeds. Given as `provenance` to a "
                         "function or an OutputFolder, it goes into the JSON reports they "
                         "write.")
      .def(
          "__init__",
          [](Provenance* self, std::vector<std::string> command, const std::vector<std::string>& inputs,
             const nb::handle& seeds) {
            Provenance p;
            p.command = std::move(command);
            p.started_utc = UtcNowIso8601();
            for (const std::string& path : inputs) AddProvenanceInput(&p, path);
            if (!seeds.is_none()) p.seeds = PythonToJson(seeds, "seeds");
            if (!p.seeds.is_object()) throw std::invalid_argument("seeds: must be a dict (name -> seed)");
            new (self) Provenance(std::move(p));
          },
          nb::arg("command"), nb::arg("inputs") = std::vector<std::string>(), nb::arg("seeds").none() = nb::none())
      .def_prop_ro("json", [](const Provenance& p) { return JsonToPython(ProvenanceJson(p)); },
                   "The provenance block, as a dict.");
  m.attr("RTWIN_GIT_DESCRIBE") = GitDescribe();
}

}  // namespace rtw::python
