// rtwin.haptics_paradigms, rtwin.haptics_reduce, rtwin.lem_from_fem: the
// haptics tools of thesis chapters 5-6 (haptics/, docs/haptics.md) with
// numpy arrays out. SI units: m, N, s, Pa; state-space matrices as in
// `rtwin haptics reduce` (dz/dt = A z + B u, y = C z + D u + E du/dt; u the
// instrument displacement [x tangential, y normal] in m, y the tissue force on
// the instrument [x, y] in N).
#include <cmath>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>

#include "python/src/bindings.h"
#include "rtwin/experiments/haptics_jobs.h"
#include "rtwin/haptics/lem_from_fem.h"
#include "rtwin/haptics/linear_model.h"
#include "rtwin/haptics/paradigms.h"
#include "rtwin/haptics/reduction.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/output.h"

namespace rtw::python {
namespace {

using haptics::Plane;

nb::ndarray<nb::numpy, double> Matrix(const Eigen::MatrixXd& m) {
  std::vector<double> v(static_cast<std::size_t>(m.size()));
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      v.data(), m.rows(), m.cols()) = m;
  return TakeArray(std::move(v), {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())});
}

Plane PlaneArgument(const std::string& word) {
  if (word == "strain") return Plane::kStrain;
  if (word == "stress") return Plane::kStress;
  throw std::invalid_argument(fmt::format("plane '{}': expected strain or stress", word));
}

nb::dict System(const haptics::TissueLti& g) {
  nb::dict d;
  d["A"] = Matrix(g.A);
  d["B"] = Matrix(g.B);
  d["C"] = Matrix(g.C);
  d["D"] = Matrix(g.D);
  d["E"] = Matrix(g.E);
  d["states"] = g.states();
  return d;
}

nb::dict Paradigms(double model_rate, double haptic_rate, double lpf_cutoff, double offset,
                   double amplitude, double frequency, double duration, double position_quantum,
                   double force_quantum) {
  haptics::ParadigmOptions o;
  o.model_rate_hz = model_rate;
  o.haptic_rate_hz = haptic_rate;
  o.lpf_cutoff_hz = lpf_cutoff;
  o.offset_m = offset;
  o.amplitude_m = amplitude;
  o.frequency_hz = frequency;
  o.duration_s = duration;
  o.position_quantum_m = position_quantum;
  o.force_quantum_n = force_quantum;
  haptics::ValidateParadigmOptions(o);
  haptics::ParadigmRun run;
  {
    nb::gil_scoped_release release;
    run = haptics::RunParadigms(o);
  }
  nb::dict out;
  out["time_s"] = TakeVector(std::move(run.time_s));
  out["position_m"] = TakeVector(std::move(run.position_m));
  out["reference_force_n"] = TakeVector(std::move(run.reference_force_n));
  nb::dict paradigms;
  for (haptics::ParadigmResult& p : run.paradigms) {
    nb::dict d;
    d["force_n"] = TakeVector(std::move(p.force_n));
    d["snr_db"] = p.snr_db;
    d["snr_aligned_db"] = p.snr_aligned_db;
    d["lag_ms"] = p.lag_ms;
    paradigms[p.name.c_str()] = d;
  }
  out["paradigms"] = paradigms;
  return out;
}

// The slab of a Python call (thesis Fig. 6.4), as haptics_reduce takes it.
haptics::SlabOptions SlabArgument(std::tuple<int, int> mesh, double young, double poisson,
                                  const std::string& plane, double width, double thickness,
                                  double density, double damping_time) {
  haptics::SlabOptions o;
  o.nx = std::get<0>(mesh);
  o.ny = std::get<1>(mesh);
  if (o.nx % 2 != 0) {
    throw std::invalid_argument(
        fmt::format("mesh ({}, {}): nx must be even (the instrument is on the top middle node)",
                    o.nx, o.ny));
  }
  o.young_pa = young;
  o.poisson = poisson;
  o.plane = PlaneArgument(plane);
  o.width_m = width;
  o.thickness_m = thickness;
  o.density = density;
  o.damping_time_s = damping_time;
  return o;
}

nb::dict Reduce(std::tuple<int, int> mesh, int order, double tol, double young, double poisson,
                const std::string& plane, double width, double thickness, double density,
                double damping_time) {
  experiments::HapticsReduceOptions o;
  o.slab = SlabArgument(mesh, young, poisson, plane, width, thickness, density, damping_time);
  o.order = order;
  o.tol = tol;
  experiments::HapticsReduceResult r;
  {
    nb::gil_scoped_release release;
    r = experiments::RunHapticsReduce(o);
  }
  const haptics::Reduction& red = r.reduction;
  nb::dict out;
  out["full"] = System(r.full);
  out["reduced"] = System(red.reduced);
  out["full_order"] = r.full.states();
  out["reduced_order"] = red.reduced.states();
  out["hsv"] = TakeVector(std::vector<double>(red.hsv));
  out["hinf_full"] = red.hinf_full;
  out["hinf_error"] = red.hinf_error;
  out["error_bound"] = red.error_bound;
  out["projection"] = Matrix(red.projection);
  out["shapes"] = Matrix(red.shapes);
  out["contact_node"] = r.slab.contact;
  out["nodes"] = r.slab.mesh.num_nodes();
  out["wall_time_s"] = red.wall_time_s;
  out["cpu_time_s"] = red.cpu_time_s;
  out["modal"] = red.modal;  // balanced in modal coordinates (Rayleigh damping)
  return out;
}

nb::dict LemFromFemPy(double young, double poisson, const std::string& plane) {
  const haptics::LemFromFem r = haptics::FitLemToFem(young, poisson, PlaneArgument(plane));
  const auto fit = [](const haptics::LemFit& f) {
    nb::dict d;
    d["k_edge"] = f.k_edge;
    d["k_diag"] = f.k_diag;
    d["rel_error_fro"] = f.rel_error_fro;
    d["rel_error_2"] = f.rel_error_2;
    return d;
  };
  nb::dict out;
  out["young_pa"] = r.young;
  out["poisson"] = r.poisson;
  out["plane"] = plane;
  out["lambda_pa"] = r.lambda;
  out["mu_pa"] = r.mu;
  out["k_edge"] = r.block.k_edge;
  out["k_diag"] = r.block.k_diag;
  out["rel_error_fro"] = r.block.rel_error_fro;
  out["rel_error_2"] = r.block.rel_error_2;
  nb::dict closed;
  closed["k_edge"] = r.k_edge_closed;
  closed["k_diag"] = r.k_diag_closed;
  out["closed_form"] = closed;
  out["block_fit"] = fit(r.block);
  out["full_matrix_fit"] = fit(r.full);
  nb::dict modes;
  modes["fem"] = r.fem_zero_modes;
  modes["lem"] = r.lem_zero_modes;
  out["rigid_body_modes"] = modes;
  out["fem"] = Matrix(r.fem);
  out["lem_edge"] = Matrix(r.lem_edge);
  out["lem_diag"] = Matrix(r.lem_diag);
  return out;
}

nb::dict LocalPy(std::tuple<int, int> mesh, int layers, double young, double poisson,
                 const std::string& plane, double width, double thickness, double density,
                 double damping_time, const nb::handle& out, const Provenance* provenance) {
  experiments::HapticsLocalOptions o;
  o.slab = SlabArgument(mesh, young, poisson, plane, width, thickness, density, damping_time);
  o.layers = layers;
  const std::string dir = PathArgument(out, "out");
  nlohmann::json report;
  {
    nb::gil_scoped_release release;
    const experiments::HapticsLocalResult run = experiments::RunHapticsLocal(o);
    if (!dir.empty()) {
      OutputFolder folder(dir, "haptics local", provenance);
      experiments::WriteHapticsLocal(run, &folder);
      folder.Commit();
    }
    report = run.report;
  }
  return nb::cast<nb::dict>(JsonToPython(report));
}

nb::dict MultiratePy(const std::string& tissue, const std::string& paradigm, double model_rate,
                     int layers, const std::string& local_kind, std::optional<int> order,
                     double rel_tol, int relinearize_every, double duration,
                     double depth, double amplitude, double frequency, double tangential, int cells,
                     int vertices_per_cell, std::tuple<int, int> mesh, double young,
                     double poisson, const std::string& plane, double width, double thickness,
                     double density, double damping_time, const nb::handle& out,
                     const Provenance* provenance) {
  // The CLI's words; a message names the argument.
  experiments::HapticsMultirateOptions a;
  a.tissue = experiments::ParseHapticsTissue(tissue, "tissue");
  a.paradigms = experiments::ParseMultirateParadigms(paradigm, "paradigm");
  a.local_kind = experiments::ParseLocalKind(local_kind, "local_kind");
  a.layers = layers;
  a.order = order.value_or(a.order);
  a.flex_reduced.order = order.value_or(0);
  a.flex_reduced.rel_tol = rel_tol;
  a.flex_reduced.relinearize_every = relinearize_every;
  a.o.model_rate_hz = model_rate;
  a.o.duration_s = duration;
  a.o.depth_m = depth;
  a.o.amplitude_m = amplitude;
  a.o.frequency_hz = frequency;
  a.o.tangential_m = tangential;
  a.pad.cells = cells;
  a.pad.vertices_per_cell = vertices_per_cell;
  experiments::CheckHapticsMultirateOptions(a);
  // The reduced paradigm's settings are only used on 'flex', but a bad value
  // is an error on 'lem' too (the CLI refuses the flags there).
  experiments::CheckFlexReducedJobOptions(a.flex_reduced);
  a.slab = SlabArgument(mesh, young, poisson, plane, width, thickness, density, damping_time);
  const std::string dir = PathArgument(out, "out");
  nlohmann::json report;
  {
    nb::gil_scoped_release release;
    std::unique_ptr<OutputFolder> folder;
    if (!dir.empty()) folder = std::make_unique<OutputFolder>(dir, "haptics multirate", provenance);
    const experiments::HapticsMultirateResult run = experiments::RunHapticsMultirate(a);
    if (folder) {
      experiments::WriteHapticsMultirate(run, folder.get());
      folder->Commit();
    }
    report = run.report;
  }
  return nb::cast<nb::dict>(JsonToPython(report));
}

}  // namespace

// The haptics libraries name their options' fields (haptic_rate_hz,
// slab: width_m); the keywords here drop the unit suffix. An error names the
// keyword the caller typed.
using KeywordNames = std::vector<std::pair<std::string, std::string>>;

std::string RenameFields(std::string message, const KeywordNames& names) {
  for (const auto& [field, keyword] : names) {
    const std::string token = field + ":";
    for (std::size_t at = message.find(token); at != std::string::npos; at = message.find(token, at + 1)) {
      const bool word_start = at == 0 || message[at - 1] == ' ';
      if (word_start) message.replace(at, field.size(), keyword);
    }
  }
  return message;
}

template <typename R, typename... A>
auto WithKeywords(R (*f)(A...), const KeywordNames* names) {
  return [f, names](A... a) -> R {
    try {
      return f(std::forward<A>(a)...);
    } catch (const OptionError& e) {
      throw std::invalid_argument(RenameFields(e.what(), *names));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(RenameFields(e.what(), *names));
    }
  };
}

const KeywordNames kHapticsKeywords = {
    {"model_rate_hz", "model_rate"}, {"haptic_rate_hz", "haptic_rate"}, {"lpf_cutoff_hz", "lpf_cutoff"},
    {"offset_m", "offset"},          {"amplitude_m", "amplitude"},      {"frequency_hz", "frequency"},
    {"duration_s", "duration"},      {"position_quantum_m", "position_quantum"},
    {"force_quantum_n", "force_quantum"}, {"width_m", "width"},         {"thickness_m", "thickness"},
    {"damping_time_s", "damping_time"}, {"young_pa", "young"},          {"depth_m", "depth"},
    {"tangential_m", "tangential"},  {"nx", "mesh[0] (nx)"},       {"ny", "mesh[1] (ny)"}};

void BindHaptics(nb::module_& m) {
  m.def(
      "skin_force",
      [](double x) {
        // The law holds on [0, its singularity); outside it is no force.
        if (!(x >= 0 && x < haptics::SkinSingularity())) {
          throw OptionError("x", fmt::format("must be in [0, {:.5g}) m, the range of the law (got {})",
                                             haptics::SkinSingularity(), x));
        }
        return haptics::SkinForce(x);
      },
      nb::arg("x"),
        "The thigh-skin law of thesis 6.5: force (N) at indentation x (m), valid for 0 <= x < "
        "38.36 mm.");
  const haptics::ParadigmOptions d;
  m.def("haptics_paradigms", WithKeywords(&Paradigms, &kHapticsKeywords), nb::arg("model_rate") = d.model_rate_hz,
        nb::arg("haptic_rate") = d.haptic_rate_hz, nb::arg("lpf_cutoff") = d.lpf_cutoff_hz,
        nb::arg("offset") = d.offset_m, nb::arg("amplitude") = d.amplitude_m,
        nb::arg("frequency") = d.frequency_hz, nb::arg("duration") = d.duration_s,
        nb::arg("position_quantum") = d.position_quantum_m,
        nb::arg("force_quantum") = d.force_quantum_n,
        "The four haptic simulation paradigms of thesis 6.1 on the skin spring (`rtwin haptics "
        "paradigms`): a haptic_rate (Hz) loop whose model is updated at 1 kHz (ideal) or at "
        "model_rate (Hz) with zero-order hold (zoh), a 2nd-order Butterworth low-pass at "
        "lpf_cutoff (Hz; 0: the model rate) after it (lpf), or the local tangent "
        "(local_tangent); stimulus offset + amplitude sin(2 pi frequency t) (m, Hz) for "
        "duration (s); quantisation position_quantum (m) and force_quantum (N). Returns "
        "{time_s, position_m, reference_force_n: (n,) arrays, paradigms: {name: {force_n (n,) "
        "N, snr_db, snr_aligned_db (dB), lag_ms}}}. Bad options raise ValueError naming the "
        "field.");
  const haptics::SlabOptions s;
  m.def("haptics_reduce", WithKeywords(&Reduce, &kHapticsKeywords), nb::arg("mesh") = std::make_tuple(s.nx, s.ny),
        nb::arg("order") = 0, nb::arg("tol") = 1e-6, nb::arg("young") = s.young_pa,
        nb::arg("poisson") = s.poisson, nb::arg("plane") = "strain",
        nb::arg("width") = s.width_m, nb::arg("thickness") = s.thickness_m,
        nb::arg("density") = s.density, nb::arg("damping_time") = s.damping_time_s,
        "Balanced truncation of the linearised tissue slab of thesis Fig. 6.4 (`rtwin haptics "
        "reduce`): a (nx, ny)-element lumped element mesh (nx even; bottom, left and right "
        "edges fixed, the instrument on the top middle node), young (Pa), poisson, plane "
        "('strain' or 'stress'), width and thickness (m), density (kg/m^3), dampers b = "
        "damping_time (s) x k. order > 0: that order; 0: the smallest whose bound 2 sum(tail "
        "HSV) <= tol ||G||inf. Returns {full, reduced: {A, B, C, D, E numpy arrays, states}, "
        "full_order, reduced_order, hsv (descending), hinf_full, hinf_error, error_bound "
        "(N/m; norms of the proper part), projection (order x n), shapes (n x order), "
        "contact_node, nodes, wall_time_s, cpu_time_s, modal (balanced in modal coordinates)}. The "
        "GIL is released.");
  m.def("lem_from_fem", &LemFromFemPy, nb::arg("young"), nb::arg("poisson"),
        nb::arg("plane") = "strain",
        "Spring constants of the square LEM element fitted to the bilinear FEM element "
        "(thesis 5.5, `rtwin tissue lem-from-fem --json` plus the matrices): young (Pa), "
        "poisson, plane ('strain' or 'stress'). Returns k_edge, k_diag (N/m per unit "
        "thickness), rel_error_fro, rel_error_2, lambda_pa, mu_pa, closed_form, block_fit, "
        "full_matrix_fit, rigid_body_modes, and the 8 x 8 element stiffness matrices fem, "
        "lem_edge, lem_diag (unit square, unit thickness).");
  m.def("haptics_local", WithKeywords(&LocalPy, &kHapticsKeywords), nb::arg("mesh") = std::make_tuple(s.nx, s.ny),
        nb::arg("layers") = 1, nb::arg("young") = s.young_pa, nb::arg("poisson") = s.poisson,
        nb::arg("plane") = "strain", nb::arg("width") = s.width_m,
        nb::arg("thickness") = s.thickness_m, nb::arg("density") = s.density,
        nb::arg("damping_time") = s.damping_time_s, nb::arg("out") = nb::none(), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
        "The local models of thesis 6.4 (`rtwin haptics local`): the nodes within `layers` "
        "(1-20) of the instrument on the slab of haptics_reduce (same slab arguments: mesh "
        "(nx, ny), young Pa, poisson, plane, width and thickness m, density kg/m^3, "
        "damping_time s), with the rest held (local_fixed, Fig. 6.8) or its connections "
        "scaled (local_scaled, Fig. 6.10), against the full slab and a balanced truncation of "
        "the same order. Returns the dict of the CLI's report.json: per model states, "
        "dc_gain_normal_n_per_m (N/m), dc_gain_ratio, max_rel_error_10_1000hz, "
        "max_rel_error_all, hinf_error (N/m); full, slab, chain (Fig. 6.15), block_scaling "
        "(Fig. 6.16). With out= (a folder) writes the CLI's bode.json, chain_bode.json, "
        "scaling.json, local_fixed.json, local_scaled.json and report.json as one set (no "
        "plots). Bad options raise ValueError naming the argument. The GIL is released.");
  const haptics::MultirateOptions mo;
  const experiments::HapticsMultirateOptions mc;
  m.def("haptics_multirate", WithKeywords(&MultiratePy, &kHapticsKeywords), nb::arg("tissue") = "lem",
        nb::arg("paradigm") = "all", nb::arg("model_rate") = mo.model_rate_hz,
        nb::arg("layers") = mc.layers, nb::arg("local_kind") = "fixed",
        nb::arg("order") = nb::none(), nb::arg("rel_tol") = mc.flex_reduced.rel_tol,
        nb::arg("relinearize_every") = mc.flex_reduced.relinearize_every, nb::arg("duration") = mo.duration_s,
        nb::arg("depth") = mo.depth_m, nb::arg("amplitude") = mo.amplitude_m,
        nb::arg("frequency") = mo.frequency_hz, nb::arg("tangential") = mo.tangential_m,
        nb::arg("cells") = mc.pad.cells, nb::arg("vertices_per_cell") = mc.pad.vertices_per_cell,
        nb::arg("mesh") = std::make_tuple(s.nx, s.ny), nb::arg("young") = s.young_pa,
        nb::arg("poisson") = s.poisson, nb::arg("plane") = "strain",
        nb::arg("width") = s.width_m, nb::arg("thickness") = s.thickness_m,
        nb::arg("density") = s.density, nb::arg("damping_time") = s.damping_time_s,
        nb::arg("out") = nb::none(), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
        "The multirate haptic loop of thesis 6.5 (`rtwin haptics multirate`): a 1 kHz haptic "
        "loop over a full model updated at model_rate (Hz), with the intersample paradigm "
        "`paradigm` (zoh, lpf, local, reduced or all; reduced: a balanced model of `order`, "
        "default 20 on 'lem'; local: `layers` and local_kind 'fixed' or 'scaled'), against the "
        "full model stepped at 1 kHz. tissue 'lem': the nonlinear lumped element slab (slab "
        "arguments as haptics_reduce); 'flex': the twin's MuJoCo flex pad (cells, "
        "vertices_per_cell; reduced: the 1 kHz pad linearised by mjd_transitionFD every "
        "relinearize_every updates, 0: once, and reduced to `order` or, by default, the "
        "smallest order within rel_tol). Stimulus: indentation (depth + amplitude sin 2 pi frequency t) m, "
        "tangential sin(2 pi 0.7 frequency t) m, for duration s. Returns the dict of the CLI's "
        "report.json: per paradigm snr_db, lag_ms (normal force), snr_tangential_db, "
        "lag_tangential_ms, intersample_states, full_updates and mean_* step times (s; timings). "
        "With out= (a folder) writes the CLI's trace.json and report.json as one set (no plot). "
        "Bad options raise ValueError naming the argument (the CLI's message with the argument "
        "for the flag). The GIL is released.");
}

}  // namespace rtw::python
