// rtwin.TeleopModel, rtwin.teleop_evaluate, rtwin.teleop_design,
// rtwin.teleop_alpha_curve: the 1-DOF bilateral teleoperation design of
// thesis chapter 4 (teleop/, docs/teleop.md) with the results of `rtwin
// teleop evaluate --json`, `design` and `alpha-curve` as dicts. Units as the
// teleop library: SI (gains kp N/m, kd N s/m, kf and alpha unitless).
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

#include <fmt/format.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include "python/src/bindings.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/parallel.h"
#include "rtwin/teleop/design.h"
#include "rtwin/teleop/kalman_compare.h"
#include "rtwin/teleop/model.h"
#include "rtwin/teleop/two_port.h"

namespace rtw::python {
namespace {

using teleop::Architecture;

Architecture ArchArgument(const std::string& word) {
  const std::optional<Architecture> a = teleop::ParseArchitecture(word);
  if (!a) {
    throw std::invalid_argument(
        fmt::format("arch '{}': unknown architecture (perr, kff, pff)", word));
  }
  return *a;
}

// alpha of an architecture: PERR 0, KFF 1, P+FF the given blend (required).
double AlphaArgument(Architecture arch, std::optional<double> alpha) {
  if (arch != Architecture::kPff) {
    if (alpha) throw std::invalid_argument("alpha: only with arch 'pff'");
    return arch == Architecture::kKff ? 1.0 : 0.0;
  }
  if (!alpha) throw std::invalid_argument("alpha: required with arch 'pff'");
  if (!std::isfinite(*alpha) || *alpha < 0.0 || *alpha > 1.0) {
    throw std::invalid_argument(fmt::format("alpha: must be in [0, 1] (got {})", *alpha));
  }
  return *alpha;
}

// How an error names the model argument (teleop::AnalyseModel): the file
// of a path, "model" for a dict or a TeleopModel, nothing for the default.
std::string ModelSource(const nb::handle& object) {
  if (object.is_none()) return "";
  if (nb::isinstance<nb::str>(object) || nb::hasattr(object, "__fspath__")) return PathArgument(object, "model");
  return "model";
}

}  // namespace

teleop::Model TeleopModelArgument(const nb::handle& object) {
  if (object.is_none()) return teleop::PhantomModel();
  if (nb::isinstance<teleop::Model>(object)) return nb::cast<teleop::Model>(object);
  if (nb::isinstance<nb::dict>(object)) {
    return teleop::ModelFromJson(PythonToJson(object, "model"), "(python teleop model)");
  }
  if (nb::isinstance<nb::str>(object) || nb::hasattr(object, "__fspath__")) {
    return teleop::LoadModel(PathArgument(object, "model"));
  }
  throw std::invalid_argument(
      "model: expected None (the Phantom 1.5 model), a rtwin.TeleopModel, a dict or a path to "
      "a teleop model JSON file");
}

void BindTeleop(nb::module_& m) {
  nb::class_<teleop::Model>(
      m, "TeleopModel",
      "The 1-DOF teleoperator model of thesis ch. 4 (spec teleop.md), SI: master and slave axes "
      "(M kg, B N s/m, K N/m), nominal environment and operator impedances, weights, "
      "Kalman sensor parameters and the design search box. Same JSON as the teleop model "
      "files of docs/formats.md: a dict or file with \"units\": \"SI\", or the thesis's "
      "\"N, mm, s\" (also when \"units\" is missing), converted to SI.")
      .def_static("phantom", &teleop::PhantomModel,
                  "The spec's Phantom 1.5 model (thesis 4.47-4.54, 4.56-4.67), the default.")
      .def_static(
          "load",
          [](const nb::object& path) {
            return teleop::LoadModel(RequiredPathArgument(path, "path"));
          },
          nb::arg("path"),
          "Reads a teleop model JSON file: every field optional (missing ones keep the Phantom "
          "default), unknown or wrong fields are errors naming the file and the field.")
      .def_static(
          "from_json",
          [](const nb::handle& json, const std::string& source) {
            return teleop::ModelFromJson(PythonToJson(json, "json"), source);
          },
          nb::arg("json"), nb::arg("source") = "(python teleop model)",
          "A model from its JSON object (a dict); errors name `source` and the field.")
      .def(
          "to_json", [](const teleop::Model& mo) { return JsonToPython(teleop::ModelToJson(mo)); },
          "The model as the dict of an SI model file (\"units\": \"SI\").")
      .def_prop_ro("name", [](const teleop::Model& mo) { return mo.name; })
      .def("__copy__", [](const teleop::Model& mo) { return mo; })
      .def("__deepcopy__", [](const teleop::Model& mo, nb::handle) { return mo; },
           nb::arg("memo"))
      .def("__getstate__",
           [](const teleop::Model& mo) { return teleop::ModelToJson(mo).dump(); })
      .def("__setstate__", [](teleop::Model& mo, const std::string& text) {
        new (&mo) teleop::Model(teleop::ModelFromJson(nlohmann::json::parse(text), "(pickle)"));
      });

  m.def(
      "teleop_kalman",
      [](const nb::handle& model) {
        const teleop::Model mo = TeleopModelArgument(model);
        const std::string source = ModelSource(model);
        nlohmann::json j;
        {
          nb::gil_scoped_release release;
          j = teleop::AnalyseModel(source, [&] { return teleop::KalmanReport(mo); });
        }
        return JsonToPython(j);
      },
      nb::arg("model") = nb::none(),
      "The Kalman-filter comparison of the eight sensor schemes of thesis 4.4.2, the dict of "
      "`rtwin teleop kalman`'s kalman.json: configs {name: norm_mm, slave_norm_mm, "
      "master_norm_mm (spectral norms of the steady a-posteriori covariance P+ with lengths in "
      "mm: mm^2, (mm/s)^2, N^2, the thesis's measure), diag (P+ of x_s m^2, v_s (m/s)^2, F_env "
      "N^2, x_m m^2, v_m (m/s)^2, F_hop N^2; diag_units lists them), filter_states}, order (the thesis table's), "
      "ranking (smallest norm_mm first), model. Names read master/slave, e.g. "
      "'pos+acc+F/pos'. model: None (Phantom 1.5), a TeleopModel, a dict or a path. The GIL "
      "is released.");
  m.def(
      "teleop_evaluate",
      [](const std::string& arch, double kp, double kd, double kf, std::optional<double> alpha,
         const nb::handle& model) {
        const Architecture a = ArchArgument(arch);
        const teleop::Gains g{kp, kd, kf, AlphaArgument(a, alpha)};
        teleop::ValidateGains(g);
        const teleop::Model mo = TeleopModelArgument(model);
        const std::string source = ModelSource(model);
        nlohmann::json j;
        {
          nb::gil_scoped_release release;
          j = teleop::AnalyseModel(source, [&] { return teleop::EvaluationJson(mo, a, g); });
        }
        return JsonToPython(j);
      },
      nb::arg("arch"), nb::arg("kp"), nb::arg("kd"), nb::arg("kf"), nb::arg("alpha") = nb::none(),
      nb::arg("model") = nb::none(),
      "The measures of one controller, the dict `rtwin teleop evaluate --json` prints: "
      "nominally_stable, robust_stability ||W_u T||inf (<= 1: robustly stable; None when not "
      "nominally stable), tracking ||S W_p||inf (<= 1 tracks), fidelity_nominal and "
      "fidelity_worst (||W_s dZt/dZe||_2 at Z_e^ and the least over the fidelity set), "
      "fidelity_worst_K (N/m), feasible, violation, arch, alpha, gains (SI), units ('SI'), "
      "bounds_check. arch: 'perr', 'kff' or 'pff'; kp N/m, kd N s/m, kf (-); alpha in [0, 1] only for 'pff' "
      "(PERR is 0, KFF 1). model: None (Phantom 1.5), a TeleopModel, a dict or a path. The "
      "GIL is released.");

  m.def(
      "teleop_design",
      [](const std::string& arch, std::optional<double> alpha, const nb::handle& model,
         int kp_points, int kd_points, int starts, int local_iterations) {
        const Architecture a = ArchArgument(arch);
        const double al = a == Architecture::kPff ? AlphaArgument(a, alpha.value_or(0.5))
                                                  : AlphaArgument(a, alpha);
        // The search evaluates kp_points x kd_points grid points and
        // starts x local_iterations Nelder-Mead steps: each bounded.
        const auto bounded = [](const char* name, int v, int lo, int hi) {
          if (v < lo || v > hi) throw OptionError(name, fmt::format("must be in [{}, {}] (got {})", lo, hi, v));
        };
        bounded("kp_points", kp_points, 2, 100);
        bounded("kd_points", kd_points, 2, 100);
        bounded("starts", starts, 1, 100);
        bounded("local_iterations", local_iterations, 0, 10000);
        const teleop::Model mo = TeleopModelArgument(model);
        const std::string source = ModelSource(model);
        teleop::DesignOptions o;
        o.kp_points = kp_points;
        o.kd_points = kd_points;
        o.starts = starts;
        o.local_iterations = local_iterations;
        nlohmann::json j;
        {
          nb::gil_scoped_release release;
          j = teleop::AnalyseModel(source, [&] { return teleop::DesignJson(teleop::Design(mo, a, al, o)); });
        }
        return JsonToPython(j);
      },
      nb::arg("arch"), nb::arg("alpha") = nb::none(), nb::arg("model") = nb::none(),
      nb::arg("kp_points") = 14, nb::arg("kd_points") = 10, nb::arg("starts") = 3,
      nb::arg("local_iterations") = 60,
      "The gain search of thesis 4.19 (`rtwin teleop design`, one architecture): maximise the "
      "worst-case fidelity subject to ||W_u T||inf <= 1 and ||S W_p||inf <= 1 over a log grid "
      "of kp_points x kd_points over the model's kp and kd ranges, refined by Nelder-Mead from `starts` "
      "grid points. alpha: the P+FF blend (default 0.5; only for 'pff'). Returns the design "
      "dict of design.json (measures, arch, alpha, gains kp N/m, kd N s/m, kf; units 'SI', "
      "evaluations, seconds; a note when "
      "no feasible gains exist). The GIL is released.");

  m.def(
      "teleop_alpha_curve",
      [](int points, int threads, const nb::handle& model) {
        if (points < 2 || points > 1001) {
          throw std::invalid_argument("points: must be in [2, 1001]");
        }
        if (threads < 0) throw std::invalid_argument("threads: must be >= 0 (0: all cores)");
        const teleop::Model mo = TeleopModelArgument(model);
        const std::string source = ModelSource(model);
        nlohmann::json j;
        {
          nb::gil_scoped_release release;
          j = teleop::AnalyseModel(source, [&] {
            return teleop::AlphaCurveJson(
                teleop::ComputeAlphaCurve(mo, points, threads > 0 ? threads : HardwareJobs()));
          });
        }
        j["model"] = mo.name;
        return JsonToPython(j);
      },
      nb::arg("points") = 11, nb::arg("threads") = 0, nb::arg("model") = nb::none(),
      "Best P+FF worst-case fidelity against the blend alpha (thesis 4.20, `rtwin teleop "
      "alpha-curve`): `points` values of alpha evenly on [0, 1], one design each, on `threads` "
      "threads (0: all cores). Returns the dict of alpha_curve.json without its timing "
      "fields: units (each number's unit by path: gains N/m, N s/m, 1; fidelity s^-1/2), points [{alpha, fidelity_worst, gains (SI), feasible, robust_stability, tracking, "
      "seconds}], maximum {alpha, fidelity_worst}, case ('perr_end', 'kff_end', "
      "'interior'), model. The GIL is released.");
}

}  // namespace rtw::python
