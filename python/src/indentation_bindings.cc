// rtwin.indent: `rtwin model indent` (experiments/indentation.h) through the
// same library call as the CLI: a rigid sphere pressed into the scene's
// tissue, the force-indentation curve against the bonded elastic layer; with
// out=, the CLI's indentation.csv and indentation.json (no plot).
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "python/src/bindings.h"
#include "rtwin/experiments/indentation.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/output.h"

namespace rtw::python {

void BindIndentation(nb::module_& m) {
  const experiments::IndentationOptions kd;
  m.def(
      "indent",
      [](const nb::handle& scene, double radius, double max_depth, double speed,
         const std::vector<double>& at, const nb::handle& out, const Provenance* provenance) {
        experiments::IndentationOptions o;
        o.radius = radius;
        o.max_depth = max_depth;
        o.speed = speed;
        if (at.size() != 2) {
          throw OptionError("at", "expected two values x, y (m) in the target frame");
        }
        o.at = Eigen::Vector2d(at[0], at[1]);
        const std::string scene_path =
            scene.is_none() ? MjcfDir() + "/scene.xml" : PathArgument(scene, "scene");
        const std::string dir = PathArgument(out, "out");
        experiments::IndentationResult r;
        {
          nb::gil_scoped_release release;
          std::unique_ptr<OutputFolder> folder;
          if (!dir.empty()) folder = std::make_unique<OutputFolder>(dir, "rtwin model indent", provenance);
          r = experiments::MeasureIndentation(scene_path, o);
          if (folder) {
            experiments::WriteIndentationFiles(r, folder.get());
            folder->Commit();
          }
        }
        std::vector<double> depth, force, bonded, hertz;
        for (const experiments::IndentationSample& s : r.curve) {
          depth.push_back(s.depth);
          force.push_back(s.force);
          bonded.push_back(s.analytic);
          hertz.push_back(s.hertz);
        }
        nb::dict curve;
        curve["depth"] = TakeVector(std::move(depth));
        curve["force"] = TakeVector(std::move(force));
        curve["bonded_layer"] = TakeVector(std::move(bonded));
        curve["hertz"] = TakeVector(std::move(hertz));
        nb::dict report = nb::cast<nb::dict>(JsonToPython(experiments::IndentationReport(r)));
        report["curve"] = curve;
        return report;
      },
      nb::arg("scene") = nb::none(), nb::arg("radius") = kd.radius,
      nb::arg("max_depth") = kd.max_depth, nb::arg("speed") = kd.speed,
      nb::arg("at") = std::vector<double>{0.0, 0.0}, nb::arg("out") = nb::none(), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
      "`rtwin model indent`: presses a rigid frictionless sphere of radius (m) into the "
      "scene's tissue (flex 'pad' at the target, or a palpation scene's 'gel' at gel_top; "
      "None: MJCF_DIR/scene.xml) at speed (m/s) down to max_depth (m), at at = (x, y) (m) in "
      "the target frame. Returns indentation.json of the CLI as a dict (m, N, Pa: material, "
      "table against the bonded layer, monotone, steps, seconds) with 'curve': numpy arrays "
      "depth, force, bonded_layer, hertz (every step). out= (a folder) writes the CLI's "
      "indentation.csv and indentation.json as one set (no plot). Bad options raise ValueError "
      "naming the argument and write nothing. The GIL is released.");
}

}  // namespace rtw::python
