#include "cli/teleop_commands.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "cli/teleop_run_commands.h"
#include "cli/teleop_serve_commands.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/output.h"
#include "rtwin/control/state_space.h"
#include "rtwin/teleop/design.h"
#include "rtwin/teleop/kalman_compare.h"
#include "rtwin/teleop/model.h"
#include "rtwin/teleop/two_port.h"

namespace rtw::cli {
namespace {

namespace fs = std::filesystem;
using teleop::Architecture;

struct Common {
  std::string model_path;
  bool no_plots = false;
  std::string python;
};

void AddCommon(CLI::App* cmd, Common* c) {
  cmd->add_option("--model", c->model_path,
                  "Teleoperator model JSON (docs/formats.md); default: the spec's Phantom 1.5 model");
  cmd->add_option("--python", c->python, "Python with matplotlib for the plots (default: the project's .venv)");
}

teleop::Model LoadModelOrDefault(const std::string& path) {
  return path.empty() ? teleop::PhantomModel() : teleop::LoadModel(path);
}

// A finite value in [0, kMaxGain] or an error naming the option (far
// beyond any design range; larger gains overflow the loop's polynomials).
constexpr double kMaxGain = 1e9;
void CheckGain(double v, const char* option) {
  if (!std::isfinite(v)) throw std::invalid_argument(fmt::format("{}: must be a finite number", option));
  if (v < 0.0 || v > kMaxGain) {
    throw std::invalid_argument(fmt::format("{}: must be in [0, {:g}] (got {:g})", option, kMaxGain, v));
  }
}

void CheckAlpha(double a) {
  if (!std::isfinite(a) || a < 0.0 || a > 1.0) {
    throw std::invalid_argument(fmt::format("--alpha: must be in [0, 1] (got {})", a));
  }
}

// The output folder (src/base/output.h): written beside the target, plots
// included, and swapped in by Commit(); a folder rtwin did not write is
// refused.
std::unique_ptr<OutputFolder> PrepareOut(const std::string& out, const char* command, const Provenance* provenance) {
  if (out.empty()) throw std::invalid_argument("--out: required");
  return std::make_unique<OutputFolder>(out, command, provenance);
}

// Writes `text` into the temporary folder's file `path`.
void WriteText(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << text;
  f.flush();
  if (!f.good()) throw std::runtime_error("cannot write " + path);
}

// Runs scripts/plot_teleop.py through the shared runner; warns and goes on
// when it cannot.
void RunPlot(const Common& c, const std::vector<std::string>& args) {
  if (c.no_plots) return;
  std::string why;
  if (!RunPlotScript(PlotPython(c.python), ScriptPath("plot_teleop.py"), args, &why)) {
    std::fprintf(stderr, "rtwin: warning: plots skipped: %s\n", why.c_str());
  }
}

Architecture ParseArch(const std::string& s) {
  const auto a = teleop::ParseArchitecture(s);
  if (!a) throw std::invalid_argument(fmt::format("--arch: unknown architecture '{}' (perr, kff, pff)", s));
  return *a;
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Bode data of one design: |Z_t| at Z_e^, |S| and |b|, |W_u T|, |W_u|^-1 |T|.
nlohmann::json BodeData(const teleop::Model& m, const teleop::Gains& g) {
  const teleop::HybridParameters h = teleop::ComputeHybrid(m, g);
  const control::FrequencyResponse wut(teleop::WuT(m, g));
  const teleop::RobustStabilityParts parts = teleop::ComputeRobustStabilityParts(m, g);
  nlohmann::json w = nlohmann::json::array(), zt = w, ze = w, s = w, b = w, wt = w, t = w, wuinv = w;
  for (int i = 0; i < 300; ++i) {
    const double f = 0.1 * std::pow(1e4, i / 299.0);
    const std::complex<double> jw(0.0, f);
    const std::complex<double> zen = m.env_nominal.Poly()(jw);
    w.push_back(f);
    zt.push_back(std::abs(teleop::TransmittedImpedance(h, zen, jw)));
    ze.push_back(std::abs(zen));
    s.push_back(std::abs(1.0 - h.h21(jw)));
    b.push_back(std::abs(m.b(jw)));
    wt.push_back(std::abs(wut.AtFrequency(f)(0, 0)));
    t.push_back(std::abs(parts.T(jw)));
    wuinv.push_back(1.0 / std::abs(teleop::Wu(m, g, jw)));
  }
  return {{"w", w}, {"Zt", zt}, {"Ze", ze}, {"S", s}, {"b", b}, {"WuT", wt}, {"T", t}, {"inv_Wu", wuinv}};
}

nlohmann::json SurfaceJson(const teleop::FidelitySurface& f) {
  nlohmann::json st = nlohmann::json::array();
  for (const auto& row : f.stability) {
    nlohmann::json r = nlohmann::json::array();
    for (double v : row) r.push_back(Num(v));
    st.push_back(r);
  }
  return {{"kp", f.kp}, {"kf", f.kf}, {"fidelity", f.fidelity}, {"stability", st}, {"kd", f.kd}};
}

// ---- evaluate ----------------------------------------------------------
struct EvaluateArgs {
  Common common;
  std::string arch;
  double kp = NAN, kd = NAN, kf = NAN, alpha = NAN;
  bool json = false;
};

void RunEvaluate(const EvaluateArgs& a) {
  const Architecture arch = ParseArch(a.arch);
  CheckGain(a.kp, "--kp");
  CheckGain(a.kd, "--kd");
  CheckGain(a.kf, "--kf");
  double alpha = arch == Architecture::kKff ? 1.0 : 0.0;
  if (!std::isnan(a.alpha) || arch == Architecture::kPff) {
    if (arch != Architecture::kPff) throw std::invalid_argument("--alpha: only with --arch pff");
    if (std::isnan(a.alpha)) throw std::invalid_argument("--alpha: required with --arch pff");
    CheckAlpha(a.alpha);
    alpha = a.alpha;
  }
  const teleop::Model m = LoadModelOrDefault(a.common.model_path);
  const teleop::Gains g{a.kp, a.kd, a.kf, alpha};
  if (a.json) {
    const nlohmann::json j = teleop::AnalyseModel(a.common.model_path, [&] { return teleop::EvaluationJson(m, arch, g); });
    std::cout << j.dump(2) << "\n";
    return;
  }
  const teleop::Measures r = teleop::AnalyseModel(a.common.model_path, [&] { return teleop::Evaluate(m, g); });
  std::cout << fmt::format(
      "{} (alpha {:.3f}), kp {:.6g} N/mm, kd {:.6g} N s/mm, kf {:.6g}\n"
      "  nominally stable     {}\n  ||W_u T||inf         {:.6g}  (<= 1 robustly stable)\n"
      "  ||S W_p||inf         {:.6g}  (<= 1 tracks)\n  fidelity at Z_e^     {:.6g}\n"
      "  fidelity worst case  {:.6g}  (K_e = {:.4g} N/mm)\n  feasible             {}\n",
      teleop::ArchitectureName(arch), alpha, g.kp / teleop::kMm, g.kd / teleop::kMm, g.kf, r.nominally_stable,
      r.robust_stability, r.tracking, r.fidelity_nominal, r.fidelity_worst, r.worst_K / teleop::kMm, r.feasible);
}

// ---- design ------------------------------------------------------------
struct DesignArgs {
  Common common;
  std::string arch = "all";
  double alpha = NAN;
  std::string out;
  int surface_points = 20;
};

void RunDesign(const DesignArgs& a, const Provenance* provenance) {
  std::vector<Architecture> archs;
  if (a.arch == "all") {
    archs = {Architecture::kPerr, Architecture::kKff, Architecture::kPff};
  } else {
    archs = {ParseArch(a.arch)};
  }
  const bool has_pff = std::find(archs.begin(), archs.end(), Architecture::kPff) != archs.end();
  double alpha = 0.5;
  if (!std::isnan(a.alpha)) {
    if (!has_pff) throw std::invalid_argument("--alpha: only with --arch pff or all");
    CheckAlpha(a.alpha);
    alpha = a.alpha;
  }
  if (a.surface_points < 2 || a.surface_points > 200) throw std::invalid_argument(fmt::format("--surface-points: must be in [2, 200] (got {})", a.surface_points));
  const teleop::Model m = LoadModelOrDefault(a.common.model_path);
  const std::unique_ptr<OutputFolder> folder = PrepareOut(a.out, "teleop design", provenance);
  const int threads = std::max(1u, std::thread::hardware_concurrency());
  nlohmann::json designs = nlohmann::json::object(), plots = nlohmann::json::object();
  std::string table = fmt::format("Table 4.1 analogue (model: {})\n{:<6} {:>6} {:>16} {:>16} {:>11} {:>11} {:>11} {:>9} {:>9}\n",
                                  m.name, "arch", "alpha", "fidelity_worst", "fidelity_nom", "kp [N/mm]", "kd [N s/mm]", "kf", "||WuT||", "||SWp||");
  for (Architecture arch : archs) {
    std::fprintf(stderr, "[teleop design] %s ...\n", teleop::ArchitectureName(arch));
    const teleop::DesignResult r = teleop::AnalyseModel(a.common.model_path, [&] { return teleop::Design(m, arch, alpha); });
    designs[teleop::ArchitectureName(arch)] = teleop::DesignJson(r);
    table += fmt::format("{:<6} {:>6.3f} {:>16.6g} {:>16.6g} {:>11.6g} {:>11.6g} {:>11.6g} {:>9.6f} {:>9.6f}{}\n",
                         teleop::ArchitectureName(arch), r.alpha, r.measures.fidelity_worst,
                         r.measures.fidelity_nominal, r.gains.kp / teleop::kMm, r.gains.kd / teleop::kMm, r.gains.kf,
                         r.measures.robust_stability, r.measures.tracking, r.feasible ? "" : "  (infeasible: least-violating)");
    if (!a.common.no_plots) {
      const teleop::FidelitySurface fsurf = teleop::AnalyseModel(a.common.model_path, [&] {
        return teleop::ComputeFidelitySurface(m, arch, r.alpha, a.surface_points, a.surface_points, threads);
      });
      const nlohmann::json bode = teleop::AnalyseModel(a.common.model_path, [&] { return BodeData(m, r.gains); });
      plots[teleop::ArchitectureName(arch)] = {{"surface", SurfaceJson(fsurf)}, {"bode", bode},
                                               {"gains", {{"kp", r.gains.kp}, {"kd", r.gains.kd}, {"kf", r.gains.kf}}},
                                               {"alpha", r.alpha}};
    }
  }
  // "units" stays "SI" (read back by --gains); each number's unit is in "designs_units".
  nlohmann::json designs_units = nlohmann::json::object();
  const nlohmann::json design_units = teleop::DesignUnitsJson();  // named: items() does not extend a temporary
  for (const auto& [path, unit] : design_units.items()) designs_units["*." + path] = unit;
  const nlohmann::json out = {{"model", m.name}, {"units", "SI"}, {"designs", designs},
                              {"designs_units", designs_units}, {"table", table}};
  WriteText(folder->File("design.json"), out.dump(2) + "\n");
  if (!a.common.no_plots) {
    const std::string data = folder->File(".design_plot_data.json");
    WriteText(data, plots.dump());
    RunPlot(a.common, {"design", data, folder->temporary_path()});
    fs::remove(data);
  }
  folder->Commit();
  std::cout << table;
}

// ---- alpha-curve -------------------------------------------------------
struct AlphaArgs {
  Common common;
  int points = 11;
  int threads = 0;
  std::string out;
};

void RunAlpha(const AlphaArgs& a, const Provenance* provenance) {
  if (a.points < 2 || a.points > 1001) {
    throw std::invalid_argument(fmt::format("--points: must be in [2, 1001] (got {})", a.points));
  }
  if (a.threads < 0 || a.threads > 256) {
    throw std::invalid_argument(fmt::format("--threads: must be in [0, 256], 0: all cores (got {})", a.threads));
  }
  const teleop::Model m = LoadModelOrDefault(a.common.model_path);
  const std::unique_ptr<OutputFolder> folder = PrepareOut(a.out, "teleop alpha-curve", provenance);
  const int threads = a.threads > 0 ? a.threads : std::max(1u, std::thread::hardware_concurrency());
  std::atomic<int> done{0};
  std::atomic<bool> stop{false};
  std::thread progress([&] {
    int shown = -1;
    while (!stop) {
      if (done != shown) {
        shown = done;
        std::fprintf(stderr, "\r[teleop alpha-curve] %d/%d points", shown, a.points);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    std::fprintf(stderr, "\r[teleop alpha-curve] %d/%d points\n", done.load(), a.points);
  });
  const auto t0 = std::chrono::steady_clock::now();
  teleop::AlphaCurve c;
  try {
    c = teleop::AnalyseModel(a.common.model_path, [&] { return teleop::ComputeAlphaCurve(m, a.points, threads, &done); });
  } catch (...) {
    stop = true;
    progress.join();
    throw;
  }
  stop = true;
  progress.join();
  nlohmann::json j = teleop::AlphaCurveJson(c);
  j["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  j["threads"] = threads;
  j["model"] = m.name;
  WriteText(folder->File("alpha_curve.json"), j.dump(2) + "\n");
  RunPlot(a.common, {"alpha", folder->File("alpha_curve.json"), folder->temporary_path()});
  folder->Commit();
  std::cout << fmt::format("alpha-curve: case {}, maximum fidelity {:.6g} at alpha {:.3f} ({:.2f} s on {} threads)\n",
                           c.case_name, c.max_fidelity, c.max_alpha, j["seconds"].get<double>(), threads);
  for (const auto& p : c.points) {
    std::cout << fmt::format("  alpha {:.3f}  fidelity_worst {:.6g}  kp {:.6g} N/mm kd {:.6g} N s/mm kf {:.6g}{}\n", p.alpha,
                             p.design.measures.fidelity_worst, p.design.gains.kp / teleop::kMm, p.design.gains.kd / teleop::kMm,
                             p.design.gains.kf, p.design.feasible ? "" : "  (infeasible)");
  }
}

// ---- kalman ------------------------------------------------------------
struct KalmanArgs {
  Common common;
  std::string out;
};

void RunKalman(const KalmanArgs& a, const Provenance* provenance) {
  const teleop::Model m = LoadModelOrDefault(a.common.model_path);
  const std::unique_ptr<OutputFolder> folder = PrepareOut(a.out, "teleop kalman", provenance);
  std::vector<teleop::KalmanComparison> r;
  const nlohmann::json j = teleop::AnalyseModel(a.common.model_path, [&] { return teleop::KalmanReport(m, &r); });
  WriteText(folder->File("kalman.json"), j.dump(2) + "\n");
  RunPlot(a.common, {"kalman", folder->File("kalman.json"), folder->temporary_path()});
  folder->Commit();
  std::cout << "spectral norms and diag(P+) with lengths in mm: mm^2, (mm/s)^2, N^2\n";
  std::cout << fmt::format("{:<22} {:>12} {:>12} {:>12}   diag(P+): x_s v_s F_env x_m v_m F_hop\n", "master/slave",
                           "||P+||", "slave", "master");
  for (const auto& c : r) {
    std::cout << fmt::format("{:<22} {:>12.6g} {:>12.6g} {:>12.6g}  ", c.config.Name(), c.norm_mm, c.slave_norm_mm,
                             c.master_norm_mm);
    const double mm2[6] = {1e6, 1e6, 1.0, 1e6, 1e6, 1.0};  // SI -> mm^2, (mm/s)^2, N^2
    for (int i = 0; i < 6; ++i) std::cout << fmt::format(" {:.4g}", mm2[i] * c.p_post(i, i));
    std::cout << "\n";
  }
  std::cout << "ranking (smallest ||P+|| first): ";
  for (size_t i = 0; i < j["ranking"].size(); ++i) {
    std::cout << (i ? ", " : "") << j["ranking"][i].get<std::string>();
  }
  std::cout << "\n";
}

}  // namespace

void AddTeleopCommands(CLI::App* app, const Provenance* provenance) {
  CLI::App* group = app->add_subcommand(
      "teleop", "Bilateral teleoperation design of thesis ch. 4 (SI units; docs/teleop.md)");
  group->require_subcommand(1);

  auto ev = std::make_shared<EvaluateArgs>();
  CLI::App* e = group->add_subcommand("evaluate", "Measures of one controller: stability, tracking, fidelity");
  AddCommon(e, &ev->common);
  e->add_option("--arch", ev->arch, "perr | kff | pff")->required();
  e->add_option("--kp", ev->kp, "Slave position gain K_p, N/m (SI, as design.json), in [0, 1e9]")->required();
  e->add_option("--kd", ev->kd, "Slave damping gain K_d, N s/m (SI, as design.json), in [0, 1e9]")->required();
  e->add_option("--kf", ev->kf, "Force-feedback gain K_f, in [0, 1e9]")->required();
  e->add_option("--alpha", ev->alpha, "Force-sensor blend a in [0, 1] (pff only)");
  e->add_flag("--json", ev->json, "Print one JSON object");
  e->callback([ev] { RunEvaluate(*ev); });

  auto de = std::make_shared<DesignArgs>();
  CLI::App* d = group->add_subcommand("design", "Gain optimisation (4.19): design.json, Table 4.1 analogue, plots");
  AddCommon(d, &de->common);
  d->add_option("--arch", de->arch, "perr | kff | pff | all")->capture_default_str();
  d->add_option("--alpha", de->alpha, "Blend a for pff, in [0, 1] (default 0.5)");
  d->add_option("--out", de->out, "Output folder")->required();
  d->add_option("--surface-points", de->surface_points, "Grid size of the fidelity surfaces, in [2, 200]")->capture_default_str();
  d->add_flag("--no-plots", de->common.no_plots, "Do not run scripts/plot_teleop.py");
  d->callback([de, provenance] { RunDesign(*de, provenance); });

  auto al = std::make_shared<AlphaArgs>();
  CLI::App* c = group->add_subcommand("alpha-curve", "Best P+FF fidelity against the blend a (4.20): alpha_curve.json, plot");
  AddCommon(c, &al->common);
  c->add_option("--points", al->points, "Values of a evenly on [0, 1], in [2, 1001]")->capture_default_str();
  c->add_option("--threads", al->threads, "Worker threads in [0, 256] (0: all cores)")->capture_default_str();
  c->add_option("--out", al->out, "Output folder")->required();
  c->add_flag("--no-plots", al->common.no_plots, "Do not run scripts/plot_teleop.py");
  c->callback([al, provenance] { RunAlpha(*al, provenance); });

  auto ka = std::make_shared<KalmanArgs>();
  CLI::App* k = group->add_subcommand("kalman", "Kalman-filter comparison of the eight sensor schemes (4.4.2)");
  AddCommon(k, &ka->common);
  k->add_option("--out", ka->out, "Output folder")->required();
  k->add_flag("--no-plots", ka->common.no_plots, "Do not run scripts/plot_teleop.py");
  k->callback([ka, provenance] { RunKalman(*ka, provenance); });

  AddTeleopRunCommands(group, provenance);
  AddTeleopServeCommands(group, provenance);
}

}  // namespace rtw::cli
