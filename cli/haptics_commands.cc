#include "cli/haptics_commands.h"

#include <unistd.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "rtwin/haptics/lem_from_fem.h"
#include "rtwin/haptics/linear_model.h"
#include "rtwin/haptics/local_model.h"
#include "rtwin/experiments/flex_tissue.h"
#include "rtwin/experiments/haptics_jobs.h"
#include "rtwin/haptics/multirate.h"
#include "rtwin/haptics/paradigms.h"
#include "rtwin/haptics/reduction.h"
#include "rtwin/experiments/teleop_multirate.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/output.h"

namespace rtw::cli {
namespace {

using haptics::TissueLti;
using json = nlohmann::json;

// --- output helpers ----------------------------------------------------------


// Runs scripts/plot_haptics.py KIND DATA PNG through the shared runner, both
// files of `out` (PNG is committed with the set); true on success, otherwise
// warns on stderr and removes what the script left (a plot is extra).
bool Plot(OutputFolder* out, const std::string& kind, const std::string& data, const std::string& png) {
  const std::string path = out->File(png);
  std::string why;
  if (!RunPlotScript(PlotPython(), ScriptPath("plot_haptics.py"), {kind, out->File(data), path}, &why)) {
    std::filesystem::remove(path);
    std::fprintf(stderr, "rtwin: warning: plot %s skipped: %s\n",
                 (std::filesystem::path(out->path()) / png).string().c_str(), why.c_str());
    return false;
  }
  return true;
}

// "NXxNY" -> (nx, ny).
void ParseMesh(const std::string& s, haptics::SlabOptions* o) {
  int nx = 0, ny = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &nx, &x, &ny, &extra) != 3 || (x != 'x' && x != 'X')) {
    throw std::invalid_argument(fmt::format("--mesh '{}': expected NXxNY elements, e.g. 12x12", s));
  }
  if (nx < 2 || nx > 60 || ny < 1 || ny > 60 || nx % 2 != 0) {
    throw std::invalid_argument(fmt::format("--mesh '{}': NX even in [2, 60], NY in [1, 60]", s));
  }
  o->nx = nx;
  o->ny = ny;
}

struct SlabArgs {
  std::string mesh = "12x12";
  haptics::SlabOptions slab;
  std::string plane = "strain";
};

void AddSlabOptions(CLI::App* cmd, SlabArgs* a) {
  cmd->add_option("--mesh", a->mesh, "Elements NXxNY of the tissue slab (thesis Fig. 6.4: 12x12), NX in [2, 200], NY in [1, 200]: "
                  "the slab's dense matrices' memory")
      ->capture_default_str();
  cmd->add_option("--young", a->slab.young_pa, "Young's modulus (Pa), in [1, 1e9]")->capture_default_str();
  cmd->add_option("--poisson", a->slab.poisson, "Poisson's ratio, in (-1, 0.5) (plane stress: (-1, 0.5])")->capture_default_str();
  cmd->add_option("--plane", a->plane, "strain | stress")->check(CLI::IsMember({"strain", "stress"}))
      ->capture_default_str();
  cmd->add_option("--width", a->slab.width_m, "Slab width (m), in [0.001, 1]; square elements")->capture_default_str();
  cmd->add_option("--thickness", a->slab.thickness_m, "Slab thickness (m), in [0.0001, 1]")->capture_default_str();
  cmd->add_option("--density", a->slab.density, "Density (kg/m^3), in [1, 1e5]")->capture_default_str();
  cmd->add_option("--damping-time", a->slab.damping_time_s, "Damper b = tau k of every spring (s), in [0, 1] (reduce: > 0)")
      ->capture_default_str();
}

// The slab options of the flags (--mesh and --plane parsed).
haptics::SlabOptions SlabOptionsOf(SlabArgs* a) {
  ParseMesh(a->mesh, &a->slab);
  a->slab.plane = a->plane == "stress" ? haptics::Plane::kStress : haptics::Plane::kStrain;
  return a->slab;
}


// --- tissue lem-from-fem ------------------------------------------------------

void AddLemFromFem(CLI::App* tissue) {
  struct Args {
    double young = NAN, poisson = NAN;
    std::string plane = "strain";
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = tissue->add_subcommand(
      "lem-from-fem", "Spring constants of the square LEM element fitted to the bilinear FEM element (thesis 5.5)");
  cmd->add_option("--young", a->young, "Young's modulus E (Pa), > 0")->required();
  cmd->add_option("--poisson", a->poisson, "Poisson's ratio nu, in (-1, 0.5) (plane stress: (-1, 0.5])")->required();
  cmd->add_option("--plane", a->plane, "strain | stress")->check(CLI::IsMember({"strain", "stress"}))
      ->capture_default_str();
  cmd->add_flag("--json", a->json, "JSON on stdout");
  cmd->callback([a] {
    const haptics::Plane plane = a->plane == "stress" ? haptics::Plane::kStress : haptics::Plane::kStrain;
    haptics::LemFromFem r;
    try {
      r = haptics::FitLemToFem(a->young, a->poisson, plane);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("--{}", e.what()));
    }
    auto fit = [](const haptics::LemFit& f) {
      return json{{"k_edge", f.k_edge}, {"k_diag", f.k_diag}, {"rel_error_fro", f.rel_error_fro},
                  {"rel_error_2", f.rel_error_2}};
    };
    json j = {{"young_pa", r.young},
              {"poisson", r.poisson},
              {"plane", a->plane},
              {"lambda_pa", r.lambda},
              {"mu_pa", r.mu},
              {"units", "k in N/m per unit thickness (N/m^2); element of any side (square)"},
              {"k_edge", r.block.k_edge},
              {"k_diag", r.block.k_diag},
              {"rel_error_fro", r.block.rel_error_fro},
              {"rel_error_2", r.block.rel_error_2},
              {"closed_form", {{"k_edge", r.k_edge_closed}, {"k_diag", r.k_diag_closed},
                               {"formula", "k_edge = lambda/3 + mu/2, k_diag = 5 lambda/12 + 3 mu/4"}}},
              {"block_fit", fit(r.block)},
              {"full_matrix_fit", fit(r.full)},
              {"rigid_body_modes", {{"fem", r.fem_zero_modes}, {"lem", r.lem_zero_modes}}}};
    if (a->json) {
      std::printf("%s\n", j.dump(1).c_str());
      return;
    }
    std::printf("LEM element from the bilinear FEM element (plane %s, E = %g Pa, nu = %g)\n", a->plane.c_str(),
                r.young, r.poisson);
    std::printf("  Lame constants in D: lambda = %.6g Pa, mu = %.6g Pa\n", r.lambda, r.mu);
    std::printf("  k_edge = %.6g N/m per unit thickness   (lambda/3 + mu/2 = %.6g)\n", r.block.k_edge, r.k_edge_closed);
    std::printf("  k_diag = %.6g N/m per unit thickness   (5 lambda/12 + 3 mu/4 = %.6g)\n", r.block.k_diag,
                r.k_diag_closed);
    std::printf("  match of the element stiffness: ||R - K||/||R|| = %.4f (Frobenius), %.4f (2-norm)\n",
                r.block.rel_error_fro, r.block.rel_error_2);
    std::printf("  whole-matrix least squares: k_edge = %.6g, k_diag = %.6g, errors %.4f (F), %.4f (2)\n",
                r.full.k_edge, r.full.k_diag, r.full.rel_error_fro, r.full.rel_error_2);
    std::printf("  rigid-body (zero-energy) modes: FEM %d, LEM %d\n", r.fem_zero_modes, r.lem_zero_modes);
  });
}

// --- haptics paradigms ---------------------------------------------------------

void AddParadigms(CLI::App* haptics_cmd, const Provenance* provenance) {
  struct Args {
    haptics::ParadigmOptions o;
    std::string out;
    bool sweep = false, no_plots = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = haptics_cmd->add_subcommand(
      "paradigms", "The four haptic simulation paradigms of thesis 6.1 on the skin spring: SNR and lag");
  cmd->add_option("--model-rate", a->o.model_rate_hz, "Slow model update rate (Hz), in (0, --haptic-rate]")->capture_default_str();
  cmd->add_option("--haptic-rate", a->o.haptic_rate_hz, "Haptic loop rate (Hz), in (0, 10000]; --duration x rate <= 1e6 samples")->capture_default_str();
  cmd->add_option("--lpf-cutoff", a->o.lpf_cutoff_hz, "Low-pass cutoff (Hz), in [0, --haptic-rate / 2); 0: the model rate")
      ->capture_default_str();
  cmd->add_option("--offset", a->o.offset_m, "Stimulus mean indentation (m), > --amplitude, and --offset + --amplitude < 0.0345 (90% of the "
                  "skin law's singular indentation)")->capture_default_str();
  cmd->add_option("--amplitude", a->o.amplitude_m, "Stimulus amplitude (m), in [0, --offset)")->capture_default_str();
  cmd->add_option("--frequency", a->o.frequency_hz, "Stimulus frequency (Hz), > 0")->capture_default_str();
  cmd->add_option("--duration", a->o.duration_s, "Duration (s); x --haptic-rate at most 1e6 samples")->capture_default_str();
  cmd->add_option("--position-quantum", a->o.position_quantum_m, "Position quantisation (m), in [0, 0.01]")
      ->capture_default_str();
  cmd->add_option("--force-quantum", a->o.force_quantum_n, "Force quantisation (N), in [0, 10]")->capture_default_str();
  cmd->add_flag("--sweep", a->sweep, "Also sweep the model rate and plot SNR against it");
  cmd->add_flag("--no-plots", a->no_plots, "Do not run scripts/plot_haptics.py");
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->callback([a, provenance] {
    experiments::HapticsParadigmsOptions po;
    po.o = a->o;
    po.sweep = a->sweep;
    OutputFolder out(a->out, "haptics paradigms", provenance);  // a bad --out fails before the run
    const experiments::HapticsParadigmsResult r = experiments::RunHapticsParadigms(po);
    const haptics::ParadigmRun& run = r.run;
    const auto& o = a->o;
    experiments::WriteHapticsParadigms(r, &out);
    if (!a->no_plots) {
      Plot(&out, "paradigms", "trace.json", "paradigms.png");
      if (a->sweep) Plot(&out, "sweep", "sweep.json", "sweep.png");
    }
    out.Commit();
    std::printf("paradigm        SNR (dB)   SNR aligned (dB)   lag (ms)   [model %g Hz, haptic %g Hz]\n",
                o.model_rate_hz, o.haptic_rate_hz);
    for (const auto& p : run.paradigms) {
      std::printf("%-14s %9.2f %18.2f %10.2f\n", p.name.c_str(), p.snr_db, p.snr_aligned_db, p.lag_ms);
    }
    std::printf("wrote %s\n", (std::filesystem::path(a->out) / "report.json").string().c_str());
  });
}

// --- haptics reduce ---------------------------------------------------------------

void AddReduce(CLI::App* haptics_cmd, const Provenance* provenance) {
  struct Args {
    SlabArgs slab;
    int order = 0;
    double tol = 1e-6;
    std::string out;
    bool no_plots = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = haptics_cmd->add_subcommand(
      "reduce", "Balanced truncation of the linearised tissue slab (thesis 6.3, Figs. 6.5, 6.6)");
  AddSlabOptions(cmd, &a->slab);
  cmd->add_option("--order", a->order, "Reduced order in [0, 10000]; 0: smallest with error bound <= --tol x ||G||inf")
      ->check(CLI::Range(0, 10000))
      ->capture_default_str();
  cmd->add_option("--tol", a->tol, "Relative error bound for the automatic order")->check(PositiveUpTo(1))
      ->capture_default_str();
  cmd->add_flag("--no-plots", a->no_plots, "Do not run scripts/plot_haptics.py");
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->callback([a, provenance] {
    experiments::HapticsReduceOptions ro;
    ro.slab = SlabOptionsOf(&a->slab);
    ro.order = a->order;
    ro.tol = a->tol;
    OutputFolder out(a->out, "haptics reduce", provenance);  // a bad --out fails before the run
    const experiments::HapticsReduceResult r = experiments::RunHapticsReduce(ro);
    const TissueLti& full = r.full;
    const haptics::Reduction& red = r.reduction;
    experiments::WriteHapticsReduce(r, &out);
    if (!a->no_plots) {
      // The two figures at once, one Python each (most of a plot's time is
      // the interpreter and matplotlib). Both files are registered here first,
      // so the threads only look them up.
      out.File("bode.png");
      out.File("states.png");
      std::thread states_plot([&out] { Plot(&out, "states", "states.json", "states.png"); });
      Plot(&out, "bode", "bode.json", "bode.png");
      states_plot.join();
    }
    out.Commit();
    std::printf("full order %d, reduced order %d\n", full.states(), red.reduced.states());
    std::printf("||G||inf = %.6g N/m, ||G - Gr||inf = %.6g N/m (relative %.3g), bound 2 sum(tail) = %.6g N/m\n",
                red.hinf_full, red.hinf_error, red.hinf_error / red.hinf_full, red.error_bound);
    std::printf("Hankel singular values (first 12):");
    for (size_t i = 0; i < red.hsv.size() && i < 12; ++i) std::printf(" %.4g", red.hsv[i]);
    std::printf("\n");
    std::printf("wrote %s\n", (std::filesystem::path(a->out) / "report.json").string().c_str());
  });
}

// --- haptics local ----------------------------------------------------------------

void AddLocal(CLI::App* haptics_cmd, const Provenance* provenance) {
  struct Args {
    SlabArgs slab;
    int layers = 1;
    std::string out;
    bool no_plots = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = haptics_cmd->add_subcommand(
      "local", "Local models of thesis 6.4 against the full and the balanced reduced slab (Figs. 6.9, 6.11, 6.15, 6.16)");
  AddSlabOptions(cmd, &a->slab);
  cmd->add_option("--layers", a->layers, "Layers of nodes around the instrument")->check(CLI::Range(1, 20))
      ->capture_default_str();
  cmd->add_flag("--no-plots", a->no_plots, "Do not run scripts/plot_haptics.py");
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->callback([a, provenance] {
    experiments::HapticsLocalOptions o;
    o.slab = SlabOptionsOf(&a->slab);
    o.layers = a->layers;
    OutputFolder out(a->out, "haptics local", provenance);  // a bad --out fails before the run
    const experiments::HapticsLocalResult run = experiments::RunHapticsLocal(o);
    experiments::WriteHapticsLocal(run, &out);
    if (!a->no_plots) {
      Plot(&out, "bode", "bode.json", "bode.png");
      Plot(&out, "bode", "chain_bode.json", "chain_bode.png");
      Plot(&out, "scaling", "scaling.json", "scaling.png");
    }
    out.Commit();
    std::printf("model             states  DC ratio  max rel err 10-1000 Hz   ||G - Gfull||inf (N/m)\n");
    for (const experiments::LocalModelSummary& m : run.models) {
      std::printf("%-18s %5d %9.3f %22.3f %22.4g\n", m.name.c_str(), m.states, m.dc_gain_ratio,
                  m.max_rel_error_10_1000hz, m.hinf_error);
    }
    std::printf("wrote %s\n", (std::filesystem::path(a->out) / "report.json").string().c_str());
  });
}

// --- haptics multirate -------------------------------------------------------------

// The job's options from the command's arguments (the words parsed here).
template <typename Args>
experiments::HapticsMultirateOptions JobOptions(Args* a) {
  experiments::HapticsMultirateOptions c;
  c.tissue = experiments::ParseHapticsTissue(a->tissue, "--tissue");
  c.o = a->o;
  c.paradigms = experiments::ParseMultirateParadigms(a->paradigm, "--paradigm");
  c.local_kind = experiments::ParseLocalKind(a->local_kind, "--local-kind");
  c.layers = a->layers;
  c.order = a->order;
  if (c.tissue == experiments::HapticsTissue::kLem) c.slab = SlabOptionsOf(&a->slab);
  c.pad = a->pad;
  c.flex_reduced = a->flex_reduced;
  if (a->order_given) c.flex_reduced.order = a->order;
  return c;
}

// A progress callback that redraws one line per paradigm on a terminal.
experiments::JobProgress TtyProgress(std::string* last) {
  if (!isatty(STDERR_FILENO)) return {};
  return [last](const std::string& what, int done, int total) {
    if (!last->empty() && *last != what) std::fprintf(stderr, "\n");
    std::fprintf(stderr, "\r%-8s %5.1f%%", what.c_str(), 100.0 * done / total);
    *last = what;
  };
}

// `haptics multirate --tissue lem | flex`: the lumped element slab or the
// twin's flex pad (experiments/haptics_jobs.h).
template <typename Args>
void RunMultirateCommand(Args* a, const Provenance* provenance) {
  const experiments::HapticsMultirateOptions o = JobOptions(a);
  experiments::CheckHapticsMultirateOptions(o);
  OutputFolder out(a->out, "haptics multirate", provenance);
  std::string last;
  const experiments::HapticsMultirateResult run = experiments::RunHapticsMultirate(o, TtyProgress(&last));
  if (!last.empty()) std::fprintf(stderr, "\n");
  experiments::WriteHapticsMultirate(run, &out);
  if (!a->no_plots) Plot(&out, "multirate", "trace.json", "multirate.png");
  out.Commit();
  const haptics::MultirateOptions& m = o.o;
  if (o.tissue == experiments::HapticsTissue::kFlex) {
    std::printf("paradigm   SNR (dB)  lag (ms)  [model %g Hz, haptic %g Hz, flex pad %d cells, %d vertices]\n",
                m.model_rate_hz, m.haptic_rate_hz, o.pad.cells, run.pad_vertices);
  } else {
    std::printf("paradigm   SNR (dB)  lag (ms)  states  [model %g Hz, haptic %g Hz, slab %s]\n", m.model_rate_hz,
                m.haptic_rate_hz, a->slab.mesh.c_str());
  }
  for (std::size_t k = 0; k < run.paradigms.size(); ++k) {
    const haptics::MultirateRun& r = run.runs[k];
    const std::string name = haptics::ToString(run.paradigms[k]);
    if (o.tissue == experiments::HapticsTissue::kFlex) {
      std::printf("%-9s %9.2f %9.2f\n", name.c_str(), r.snr_normal_db, r.lag_normal_ms);
    } else {
      std::printf("%-9s %9.2f %9.2f %7d\n", name.c_str(), r.snr_normal_db, r.lag_normal_ms, r.local_states);
    }
  }
  std::printf("wrote %s\n", (std::filesystem::path(a->out) / "report.json").string().c_str());
}

// `haptics multirate --teleop CTRL`: the bilateral loop of `teleop run` on the
// flex pad, the multirate model against the pad at the haptic rate
// (experiments/teleop_multirate.h). Everything is checked before anything runs;
// the files appear together (OutputFolder) or not at all.
template <typename Args>
void RunTeleopMultirateCommand(const Args& a, bool duration_given, const Provenance* provenance) {
  experiments::TeleopMultirateOptions o;
  o.controller = experiments::ParseControllerOption(a.teleop, "--teleop");
  o.common = a.common;
  o.common.duration = duration_given ? a.o.duration_s : 4.0;
  o.model_rate_hz = a.o.model_rate_hz;
  o.paradigms = experiments::ParseMultirateParadigms(a.paradigm, "--paradigm");
  o.pad = a.pad;
  o.reduced = a.flex_reduced;
  if (a.order_given) o.reduced.order = a.order;
  o.stroke_half_length_m = a.stroke;
  o.arm_xml = MjcfDir() + "/rtw_arm_probe.xml";
  experiments::CheckTeleopMultirateOptions(o);
  if (a.out.empty()) throw std::invalid_argument("--out: required");
  OutputFolder out(a.out, "haptics multirate --teleop", provenance);
  std::string last;
  const experiments::TeleopMultirateRun run = experiments::RunTeleopMultirate(o, TtyProgress(&last));
  if (!last.empty()) std::fprintf(stderr, "\n");
  run.WriteReport(out.File("report.json"));
  run.WriteTrialCsv(out.File("trial.csv"));
  if (!a.no_plots) Plot(&out, "teleop", "report.json", "teleop.png");
  out.Commit();
  const json& rep = run.report;
  const json& ref = rep["reference"];
  std::printf("teleop %s on the flex pad (%d vertices), model %g Hz, haptic %g Hz, %g s, seed %llu\n",
              teleop::ControllerName(o.controller), rep["pad"]["vertices"].get<int>(), o.model_rate_hz,
              rep["haptic_rate_hz"].get<double>(), o.common.duration,
              static_cast<unsigned long long>(o.common.seed));
  std::printf("reference (pad at the haptic rate): %s, mean push in the scan %.3f N, CPU %.2f s (pad %.2f s)\n",
              ref["stable"].get<bool>() ? "stable" : "UNSTABLE", ref["mean_push_in_scan_N"].is_null()
                                                                      ? NAN : ref["mean_push_in_scan_N"].get<double>(),
              ref["cpu_s"].get<double>(), ref["environment_cpu_s"].get<double>());
  std::printf("paradigm  felt SNR (dB)  felt lag (ms)  env SNR (dB)  open-loop env SNR/lag (dB/ms)  tip rms (mm)  CPU (s)  "
              "CPU/ref  stable\n");
  auto num = [](const json& v) { return v.is_null() ? NAN : v.get<double>(); };
  for (std::size_t k = 1; k < run.names.size(); ++k) {
    const json& e = rep["paradigms"][run.names[k]];
    std::printf("%-8s %14.2f %14.2f %13.2f %20.2f / %6.2f %13.3f %8.2f %8.3f  %s\n", run.names[k].c_str(),
                num(e["felt_snr_db"]), num(e["felt_lag_ms"]), num(e["env_snr_db"]), num(e["open_loop_env_snr_db"]),
                num(e["open_loop_env_lag_ms"]), num(e["tip_rms_from_reference_mm"]), num(e["cpu_s"]),
                num(e["cpu_over_reference"]), e["stable"].get<bool>() ? "yes" : "NO");
  }
  std::printf("wrote %s\n", (std::filesystem::path(a.out) / "report.json").string().c_str());
}

void AddMultirate(CLI::App* haptics_cmd, const Provenance* provenance) {
  struct Args {
    SlabArgs slab;
    haptics::MultirateOptions o;
    std::string paradigm = "all", out, local_kind = "fixed", tissue = "lem";
    int layers = 1, order = 20;
    bool order_given = false;
    experiments::FlexPadOptions pad;
    experiments::FlexReducedOptions flex_reduced;
    bool no_plots = false;
    // --teleop
    std::string teleop;
    experiments::PalpationCommonOptions common;
    double stroke = experiments::TeleopMultirateOptions{}.stroke_half_length_m;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = haptics_cmd->add_subcommand(
      "multirate",
      "Multirate haptic loop over the nonlinear lumped element slab or the twin's MuJoCo flex pad against a 1 kHz "
      "full simulation (thesis 6.5)");
  AddSlabOptions(cmd, &a->slab);
  cmd->add_option("--tissue", a->tissue, "lem (lumped element slab) | flex (the twin's MuJoCo flex pad)")
      ->check(CLI::IsMember({"lem", "flex"}))
      ->capture_default_str();
  cmd->add_option("--cells", a->pad.cells, "flex: trilinear cells per side, in [2, 16] (8: an 8 x 8 x 2 trilinear patch, 867 vertices); the pad's "
                  "vertices x the run's 1 kHz steps at most 5e7 (bounded work: the default pad for 57 s)")
      ->check(CLI::Range(2, 16))
      ->capture_default_str();
  cmd->add_option("--vertices-per-cell", a->pad.vertices_per_cell, "flex: vertices per cell in the plane, in [1, 8] (2: that pad's); cells x this at most 48")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  cmd->add_option("--model-rate", a->o.model_rate_hz, "Full model update rate (Hz), in (0, 1000] (the 1 kHz haptic rate; --teleop: in [1, 1000])")->capture_default_str();
  cmd->add_option("--paradigm", a->paradigm, "zoh | lpf | local | reduced | all")
      ->check(CLI::IsMember({"zoh", "lpf", "local", "reduced", "all"}))
      ->capture_default_str();
  cmd->add_option("--layers", a->layers, "Layers of the local model")->check(CLI::Range(1, 20))->capture_default_str();
  cmd->add_option("--local-kind", a->local_kind, "fixed (Fig. 6.8) | scaled (Fig. 6.10)")
      ->check(CLI::IsMember({"fixed", "scaled"}))
      ->capture_default_str();
  CLI::Option* order = cmd->add_option("--order", a->order,
                                       "Order of the reduced model (lem: balanced truncation at rest; flex: of each "
                                       "linearisation, default: by --rel-tol)")
                           ->check(CLI::Range(1, 10000))
                           ->capture_default_str();
  cmd->add_option("--rel-tol", a->flex_reduced.rel_tol,
                  "flex reduced: the smallest order with 2 sum(tail HSV) <= this x max(|G(1)|, |G(-1)|), in (0, 1)")
      ->capture_default_str();
  cmd->add_option("--relinearize-every", a->flex_reduced.relinearize_every,
                  "flex reduced: linearise the 1 kHz pad again every N full-model updates, >= 0 (0: once, at first "
                  "contact)")
      ->capture_default_str();
  CLI::Option* duration =
      cmd->add_option("--duration", a->o.duration_s, "Duration (s), at most 600 (1e6 haptic samples); with --teleop the trial length (default 4 s)")
          ->capture_default_str();
  // Options of the prescribed stimulus, which --teleop replaces by the operator.
  std::vector<CLI::Option*> stimulus = {
      cmd->add_option("--depth", a->o.depth_m, "Mean indentation (m), > --amplitude")->capture_default_str(),
      cmd->add_option("--amplitude", a->o.amplitude_m, "Indentation amplitude (m), in [0, --depth)")->capture_default_str(),
      cmd->add_option("--frequency", a->o.frequency_hz, "Indentation frequency (Hz), > 0")->capture_default_str(),
      cmd->add_option("--tangential", a->o.tangential_m, "Tangential amplitude (m), in [-0.1, 0.1]")->capture_default_str()};
  CLI::Option* teleop = cmd->add_option(
      "--teleop", a->teleop,
      "perr | kff | pff | probe: the bilateral loop of `teleop run` (operator, master, controller, the twin's probe "
      "arm) on the flex pad, the multirate model against the pad at 1 kHz (docs/haptics.md)");
  std::vector<CLI::Option*> teleop_only = {
      cmd->add_option("--seed", a->common.seed, "--teleop: seed of the operator, sensor and channel, in [0, 2^64 - 1]")
          ->capture_default_str(),
      cmd->add_option("--target-force", a->common.target_force, "--teleop: the operator's normal push, N, in (0, 5]")
          ->capture_default_str(),
      cmd->add_option("--k-hop", a->common.k_hop, "--teleop: operator arm stiffness K_hop (4.49), N/mm, in [0.2, 2]")
          ->capture_default_str(),
      cmd->add_option("--delay-ms", a->common.delay_ms, "--teleop: one-way channel delay, ms, in [0, 1000]")->capture_default_str(),
      cmd->add_option("--stroke", a->stroke, "--teleop: the operator strokes +- this along x over the pad centre (m), in [0, pad side / 2 - "
                  "probe radius)")
          ->capture_default_str()};
  cmd->add_flag("--no-plots", a->no_plots, "Do not run scripts/plot_haptics.py");
  cmd->add_option("--out", a->out, "Output directory")->required();
  CLI::Option* tissue = cmd->get_option("--tissue");
  std::vector<CLI::Option*> lem_only = {cmd->get_option("--layers"), cmd->get_option("--local-kind"),
                                        cmd->get_option("--mesh")};
  std::vector<CLI::Option*> flex_only = {cmd->get_option("--rel-tol"), cmd->get_option("--relinearize-every")};
  // The flex pad is the twin's MJCF pad (--cells, --vertices-per-cell): the
  // lumped slab's material and geometry options do not reach it.
  std::vector<CLI::Option*> slab_only;
  for (const char* name : {"--mesh", "--young", "--poisson", "--plane", "--width", "--thickness", "--density", "--damping-time"}) {
    slab_only.push_back(cmd->get_option(name));
  }
  cmd->callback([a, duration, stimulus, teleop, teleop_only, tissue, lem_only, flex_only, slab_only, order, provenance] {
    a->order_given = order->count() > 0;
    if (a->tissue == "flex" || teleop->count() > 0) {
      for (const CLI::Option* opt : slab_only) {
        if (opt->count() > 0) {
          throw std::invalid_argument(opt->get_name() + ": an option of the lumped element slab (--tissue lem); the flex "
                                      "pad is the twin's MJCF pad (--cells, --vertices-per-cell)");
        }
      }
    }
    if (a->tissue != "flex" && teleop->count() == 0) {
      for (const CLI::Option* opt : flex_only) {
        if (opt->count() > 0) throw std::invalid_argument(opt->get_name() + ": only with --tissue flex or --teleop");
      }
    }
    if (teleop->count() > 0) {
      if (tissue->count() > 0 && a->tissue != "flex") {
        throw std::invalid_argument("--teleop: runs on the flex pad (--tissue flex), not --tissue " + a->tissue);
      }
      for (const CLI::Option* opt : stimulus) {
        if (opt->count() > 0) {
          throw std::invalid_argument(opt->get_name() + ": not used with --teleop (the operator presses and strokes)");
        }
      }
      for (const CLI::Option* opt : lem_only) {
        if (opt->count() > 0) throw std::invalid_argument(opt->get_name() + ": not used with --teleop (the flex pad)");
      }
      RunTeleopMultirateCommand(*a, duration->count() > 0, provenance);
      return;
    }
    for (const CLI::Option* opt : teleop_only) {
      if (opt->count() > 0) throw std::invalid_argument(opt->get_name() + ": only with --teleop");
    }
    RunMultirateCommand(a.get(), provenance);
  });
}

}  // namespace

void AddHapticsCommands(CLI::App* app, const Provenance* provenance) {
  CLI::App* h = app->add_subcommand("haptics", "Multirate haptics and tissue model reduction (thesis ch. 6)");
  h->require_subcommand(1);
  AddParadigms(h, provenance);
  AddReduce(h, provenance);
  AddLocal(h, provenance);
  AddMultirate(h, provenance);
  CLI::App* t = app->add_subcommand("tissue", "Tissue models (thesis ch. 5)");
  t->require_subcommand(1);
  AddLemFromFem(t);
}

}  // namespace rtw::cli
