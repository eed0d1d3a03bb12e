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
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "haptics/lem_from_fem.h"
#include "haptics/linear_model.h"
#include "haptics/local_model.h"
#include "haptics/flex_tissue.h"
#include "haptics/multirate.h"
#include "haptics/paradigms.h"
#include "haptics/reduction.h"
#include "src/csv.h"

namespace rtw::cli {
namespace {

using haptics::TissueLti;
using json = nlohmann::json;

// --- output helpers ----------------------------------------------------------

json Matrix(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (int i = 0; i < m.rows(); ++i) {
    json r = json::array();
    for (int j = 0; j < m.cols(); ++j) r.push_back(m(i, j));
    rows.push_back(r);
  }
  return rows;
}


json SystemJson(const TissueLti& g, const std::string& what) {
  return {{"description", what},
          {"convention", "dz/dt = A z + B u, y = C z + D u + E du/dt; u: instrument displacement "
                         "[x tangential, y normal] (m), y: tissue force on the instrument [x, y] (N); "
                         "matrices as arrays of rows"},
          {"states", g.states()},
          {"A", Matrix(g.A)},
          {"B", Matrix(g.B)},
          {"C", Matrix(g.C)},
          {"D", Matrix(g.D)},
          {"E", Matrix(g.E)}};
}

void WriteText(const std::filesystem::path& path, const std::string& text) {
  AtomicFile f(path.string());
  f.stream() << text;
  f.Commit();
}

void WriteJson(const std::filesystem::path& path, const json& j) { WriteText(path, j.dump(1) + "\n"); }

std::filesystem::path MakeOutDir(const std::string& out) {
  std::filesystem::path dir(out);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    throw std::invalid_argument(fmt::format("--out {}: cannot create the directory", out));
  }
  return dir;
}

// Runs scripts/plot_haptics.py KIND DATA OUT (into a temporary file, then
// renamed) through the shared runner: true on success; otherwise warns on
// stderr (the computed files are already written; a plot is extra).
bool Plot(const std::string& kind, const std::filesystem::path& data, const std::filesystem::path& png) {
  const std::string tmp = png.string() + ".tmp.png";
  std::string why;
  if (!RunPlotScript(PlotPython(), ScriptPath("plot_haptics.py"), {kind, data.string(), tmp}, &why)) {
    std::filesystem::remove(tmp);
    std::fprintf(stderr, "rtwin: warning: plot %s skipped: %s\n", png.string().c_str(), why.c_str());
    return false;
  }
  std::filesystem::rename(tmp, png);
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
  cmd->add_option("--mesh", a->mesh, "Elements NXxNY of the tissue slab (thesis Fig. 6.4: 12x12)")
      ->capture_default_str();
  cmd->add_option("--young", a->slab.young_pa, "Young's modulus (Pa)")->capture_default_str();
  cmd->add_option("--poisson", a->slab.poisson, "Poisson's ratio")->capture_default_str();
  cmd->add_option("--plane", a->plane, "strain | stress")->check(CLI::IsMember({"strain", "stress"}))
      ->capture_default_str();
  cmd->add_option("--width", a->slab.width_m, "Slab width (m); square elements")->capture_default_str();
  cmd->add_option("--thickness", a->slab.thickness_m, "Slab thickness (m)")->capture_default_str();
  cmd->add_option("--density", a->slab.density, "Density (kg/m^3)")->capture_default_str();
  cmd->add_option("--damping-time", a->slab.damping_time_s, "Damper b = tau k of every spring (s)")
      ->capture_default_str();
}

haptics::Slab BuildSlab(SlabArgs* a) {
  ParseMesh(a->mesh, &a->slab);
  a->slab.plane = a->plane == "stress" ? haptics::Plane::kStress : haptics::Plane::kStrain;
  try {
    return haptics::MakeSlab(a->slab);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("slab: {}", e.what()));
  }
}

json SlabJson(const haptics::Slab& s) {
  const auto& o = s.options;
  return {{"elements", {o.nx, o.ny}},
          {"nodes", s.mesh.num_nodes()},
          {"element_side_m", o.width_m / o.nx},
          {"width_m", o.width_m},
          {"height_m", o.width_m / o.nx * o.ny},
          {"thickness_m", o.thickness_m},
          {"young_pa", o.young_pa},
          {"poisson", o.poisson},
          {"plane", o.plane == haptics::Plane::kStress ? "stress" : "strain"},
          {"density_kg_m3", o.density},
          {"damping_time_s", o.damping_time_s},
          {"fixed", "bottom, left and right edges"},
          {"contact_node", s.contact},
          {"contact_position_m", {s.mesh.rest(0, s.contact), s.mesh.rest(1, s.contact)}}};
}

haptics::LocalModelOptions SlabLocalOptions(const haptics::Slab& s, int layers, haptics::LocalKind kind) {
  haptics::LocalModelOptions o;
  o.layers = layers;
  o.kind = kind;
  o.surface.assign(s.mesh.num_nodes(), false);
  for (int i = 0; i <= s.options.nx; ++i) o.surface[i + (s.options.nx + 1) * s.options.ny] = true;
  return o;
}

std::vector<double> LogGrid(double lo, double hi, int n) {
  std::vector<double> w;
  for (int i = 0; i < n; ++i) w.push_back(lo * std::pow(hi / lo, static_cast<double>(i) / (n - 1)));
  return w;
}

const char* kChannels[4] = {"Tangential displacement to tangential force",
                            "Normal displacement to tangential force",
                            "Tangential displacement to normal force",
                            "Normal displacement to normal force"};

// Magnitude (dB of N/m) and unwrapped phase (deg) per channel (row-major
// output x input) of a system over w.
json BodeJson(const std::string& name, const std::string& style, const std::vector<Eigen::MatrixXcd>& G) {
  json mag = json::array(), ph = json::array();
  for (int o = 0; o < 2; ++o) {
    for (int i = 0; i < 2; ++i) {
      std::vector<double> m, p;
      double prev = 0;
      for (size_t k = 0; k < G.size(); ++k) {
        const std::complex<double> g = G[k](o, i);
        m.push_back(20 * std::log10(std::max(std::abs(g), 1e-300)));
        double a = std::arg(g) * 180 / std::numbers::pi;
        if (k > 0) a += 360 * std::round((prev - a) / 360);
        p.push_back(a);
        prev = a;
      }
      mag.push_back(m);
      ph.push_back(p);
    }
  }
  return {{"name", name}, {"style", style}, {"mag_db", mag}, {"phase_deg", ph}};
}

// Largest relative error of the normal-normal response over [w_lo, w_hi].
double BandError(const std::vector<double>& w, const std::vector<Eigen::MatrixXcd>& g,
                 const std::vector<Eigen::MatrixXcd>& ref, double w_lo, double w_hi) {
  double e = 0;
  for (size_t k = 0; k < w.size(); ++k) {
    if (w[k] < w_lo || w[k] > w_hi) continue;
    e = std::max(e, std::abs(g[k](1, 1) - ref[k](1, 1)) / std::abs(ref[k](1, 1)));
  }
  return e;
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
  cmd->add_option("--young", a->young, "Young's modulus E (Pa)")->required();
  cmd->add_option("--poisson", a->poisson, "Poisson's ratio nu")->required();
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

json ParadigmTable(const haptics::ParadigmRun& r) {
  json t;
  for (const auto& p : r.paradigms) {
    t[p.name] = {{"snr_db", p.snr_db}, {"snr_aligned_db", p.snr_aligned_db}, {"lag_ms", p.lag_ms}};
  }
  return t;
}

void AddParadigms(CLI::App* haptics_cmd) {
  struct Args {
    haptics::ParadigmOptions o;
    std::string out;
    bool sweep = false, no_plots = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = haptics_cmd->add_subcommand(
      "paradigms", "The four haptic simulation paradigms of thesis 6.1 on the skin spring: SNR and lag");
  cmd->add_option("--model-rate", a->o.model_rate_hz, "Slow model update rate (Hz)")->capture_default_str();
  cmd->add_option("--haptic-rate", a->o.haptic_rate_hz, "Haptic loop rate (Hz)")->capture_default_str();
  cmd->add_option("--lpf-cutoff", a->o.lpf_cutoff_hz, "Low-pass cutoff (Hz); 0: the model rate")
      ->capture_default_str();
  cmd->add_option("--offset", a->o.offset_m, "Stimulus mean indentation (m)")->capture_default_str();
  cmd->add_option("--amplitude", a->o.amplitude_m, "Stimulus amplitude (m)")->capture_default_str();
  cmd->add_option("--frequency", a->o.frequency_hz, "Stimulus frequency (Hz)")->capture_default_str();
  cmd->add_option("--duration", a->o.duration_s, "Duration (s)")->capture_default_str();
  cmd->add_option("--position-quantum", a->o.position_quantum_m, "Position quantisation (m)")
      ->capture_default_str();
  cmd->add_option("--force-quantum", a->o.force_quantum_n, "Force quantisation (N)")->capture_default_str();
  cmd->add_flag("--sweep", a->sweep, "Also sweep the model rate and plot SNR against it");
  cmd->add_flag("--no-plots", a->no_plots, "Do not run scripts/plot_haptics.py");
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->callback([a] {
    haptics::ParadigmRun run;
    try {
      run = haptics::RunParadigms(a->o);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("paradigms: {}", e.what()));
    }
    const auto& o = a->o;
    json report = {
        {"command", "haptics paradigms"},
        {"skin_law", "f(x) = x / (5.4398 - 0.1418 x), x in mm, f in N (thesis 6.5)"},
        {"options",
         {{"haptic_rate_hz", o.haptic_rate_hz}, {"model_rate_hz", o.model_rate_hz},
          {"lpf", fmt::format("2nd-order Butterworth at {} Hz, at the haptic rate",
                              o.lpf_cutoff_hz > 0 ? o.lpf_cutoff_hz : o.model_rate_hz)},
          {"position_quantum_m", o.position_quantum_m}, {"force_quantum_n", o.force_quantum_n},
          {"stimulus", fmt::format("x(t) = {} + {} sin(2 pi {} t) m", o.offset_m, o.amplitude_m, o.frequency_hz)},
          {"duration_s", o.duration_s}}},
        {"definitions",
         {{"reference", "noise-free f(x(t)) at the haptic rate"},
          {"snr_db", "10 log10(sum ref^2 / sum (y - ref)^2) over the whole run, lag not removed"},
          {"snr_aligned_db", "the same after shifting y back by its lag (whole samples)"},
          {"lag_ms", "delay of y behind ref maximising their Pearson correlation (0-500 ms, "
                     "parabolic refinement)"}}},
        {"paradigms", ParadigmTable(run)}};
    json sweep_plot;
    if (a->sweep) {
      // From 5 Hz: below twice the stimulus frequency the hold aliases and the lag is ambiguous.
      std::vector<double> rates = {5, 10, 20, 50, 100, 200, 500, 1000};
      json rows = json::array();
      sweep_plot = {{"model_rate_hz", json::array()}, {"snr_db", json::object()}, {"lag_ms", json::object()}};
      for (double r : rates) {
        if (r > o.haptic_rate_hz) continue;
        haptics::ParadigmOptions so = o;
        so.model_rate_hz = r;
        so.lpf_cutoff_hz = 0;
        if (r >= so.haptic_rate_hz / 2) so.lpf_cutoff_hz = 0.45 * so.haptic_rate_hz;
        const auto sr = haptics::RunParadigms(so);
        rows.push_back({{"model_rate_hz", r}, {"paradigms", ParadigmTable(sr)}});
        sweep_plot["model_rate_hz"].push_back(r);
        for (const auto& p : sr.paradigms) {
          sweep_plot["snr_db"][p.name].push_back(std::isinf(p.snr_db) ? 200.0 : p.snr_db);
          sweep_plot["lag_ms"][p.name].push_back(p.lag_ms);
        }
      }
      report["sweep"] = rows;
    }
    json trace = {{"model_rate_hz", o.model_rate_hz}, {"time_s", run.time_s},
                  {"position_m", run.position_m}, {"reference_force_n", run.reference_force_n}};
    for (const auto& p : run.paradigms) trace["force_n"][p.name] = p.force_n;
    const auto dir = MakeOutDir(a->out);
    WriteJson(dir / "trace.json", trace);
    if (a->sweep) WriteJson(dir / "sweep.json", sweep_plot);
    WriteJson(dir / "report.json", report);
    std::printf("paradigm        SNR (dB)   SNR aligned (dB)   lag (ms)   [model %g Hz, haptic %g Hz]\n",
                o.model_rate_hz, o.haptic_rate_hz);
    for (const auto& p : run.paradigms) {
      std::printf("%-14s %9.2f %18.2f %10.2f\n", p.name.c_str(), p.snr_db, p.snr_aligned_db, p.lag_ms);
    }
    if (!a->no_plots) {
      Plot("paradigms", dir / "trace.json", dir / "paradigms.png");
      if (a->sweep) Plot("sweep", dir / "sweep.json", dir / "sweep.png");
    }
    std::printf("wrote %s\n", (dir / "report.json").string().c_str());
  });
}

// --- haptics reduce ---------------------------------------------------------------

void AddReduce(CLI::App* haptics_cmd) {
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
  cmd->add_option("--order", a->order, "Reduced order; 0: smallest with error bound <= --tol x ||G||inf")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  cmd->add_option("--tol", a->tol, "Relative error bound for the automatic order")->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_flag("--no-plots", a->no_plots, "Do not run scripts/plot_haptics.py");
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->callback([a] {
    const haptics::Slab s = BuildSlab(&a->slab);
    const TissueLti full = haptics::LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
    if (a->order > full.states()) {
      throw std::invalid_argument(fmt::format("--order {}: above the full order {}", a->order, full.states()));
    }
    const haptics::Reduction red = haptics::ReduceBalanced(full, a->order, a->tol);
    json report = {{"command", "haptics reduce"},
                   {"slab", SlabJson(s)},
                   {"linearisation", "rest configuration, velocities zero"},
                   {"inputs", "instrument displacement [x tangential, y normal] (m) of the contact node"},
                   {"outputs", "tissue force on the instrument [x, y] (N)"},
                   {"order_count", "4 x free nodes less the contact node: displacement and velocity, x and y"},
                   {"full_order", full.states()},
                   {"reduced_order", red.reduced.states()},
                   {"hsv", red.hsv},
                   {"hinf_full", red.hinf_full},
                   {"hinf_error", red.hinf_error},
                   {"hinf_error_relative", red.hinf_error / red.hinf_full},
                   {"error_bound", red.error_bound},
                   {"hinf_note", "norms of the proper part (A, B, C, D); E du/dt is exact in both"},
                   {"wall_time_s", red.wall_time_s}};
    const auto w = LogGrid(0.1, 1e4, 200);
    const auto gf = haptics::FrequencyResponse(full, w), gr = haptics::FrequencyResponse(red.reduced, w);
    json bode = {{"title", fmt::format("Full (order {}) and reduced (order {}) slab (thesis Fig. 6.5)",
                                       full.states(), red.reduced.states())},
                 {"w_rad_s", w},
                 {"channels", json(std::vector<std::string>(kChannels, kChannels + 4))},
                 {"systems", {BodeJson("full", "--", gf), BodeJson("reduced", "-", gr)}}};
    // Fig. 6.6: the shape of each reduced state in the original coordinates
    // (column of the right projection), per node the norm of its x and y
    // displacement components, normalised to the largest.
    json states = json::array();
    const int nq = full.states() / 2;
    for (int r = 0; r < red.reduced.states(); ++r) {
      std::vector<double> node(s.mesh.num_nodes(), 0.0);
      for (int k = 0; k < nq; ++k) {
        const double c = red.shapes(k, r);
        node[full.state_node[k]] += c * c;
      }
      double top = 0;
      for (double& v : node) top = std::max(top, v = std::sqrt(v));
      for (double& v : node) v = top > 0 ? v / top : 0;
      states.push_back(node);
    }
    json shape = {{"nx", s.options.nx}, {"ny", s.options.ny}, {"width_mm", 1e3 * s.options.width_m},
                  {"height_mm", 1e3 * s.options.width_m / s.options.nx * s.options.ny}, {"states", states}};
    const auto dir = MakeOutDir(a->out);
    WriteJson(dir / "full.json", SystemJson(full, "linearised slab, full order"));
    WriteJson(dir / "reduced.json", SystemJson(red.reduced, "balanced truncation"));
    WriteJson(dir / "bode.json", bode);
    WriteJson(dir / "states.json", shape);
    WriteJson(dir / "report.json", report);
    std::printf("full order %d, reduced order %d\n", full.states(), red.reduced.states());
    std::printf("||G||inf = %.6g N/m, ||G - Gr||inf = %.6g N/m (relative %.3g), bound 2 sum(tail) = %.6g N/m\n",
                red.hinf_full, red.hinf_error, red.hinf_error / red.hinf_full, red.error_bound);
    std::printf("Hankel singular values (first 12):");
    for (size_t i = 0; i < red.hsv.size() && i < 12; ++i) std::printf(" %.4g", red.hsv[i]);
    std::printf("\n");
    if (!a->no_plots) {
      Plot("bode", dir / "bode.json", dir / "bode.png");
      Plot("states", dir / "states.json", dir / "states.png");
    }
    std::printf("wrote %s\n", (dir / "report.json").string().c_str());
  });
}

// --- haptics local ----------------------------------------------------------------

void AddLocal(CLI::App* haptics_cmd) {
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
  cmd->callback([a] {
    const haptics::Slab s = BuildSlab(&a->slab);
    const Eigen::VectorXd x0 = s.mesh.RestVector();
    const TissueLti full = haptics::LinearizeLem(s.mesh, x0, {s.contact});
    const auto fixed = haptics::BuildLocalModel(s.mesh, x0, s.contact,
                                                SlabLocalOptions(s, a->layers, haptics::LocalKind::kFixed));
    const auto scaled = haptics::BuildLocalModel(s.mesh, x0, s.contact,
                                                 SlabLocalOptions(s, a->layers, haptics::LocalKind::kScaled));
    const haptics::Reduction red = haptics::ReduceBalanced(full, fixed.lti.states(), 0);
    const auto w = LogGrid(0.1, 1e4, 200);
    const auto gf = haptics::FrequencyResponse(full, w), g1 = haptics::FrequencyResponse(fixed.lti, w),
               g2 = haptics::FrequencyResponse(scaled.lti, w), gr = haptics::FrequencyResponse(red.reduced, w);
    const double lo = 2 * std::numbers::pi * 10, hi = 2 * std::numbers::pi * 1000;
    const Eigen::MatrixXd dcf = haptics::DcGain(full);
    auto entry = [&](const TissueLti& g, const std::vector<Eigen::MatrixXcd>& G, const std::string& what) {
      const Eigen::MatrixXd dc = haptics::DcGain(g);
      return json{{"description", what},
                  {"states", g.states()},
                  {"dc_gain_normal_n_per_m", dc(1, 1)},
                  {"dc_gain_ratio", dc(1, 1) / dcf(1, 1)},
                  {"max_rel_error_10_1000hz", BandError(w, G, gf, lo, hi)},
                  {"max_rel_error_all", BandError(w, G, gf, 0, 1e300)},
                  {"hinf_error", haptics::HinfError(full, g)}};
    };
    json report = {
        {"command", "haptics local"},
        {"slab", SlabJson(s)},
        {"layers", a->layers},
        {"error_measure", "normal-normal |G - G_full| / |G_full|; hinf_error: ||G_full - G||inf of the proper parts (N/m)"},
        {"full", {{"states", full.states()}, {"dc_gain_normal_n_per_m", dcf(1, 1)}}},
        {"local_fixed", entry(fixed.lti, g1, "Fig. 6.8: nodes within the layers free, the rest held")},
        {"local_scaled", entry(scaled.lti, g2, "Fig. 6.10: outer connections scaled (6.4.2), masses scaled")},
        {"reduced_same_order", entry(red.reduced, gr, "balanced truncation with the local model's order")}};
    // Fig. 6.16: block stiffness against mesh density.
    json scaling = {{"layers", json::array()}, {"1d", json::array()}, {"2d", json::array()}, {"3d", json::array()}};
    for (int d = 1; d <= 8; ++d) {
      scaling["layers"].push_back(d);
      scaling["1d"].push_back(haptics::BlockScaling(1, d));
      scaling["2d"].push_back(haptics::BlockScaling(2, d));
      scaling["3d"].push_back(d <= 6 ? haptics::BlockScaling(3, d) : NAN);
    }
    report["block_scaling"] = scaling;
    // Fig. 6.15: the four-layer chain and its two local models (thesis 6.6, 6.10, 6.12).
    const double m = 1e-3, k = 100, b = 0.2;
    const haptics::LemMesh chain = haptics::Chain(3, m, k, b);
    const TissueLti cf = haptics::LinearizeLem(chain, chain.RestVector(), {0});
    haptics::LocalModelOptions co;
    const auto c1 = haptics::BuildLocalModel(chain, chain.RestVector(), 0, co);
    co.kind = haptics::LocalKind::kScaled;
    const auto c2 = haptics::BuildLocalModel(chain, chain.RestVector(), 0, co);
    auto scalar = [](const std::vector<Eigen::MatrixXcd>& G) {
      std::vector<Eigen::MatrixXcd> out;
      for (const auto& g : G) {
        Eigen::MatrixXcd e = Eigen::MatrixXcd::Zero(2, 2);
        e(1, 1) = g(0, 0);
        e(0, 0) = g(0, 0);
        e(0, 1) = e(1, 0) = 1e-300;
        out.push_back(e);
      }
      return out;
    };
    const auto wc = LogGrid(1, 1e5, 200);
    json chain_bode = {{"title", "Four-layer chain (m 1 g, k 100 N/m, b 0.2 N s/m) and its local models (Fig. 6.15)"},
                       {"w_rad_s", wc},
                       {"channels", {"displacement to force"}},
                       {"systems",
                        {BodeJson("full chain (6.6)", "--", scalar(haptics::FrequencyResponse(cf, wc))),
                         BodeJson("first local model (6.10)", "-", scalar(haptics::FrequencyResponse(c1.lti, wc))),
                         BodeJson("second local model (6.12)", ":", scalar(haptics::FrequencyResponse(c2.lti, wc)))}}};
    // One channel only: keep the normal-normal entry.
    for (auto& sys : chain_bode["systems"]) {
      sys["mag_db"] = json::array({sys["mag_db"][3]});
      sys["phase_deg"] = json::array({sys["phase_deg"][3]});
    }
    report["chain"] = {{"dc_gain_full", haptics::DcGain(cf)(0, 0)}, {"dc_gain_first", haptics::DcGain(c1.lti)(0, 0)},
                       {"dc_gain_second", haptics::DcGain(c2.lti)(0, 0)}};
    json bode = {{"title", fmt::format("Local models ({} layer(s)) against the full slab (Figs. 6.9, 6.11)", a->layers)},
                 {"w_rad_s", w},
                 {"channels", json(std::vector<std::string>(kChannels, kChannels + 4))},
                 {"systems",
                  {BodeJson(fmt::format("full ({})", full.states()), "--", gf),
                   BodeJson(fmt::format("local, fixed ({})", fixed.lti.states()), "-", g1),
                   BodeJson(fmt::format("local, scaled ({})", scaled.lti.states()), "-.", g2),
                   BodeJson(fmt::format("balanced ({})", red.reduced.states()), ":", gr)}}};
    const auto dir = MakeOutDir(a->out);
    WriteJson(dir / "bode.json", bode);
    WriteJson(dir / "chain_bode.json", chain_bode);
    WriteJson(dir / "scaling.json", scaling);
    WriteJson(dir / "local_fixed.json", SystemJson(fixed.lti, "local model, held boundary"));
    WriteJson(dir / "local_scaled.json", SystemJson(scaled.lti, "local model, scaled boundary"));
    WriteJson(dir / "report.json", report);
    std::printf("model             states  DC ratio  max rel err 10-1000 Hz   ||G - Gfull||inf (N/m)\n");
    for (const char* name : {"local_fixed", "local_scaled", "reduced_same_order"}) {
      const json& e = report[name];
      std::printf("%-18s %5d %9.3f %22.3f %22.4g\n", name, e["states"].get<int>(), e["dc_gain_ratio"].get<double>(),
                  e["max_rel_error_10_1000hz"].get<double>(), e["hinf_error"].get<double>());
    }
    if (!a->no_plots) {
      Plot("bode", dir / "bode.json", dir / "bode.png");
      Plot("bode", dir / "chain_bode.json", dir / "chain_bode.png");
      Plot("scaling", dir / "scaling.json", dir / "scaling.png");
    }
    std::printf("wrote %s\n", (dir / "report.json").string().c_str());
  });
}

// --- haptics multirate -------------------------------------------------------------

// `haptics multirate --tissue flex`: the twin's flex pad (haptics/flex_tissue.h).
template <typename Args>
void RunFlexMultirateCommand(const Args& a) {
  std::vector<std::string> names =
      a.paradigm == "all" ? std::vector<std::string>{"zoh", "lpf", "local"} : std::vector<std::string>{a.paradigm};
  if (a.paradigm == "reduced") {
    throw std::invalid_argument("multirate: paradigm: reduced is not available with --tissue flex (zoh, lpf, local)");
  }
  std::vector<haptics::MultirateParadigm> ps;
  for (const auto& n : names) ps.push_back(haptics::ParseMultirateParadigm(n));
  haptics::MultirateOptions o = a.o;
  o.paradigm = haptics::MultirateParadigm::kZoh;
  try {
    haptics::ValidateMultirateOptions(o);
    haptics::ValidateFlexPadOptions(a.pad);
    if (o.depth_m + o.amplitude_m >= 0.8 * a.pad.thickness_m) {
      throw std::invalid_argument("depth: depth + amplitude must stay below 80% of the pad's thickness");
    }
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("multirate: {}", e.what()));
  }
  const bool tty = isatty(STDERR_FILENO);
  const auto runs = haptics::RunFlexMultirate(a.pad, o, ps, [&](int done, int total) {
    if (tty) std::fprintf(stderr, "\rflex pad %5.1f%%", 100.0 * done / total);
  });
  if (tty) std::fprintf(stderr, "\n");
  const haptics::FlexPad probe(a.pad, 1.0 / o.haptic_rate_hz);
  json table = json::object(), plot_runs = json::array();
  for (size_t k = 0; k < runs.size(); ++k) {
    const haptics::MultirateRun& r = runs[k];
    table[names[k]] = {{"snr_db", r.snr_normal_db},
                       {"lag_ms", r.lag_normal_ms},
                       {"snr_tangential_db", r.snr_tangential_db},
                       {"lag_tangential_ms", r.lag_tangential_ms},
                       {"intersample_states", r.local_states},
                       {"full_updates", r.full_updates},
                       {"mean_full_update_cpu_s", r.full_update_s},
                       {"mean_haptic_step_cpu_s", r.haptic_step_s},
                       {"mean_reference_step_cpu_s", r.reference_step_s}};
    json fn = {{"normal", json::array()}, {"tangential", json::array()}};
    for (const auto& f : r.multirate_n) {
      fn["normal"].push_back(f.y());
      fn["tangential"].push_back(f.x());
    }
    plot_runs.push_back({{"paradigm", names[k]}, {"force_n", fn}});
  }
  json ref = {{"normal", json::array()}, {"tangential", json::array()}};
  for (const auto& f : runs.front().reference_n) {
    ref["normal"].push_back(f.y());
    ref["tangential"].push_back(f.x());
  }
  json report = {{"command", "haptics multirate"},
                 {"tissue", "flex"},
                 {"pad", {{"cells", a.pad.cells}, {"vertices_per_cell", a.pad.vertices_per_cell}, {"vertices", probe.vertices()}, {"dofs", probe.dofs()},
                          {"side_m", a.pad.side_m}, {"thickness_m", a.pad.thickness_m}, {"young_pa", a.pad.young_pa},
                          {"poisson", a.pad.poisson}, {"probe_radius_m", a.pad.probe_radius_m}}},
                 {"full_model", "the MuJoCo flex pad with a timestep of 1 / model rate, one step per update; local: "
                                "tangent dF/dp of that step by finite differences, f = f_k + K (p - p_k)"},
                 {"reference", fmt::format("the same pad stepped by MuJoCo at {} Hz", o.haptic_rate_hz)},
                 {"haptic_rate_hz", o.haptic_rate_hz},
                 {"model_rate_hz", o.model_rate_hz},
                 {"stimulus", fmt::format("sphere indentation r(t) ({} + {} sin 2 pi {} t) m, tangential {} sin(2 pi {} t) m",
                                          o.depth_m, o.amplitude_m, o.frequency_hz, o.tangential_m, 0.7 * o.frequency_hz)},
                 {"definitions", "snr_db, lag_ms: normal force against the reference, as in haptics paradigms"},
                 {"paradigms", table}};
  json trace = {{"time_s", runs.front().time_s}, {"haptic_rate_hz", o.haptic_rate_hz},
                {"model_rate_hz", o.model_rate_hz}, {"reference_n", ref}, {"runs", plot_runs}};
  const auto dir = MakeOutDir(a.out);
  WriteJson(dir / "trace.json", trace);
  WriteJson(dir / "report.json", report);
  std::printf("paradigm   SNR (dB)  lag (ms)  [model %g Hz, haptic %g Hz, flex pad %d cells, %d vertices]\n",
              o.model_rate_hz, o.haptic_rate_hz, a.pad.cells, probe.vertices());
  for (const auto& n : names) {
    const json& e = table[n];
    std::printf("%-9s %9.2f %9.2f\n", n.c_str(), e["snr_db"].get<double>(), e["lag_ms"].get<double>());
  }
  if (!a.no_plots) Plot("multirate", dir / "trace.json", dir / "multirate.png");
  std::printf("wrote %s\n", (dir / "report.json").string().c_str());
}

void AddMultirate(CLI::App* haptics_cmd) {
  struct Args {
    SlabArgs slab;
    haptics::MultirateOptions o;
    std::string paradigm = "all", out, local_kind = "fixed", tissue = "lem";
    int layers = 1, order = 20;
    haptics::FlexPadOptions pad;
    bool no_plots = false;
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
  cmd->add_option("--cells", a->pad.cells, "flex: trilinear cells per side (8: the twin's pad, 867 vertices)")
      ->check(CLI::Range(2, 64))
      ->capture_default_str();
  cmd->add_option("--vertices-per-cell", a->pad.vertices_per_cell, "flex: vertices per cell in the plane (2: the twin's pad)")
      ->check(CLI::Range(1, 8))
      ->capture_default_str();
  cmd->add_option("--model-rate", a->o.model_rate_hz, "Full model update rate (Hz)")->capture_default_str();
  cmd->add_option("--paradigm", a->paradigm, "zoh | lpf | local | reduced | all")
      ->check(CLI::IsMember({"zoh", "lpf", "local", "reduced", "all"}))
      ->capture_default_str();
  cmd->add_option("--layers", a->layers, "Layers of the local model")->check(CLI::Range(1, 20))->capture_default_str();
  cmd->add_option("--local-kind", a->local_kind, "fixed (Fig. 6.8) | scaled (Fig. 6.10)")
      ->check(CLI::IsMember({"fixed", "scaled"}))
      ->capture_default_str();
  cmd->add_option("--order", a->order, "Order of the reduced model (balanced truncation at rest)")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--duration", a->o.duration_s, "Duration (s)")->capture_default_str();
  cmd->add_option("--depth", a->o.depth_m, "Mean indentation (m)")->capture_default_str();
  cmd->add_option("--amplitude", a->o.amplitude_m, "Indentation amplitude (m)")->capture_default_str();
  cmd->add_option("--frequency", a->o.frequency_hz, "Indentation frequency (Hz)")->capture_default_str();
  cmd->add_option("--tangential", a->o.tangential_m, "Tangential amplitude (m)")->capture_default_str();
  cmd->add_flag("--no-plots", a->no_plots, "Do not run scripts/plot_haptics.py");
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->callback([a] {
    if (a->tissue == "flex") {
      RunFlexMultirateCommand(*a);
      return;
    }
    const haptics::Slab s = BuildSlab(&a->slab);
    std::vector<std::string> names =
        a->paradigm == "all" ? std::vector<std::string>{"zoh", "lpf", "local", "reduced"}
                             : std::vector<std::string>{a->paradigm};
    haptics::MultirateOptions o = a->o;
    o.local = SlabLocalOptions(s, a->layers,
                               a->local_kind == "scaled" ? haptics::LocalKind::kScaled : haptics::LocalKind::kFixed);
    try {
      haptics::ValidateMultirateOptions(o);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(fmt::format("multirate: {}", e.what()));
    }
    TissueLti reduced;
    json reduced_info;
    for (const auto& n : names) {
      if (n != "reduced") continue;
      const TissueLti full = haptics::LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
      const auto red = haptics::ReduceBalanced(full, std::min(a->order, full.states()), 0);
      reduced = red.reduced;
      reduced_info = {{"full_order", full.states()}, {"order", reduced.states()}, {"hinf_error", red.hinf_error},
                      {"linearisation", "rest configuration (computed once)"}};
    }
    o.reduced = &reduced;
    json runs = json::array(), plot_runs = json::array(), table = json::object();
    haptics::MultirateRun last;
    const bool tty = isatty(STDERR_FILENO);
    for (const auto& n : names) {
      o.paradigm = haptics::ParseMultirateParadigm(n);
      auto progress = [&](int done, int total) {
        if (tty) std::fprintf(stderr, "\r%-8s %5.1f%%", n.c_str(), 100.0 * done / total);
      };
      last = haptics::RunMultirate(s.mesh, s.contact, o, progress);
      if (tty) std::fprintf(stderr, "\n");
      table[n] = {{"snr_db", last.snr_normal_db},
                  {"lag_ms", last.lag_normal_ms},
                  {"snr_tangential_db", last.snr_tangential_db},
                  {"lag_tangential_ms", last.lag_tangential_ms},
                  {"intersample_states", last.local_states},
                  {"full_updates", last.full_updates},
                  {"mean_full_update_s", last.full_update_s},
                  {"mean_haptic_step_s", last.haptic_step_s},
                  {"mean_reference_step_s", last.reference_step_s}};
      json fn = {{"normal", json::array()}, {"tangential", json::array()}};
      for (const auto& f : last.multirate_n) {
        fn["normal"].push_back(f.y());
        fn["tangential"].push_back(f.x());
      }
      plot_runs.push_back({{"paradigm", n}, {"force_n", fn}});
    }
    json ref = {{"normal", json::array()}, {"tangential", json::array()}};
    for (const auto& f : last.reference_n) {
      ref["normal"].push_back(f.y());
      ref["tangential"].push_back(f.x());
    }
    json report = {{"command", "haptics multirate"},
                   {"slab", SlabJson(s)},
                   {"full_model", "nonlinear lumped element slab, linearly implicit Euler, one step per update"},
                   {"reference", fmt::format("the same model stepped at {} Hz", o.haptic_rate_hz)},
                   {"haptic_rate_hz", o.haptic_rate_hz},
                   {"model_rate_hz", o.model_rate_hz},
                   {"local_layers", a->layers},
                   {"local_kind", a->local_kind},
                   {"stimulus", fmt::format("indentation r(t) ({} + {} sin 2 pi {} t) m, tangential {} sin(2 pi {} t) m",
                                            o.depth_m, o.amplitude_m, o.frequency_hz, o.tangential_m,
                                            0.7 * o.frequency_hz)},
                   {"definitions", "snr_db, lag_ms: normal force against the reference, as in haptics paradigms"},
                   {"paradigms", table}};
    if (!reduced_info.is_null()) report["reduced"] = reduced_info;
    json trace = {{"time_s", last.time_s}, {"haptic_rate_hz", o.haptic_rate_hz}, {"model_rate_hz", o.model_rate_hz},
                  {"reference_n", ref}, {"runs", plot_runs}};
    const auto dir = MakeOutDir(a->out);
    WriteJson(dir / "trace.json", trace);
    WriteJson(dir / "report.json", report);
    std::printf("paradigm   SNR (dB)  lag (ms)  states  [model %g Hz, haptic %g Hz, slab %s]\n", o.model_rate_hz,
                o.haptic_rate_hz, a->slab.mesh.c_str());
    for (const auto& n : names) {
      const json& e = table[n];
      std::printf("%-9s %9.2f %9.2f %7d\n", n.c_str(), e["snr_db"].get<double>(), e["lag_ms"].get<double>(),
                  e["intersample_states"].get<int>());
    }
    if (!a->no_plots) Plot("multirate", dir / "trace.json", dir / "multirate.png");
    std::printf("wrote %s\n", (dir / "report.json").string().c_str());
  });
}

}  // namespace

void AddHapticsCommands(CLI::App* app) {
  CLI::App* h = app->add_subcommand("haptics", "Multirate haptics and tissue model reduction (thesis ch. 6)");
  h->require_subcommand(1);
  AddParadigms(h);
  AddReduce(h);
  AddLocal(h);
  AddMultirate(h);
  CLI::App* t = app->add_subcommand("tissue", "Tissue models (thesis ch. 5)");
  t->require_subcommand(1);
  AddLemFromFem(t);
}

}  // namespace rtw::cli
