// The haptics jobs as library calls (haptics_jobs.h).
#include "rtwin/experiments/haptics_jobs.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <fstream>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/haptics/paradigms.h"
#include "rtwin/haptics/reduction.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/json_file.h"

namespace rtw::experiments {
namespace {
// The largest slab (NX x NY elements) of a haptics job: MakeJobSlab.
constexpr long kMaxJobSlabElements = 576;
}  // namespace

using json = nlohmann::json;

nlohmann::json MatrixJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (int i = 0; i < m.rows(); ++i) {
    json r = json::array();
    for (int j = 0; j < m.cols(); ++j) r.push_back(m(i, j));
    rows.push_back(r);
  }
  return rows;
}


json SystemJson(const haptics::TissueLti& g, const std::string& what, LtiCoordinates coordinates) {
  // Units of z and dz/dt per state, of u and du/dt per input, of y per output.
  const int n = g.states(), m = g.inputs(), p = g.outputs();
  std::vector<std::string> z, dz;
  if (coordinates == LtiCoordinates::kMesh) {
    assert(n % 2 == 0);
    z.assign(n / 2, "m");
    z.resize(n, "m/s");
    dz.assign(n / 2, "m/s");
    dz.resize(n, "m/s^2");
  } else {
    z.assign(n, "sqrt(N m s)");
    dz.assign(n, "sqrt(N m/s)");
  }
  const std::vector<std::string> u(m, "m"), du(m, "m/s"), y(p, "N");
  auto units = [](const std::vector<std::string>& rows, const std::vector<std::string>& columns) {
    return json{{"rows", rows}, {"columns", columns}};
  };
  return {{"description", what},
          {"convention", "dz/dt = A z + B u, y = C z + D u + E du/dt; u: instrument displacement "
                         "[x tangential, y normal] (m), y: tissue force on the instrument [x, y] (N); "
                         "matrices as arrays of rows; K_units: the units of the vector K's result (rows) "
                         "and of the vector it multiplies (columns), entry (i, j) in rows[i] / columns[j]"},
          {"units", {{"states", "count"}}},
          {"states", n},
          {"A", MatrixJson(g.A)},
          {"A_units", units(dz, z)},
          {"B", MatrixJson(g.B)},
          {"B_units", units(dz, u)},
          {"C", MatrixJson(g.C)},
          {"C_units", units(y, z)},
          {"D", MatrixJson(g.D)},
          {"D_units", units(y, u)},
          {"E", MatrixJson(g.E)},
          {"E_units", units(y, du)}};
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
          {"contact_position_m", {s.mesh.rest(0, s.contact), s.mesh.rest(1, s.contact)}},
          {"units", {{"elements", "count"}, {"nodes", "count"}, {"poisson", "1"},
                     {"contact_node", "node index i + (nx + 1) j from 0, j from the bottom edge"}}}};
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

const char* const kResponseChannels[4] = {"Tangential displacement to tangential force",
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

void WriteJobJson(const std::string& path, const json& j) {
  std::ofstream f(path);
  f << j.dump(1) << "\n";
  if (!f.good()) throw std::runtime_error("cannot write " + path);
}

// ---- words of the front ends --------------------------------------------------
std::vector<haptics::MultirateParadigm> ParseMultirateParadigms(const std::string& word, const char* option) {
  using haptics::MultirateParadigm;
  if (word == "all") {
    return {MultirateParadigm::kZoh, MultirateParadigm::kLpf, MultirateParadigm::kLocal, MultirateParadigm::kReduced};
  }
  for (MultirateParadigm p :
       {MultirateParadigm::kZoh, MultirateParadigm::kLpf, MultirateParadigm::kLocal, MultirateParadigm::kReduced}) {
    if (word == haptics::ToString(p)) return {p};
  }
  throw std::invalid_argument(fmt::format("{}: '{}' is not one of zoh, lpf, local, reduced, all", option, word));
}

haptics::LocalKind ParseLocalKind(const std::string& word, const char* option) {
  if (word == "fixed") return haptics::LocalKind::kFixed;
  if (word == "scaled") return haptics::LocalKind::kScaled;
  throw std::invalid_argument(fmt::format("{}: '{}' is not one of fixed, scaled", option, word));
}

const char* LocalKindName(haptics::LocalKind kind) { return kind == haptics::LocalKind::kScaled ? "scaled" : "fixed"; }

HapticsTissue ParseHapticsTissue(const std::string& word, const char* option) {
  if (word == "lem") return HapticsTissue::kLem;
  if (word == "flex") return HapticsTissue::kFlex;
  throw std::invalid_argument(fmt::format("{}: '{}' is not one of lem, flex", option, word));
}

void CheckFlexPadJobOptions(const FlexPadOptions& pad) { ValidateFlexPadOptions(pad); }

void CheckFlexReducedJobOptions(const FlexReducedOptions& reduced) {
  try {
    ValidateFlexReducedOptions(reduced);
  } catch (const std::invalid_argument& e) {
    // "field: detail", the field the front ends' name (order, rel_tol, ...).
    const std::string what = e.what();
    const std::size_t colon = what.find(": ");
    if (colon == std::string::npos) throw;
    throw OptionError(what.substr(0, colon), what.substr(colon + 2));
  }
}

// Balanced truncation (reduce, local and the multirate's local and reduced
// paradigms) needs a stable slab: without dampers its modes sit on the
// imaginary axis (the library said "BalancedTruncation: the system is not
// stable", naming no option).
namespace {
void RequireDampedSlab(const haptics::SlabOptions& o, const char* what) {
  if (!(o.damping_time_s > 0)) {
    throw OptionError("damping_time_s", fmt::format("must be > 0 for {} (an undamped slab is not stable: it has no "
                                                    "balanced truncation)", what));
  }
}
}  // namespace

haptics::Slab MakeJobSlab(const haptics::SlabOptions& o) {
  // Every job linearises the slab and reduces it with dense matrices of its
  // full order, about 4 (NX + 1) NY states (n^2 doubles each, n^3 work): at
  // most 576 elements (24x24, 2400 states, 46 MB a matrix).
  if (static_cast<long>(o.nx) * o.ny > kMaxJobSlabElements) {
    throw OptionError("mesh", fmt::format("NX x NY must be at most {} elements, 24x24 (got {}x{})",
                                          kMaxJobSlabElements, o.nx, o.ny));
  }
  try {
    return haptics::MakeSlab(o);
  } catch (const OptionError&) {
    throw;  // names its field: the front ends print their flag or keyword
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("slab: {}", e.what()));
  }
}

// ---- haptics paradigms --------------------------------------------------------
namespace {

json ParadigmTable(const haptics::ParadigmRun& r) {
  json t;
  for (const auto& p : r.paradigms) {
    t[p.name] = {{"snr_db", p.snr_db}, {"snr_aligned_db", p.snr_aligned_db}, {"lag_ms", p.lag_ms}};
  }
  return t;
}

}  // namespace

HapticsParadigmsResult RunHapticsParadigms(const HapticsParadigmsOptions& options) {
  const haptics::ParadigmOptions& o = options.o;
  HapticsParadigmsResult result;
  haptics::ParadigmRun& run = result.run;
  try {
    run = haptics::RunParadigms(o);
  } catch (const OptionError&) {
    throw;  // names its field: the front ends print their flag or keyword
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("paradigms: {}", e.what()));
  }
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
      {"paradigms", ParadigmTable(run)},
      {"units", {{"options.force_quantum_n", "N"}}}};
  json& sweep_plot = result.sweep;
  if (options.sweep) {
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
  trace["units"] = {{"force_n.*", "N"}, {"reference_force_n", "N"}};
  result.report = std::move(report);
  result.trace = std::move(trace);
  return result;
}

void WriteHapticsParadigms(const HapticsParadigmsResult& r, OutputFolder* out) {
  // Every number of these files is a measured quantity: none may be NaN or
  // infinite (JSON would say null); checked before anything is written.
  RequireFiniteJson(r.trace, "haptics paradigms: trace.json");
  if (!r.sweep.is_null()) RequireFiniteJson(r.sweep, "haptics paradigms: sweep.json");
  RequireFiniteJson(r.report, "haptics paradigms: report.json");
  WriteJobJson(out->File("trace.json"), r.trace);
  if (!r.sweep.is_null()) WriteJobJson(out->File("sweep.json"), r.sweep);
  WriteJobJson(out->File("report.json"), r.report);
}

// ---- haptics reduce -----------------------------------------------------------
HapticsReduceResult RunHapticsReduce(const HapticsReduceOptions& options) {
  if (options.order < 0 || options.order > 10000) {
    throw OptionError("order", fmt::format("must be in [0, 10000], 0: from tol (got {})", options.order));
  }
  if (!(options.tol > 0 && options.tol <= 1)) throw OptionError("tol", fmt::format("must be in (0, 1] (got {:g})", options.tol));
  HapticsReduceResult result;
  result.slab = MakeJobSlab(options.slab);  // its ranges first
  RequireDampedSlab(options.slab, "the reduction");
  const haptics::Slab& s = result.slab;
  result.full = haptics::LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
  const haptics::TissueLti& full = result.full;
  if (options.order > full.states()) {
    throw OptionError("order", fmt::format("{} is above the full order {}", options.order, full.states()));
  }
  result.reduction = haptics::ReduceBalanced(full, options.order, options.tol);
  const haptics::Reduction& red = result.reduction;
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
                 {"wall_time_s", red.wall_time_s},
                 // The gain of the displacement-to-force map: N/m (Hankel
                 // values, norms and the bound alike).
                 {"units", {{"hsv", "N/m"}, {"hinf_full", "N/m"}, {"hinf_error", "N/m"}, {"error_bound", "N/m"},
                            {"hinf_error_relative", "1"}}}};
  const auto w = LogGrid(0.1, 1e4, 200);
  const auto gf = haptics::FrequencyResponse(full, w), gr = haptics::FrequencyResponse(red.reduced, w);
  json bode = {{"title", fmt::format("Full (order {}) and reduced (order {}) slab (thesis Fig. 6.5)",
                                     full.states(), red.reduced.states())},
               {"w_rad_s", w},
               {"channels", json(std::vector<std::string>(kResponseChannels, kResponseChannels + 4))},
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
                {"height_mm", 1e3 * s.options.width_m / s.options.nx * s.options.ny}, {"states", states},
                {"units", {{"nx", "count"}, {"ny", "count"}, {"states", "1"}}}};
  result.report = std::move(report);
  result.bode = std::move(bode);
  result.states = std::move(shape);
  return result;
}

void WriteHapticsReduce(const HapticsReduceResult& r, OutputFolder* out) {
  RequireFiniteJson(r.bode, "haptics reduce: bode.json");
  RequireFiniteJson(r.states, "haptics reduce: states.json");
  RequireFiniteJson(r.report, "haptics reduce: report.json");
  WriteJobJson(out->File("full.json"), SystemJson(r.full, "linearised slab, full order", LtiCoordinates::kMesh));
  WriteJobJson(out->File("reduced.json"),
               SystemJson(r.reduction.reduced, "balanced truncation", LtiCoordinates::kBalanced));
  WriteJobJson(out->File("bode.json"), r.bode);
  WriteJobJson(out->File("states.json"), r.states);
  WriteJobJson(out->File("report.json"), r.report);
}

// ---- haptics local ----------------------------------------------------------
HapticsLocalResult RunHapticsLocal(const HapticsLocalOptions& options) {
  const int layers = options.layers;
  if (layers < 1 || layers > 20) throw OptionError("layers", fmt::format("must be in [1, 20] (got {})", layers));
  const haptics::Slab s = MakeJobSlab(options.slab);  // its ranges first
  RequireDampedSlab(options.slab, "the local model");
  const Eigen::VectorXd x0 = s.mesh.RestVector();
  const haptics::TissueLti full = haptics::LinearizeLem(s.mesh, x0, {s.contact});
  const auto fixed = haptics::BuildLocalModel(s.mesh, x0, s.contact,
                                              SlabLocalOptions(s, layers, haptics::LocalKind::kFixed));
  const auto scaled = haptics::BuildLocalModel(s.mesh, x0, s.contact,
                                               SlabLocalOptions(s, layers, haptics::LocalKind::kScaled));
  const haptics::Reduction red = haptics::ReduceBalanced(full, fixed.lti.states(), 0);
  const auto w = LogGrid(0.1, 1e4, 200);
  const auto gf = haptics::FrequencyResponse(full, w), g1 = haptics::FrequencyResponse(fixed.lti, w),
             g2 = haptics::FrequencyResponse(scaled.lti, w), gr = haptics::FrequencyResponse(red.reduced, w);
  const double lo = 2 * std::numbers::pi * 10, hi = 2 * std::numbers::pi * 1000;
  const Eigen::MatrixXd dcf = haptics::DcGain(full);
  HapticsLocalResult run;
  auto entry = [&](const char* name, const haptics::TissueLti& g, const std::vector<Eigen::MatrixXcd>& G,
                   const std::string& what) {
    const Eigen::MatrixXd dc = haptics::DcGain(g);
    const LocalModelSummary m{name, g.states(), dc(1, 1) / dcf(1, 1), BandError(w, G, gf, lo, hi),
                              haptics::HinfError(full, g)};
    run.models.push_back(m);
    return json{{"description", what},
                {"states", m.states},
                {"dc_gain_normal_n_per_m", dc(1, 1)},
                {"dc_gain_ratio", m.dc_gain_ratio},
                {"max_rel_error_10_1000hz", m.max_rel_error_10_1000hz},
                {"max_rel_error_all", BandError(w, G, gf, 0, 1e300)},
                {"hinf_error", m.hinf_error}};
  };
  json report = {
      {"command", "haptics local"},
      {"slab", SlabJson(s)},
      {"layers", layers},
      {"error_measure", "normal-normal |G - G_full| / |G_full|; hinf_error: ||G_full - G||inf of the proper parts (N/m)"},
      {"full", {{"states", full.states()}, {"dc_gain_normal_n_per_m", dcf(1, 1)}}},
      {"local_fixed", entry("local_fixed", fixed.lti, g1, "Fig. 6.8: nodes within the layers free, the rest held")},
      {"local_scaled",
       entry("local_scaled", scaled.lti, g2, "Fig. 6.10: outer connections scaled (6.4.2), masses scaled")},
      {"reduced_same_order",
       entry("reduced_same_order", red.reduced, gr, "balanced truncation with the local model's order")},
      // dc_gain_normal_n_per_m ends as a length would (_m): its unit is
      // stated here, N/m (the key is kept for its readers).
      {"units", {{"layers", "count"}, {"*.states", "count"}, {"*.max_rel_error_*", "1"}, {"*.hinf_error", "N/m"},
                 {"chain.dc_gain_*", "N/m"}, {"*.dc_gain_normal_n_per_m", "N/m"}}}};
  // Fig. 6.16: block stiffness against mesh density.
  json scaling = {{"layers", json::array()}, {"1d", json::array()}, {"2d", json::array()}, {"3d", json::array()}};
  for (int d = 1; d <= 8; ++d) {
    scaling["layers"].push_back(d);
    scaling["1d"].push_back(haptics::BlockScaling(1, d));
    scaling["2d"].push_back(haptics::BlockScaling(2, d));
    scaling["3d"].push_back(d <= 6 ? haptics::BlockScaling(3, d) : NAN);
  }
  // Block stiffness over one element's: a ratio.
  scaling["units"] = {{"layers", "count"}, {"1d", "1"}, {"2d", "1"}, {"3d", "1"}};
  report["block_scaling"] = scaling;
  // Fig. 6.15: the four-layer chain and its two local models (thesis 6.6, 6.10, 6.12).
  const double m = 1e-3, k = 100, b = 0.2;
  const haptics::LemMesh chain = haptics::Chain(3, m, k, b);
  const haptics::TissueLti cf = haptics::LinearizeLem(chain, chain.RestVector(), {0});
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
  json bode = {{"title", fmt::format("Local models ({} layer(s)) against the full slab (Figs. 6.9, 6.11)", layers)},
               {"w_rad_s", w},
               {"channels", json(std::vector<std::string>(kResponseChannels, kResponseChannels + 4))},
               {"systems",
                {BodeJson(fmt::format("full ({})", full.states()), "--", gf),
                 BodeJson(fmt::format("local, fixed ({})", fixed.lti.states()), "-", g1),
                 BodeJson(fmt::format("local, scaled ({})", scaled.lti.states()), "-.", g2),
                 BodeJson(fmt::format("balanced ({})", red.reduced.states()), ":", gr)}}};
  run.report = std::move(report);
  run.bode = std::move(bode);
  run.chain_bode = std::move(chain_bode);
  run.scaling = std::move(scaling);
  run.local_fixed = SystemJson(fixed.lti, "local model, held boundary", LtiCoordinates::kMesh);
  run.local_scaled = SystemJson(scaled.lti, "local model, scaled boundary", LtiCoordinates::kMesh);
  return run;
}

void WriteHapticsLocal(const HapticsLocalResult& r, OutputFolder* out) {
  WriteJobJson(out->File("bode.json"), r.bode);
  WriteJobJson(out->File("chain_bode.json"), r.chain_bode);
  WriteJobJson(out->File("scaling.json"), r.scaling);
  WriteJobJson(out->File("local_fixed.json"), r.local_fixed);
  WriteJobJson(out->File("local_scaled.json"), r.local_scaled);
  WriteJobJson(out->File("report.json"), r.report);
}

// ---- haptics multirate ------------------------------------------------------
void CheckHapticsMultirateOptions(const HapticsMultirateOptions& a) {
  if (a.paradigms.empty()) throw OptionError("paradigm", "no paradigm given");
  if (a.layers < 1 || a.layers > 20) throw OptionError("layers", fmt::format("must be in [1, 20] (got {})", a.layers));
  if (a.order < 1 || a.order > 10000) throw OptionError("order", fmt::format("must be in [1, 10000] (got {})", a.order));
  CheckFlexPadJobOptions(a.pad);
  if (a.tissue == HapticsTissue::kFlex) {
    CheckFlexReducedJobOptions(a.flex_reduced);
    CheckFlexPadWork(a.pad, a.o.duration_s, a.o.haptic_rate_hz);
  }
}

void WriteHapticsMultirate(const HapticsMultirateResult& r, OutputFolder* out) {
  WriteJobJson(out->File("trace.json"), r.trace);
  WriteJobJson(out->File("report.json"), r.report);
}

namespace {

// `haptics multirate` on the flex pad (options checked).
HapticsMultirateResult RunFlexMultirateJob(const HapticsMultirateOptions& a, const JobProgress& progress) {
  const std::vector<haptics::MultirateParadigm>& ps = a.paradigms;
  haptics::MultirateOptions o = a.o;
  o.paradigm = haptics::MultirateParadigm::kZoh;
  try {
    haptics::ValidateMultirateOptions(o);
    ValidateFlexPadOptions(a.pad);
    if (o.depth_m + o.amplitude_m >= 0.8 * a.pad.thickness_m) {
      throw OptionError("depth", "depth + amplitude must stay below 80% of the pad's thickness");
    }
  } catch (const OptionError&) {
    throw;  // names its field: the front ends print their flag or keyword
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("multirate: {}", e.what()));
  }
  std::vector<haptics::MultirateRun> runs = RunFlexMultirate(a.pad, o, ps, [&](int done, int total) {
    if (progress) progress("flex pad", done, total);
  }, a.flex_reduced);
  const FlexPad probe(a.pad, 1.0 / o.haptic_rate_hz);
  json table = json::object(), plot_runs = json::array();
  for (size_t k = 0; k < runs.size(); ++k) {
    const haptics::MultirateRun& r = runs[k];
    const std::string name = haptics::ToString(ps[k]);
    table[name] = {{"snr_db", r.snr_normal_db},
                       {"lag_ms", r.lag_normal_ms},
                       {"snr_tangential_db", r.snr_tangential_db},
                       {"lag_tangential_ms", r.lag_tangential_ms},
                       {"intersample_states", r.local_states},
                       {"full_updates", r.full_updates},
                       {"mean_full_update_cpu_s", r.full_update_s},
                       {"mean_haptic_step_cpu_s", r.haptic_step_s},
                       {"mean_reference_step_cpu_s", r.reference_step_s}};
    if (ps[k] == haptics::MultirateParadigm::kReduced) {
      table[name]["linearizations"] = r.linearizations;
      table[name]["rejected_linearizations"] = r.rejected_linearizations;
      table[name]["mean_linearize_cpu_s"] = r.linearize_s;
    }
    json fn = {{"normal", json::array()}, {"tangential", json::array()}};
    for (const auto& f : r.multirate_n) {
      fn["normal"].push_back(f.y());
      fn["tangential"].push_back(f.x());
    }
    plot_runs.push_back({{"paradigm", name}, {"force_n", fn}});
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
                          {"poisson", a.pad.poisson}, {"probe_radius_m", a.pad.probe_radius_m},
                          {"units", {{"cells", "count"}, {"vertices_per_cell", "count"}, {"vertices", "count"},
                                     {"dofs", "count"}, {"poisson", "1"}}}}},
                 {"full_model", "the MuJoCo flex pad with a timestep of 1 / model rate, one step per update; local: "
                                "tangent dF/dp of that step by finite differences, f = f_k + K (p - p_k); reduced: "
                                "the pad at the haptic rate linearised at the slow pad's state (mjd_transitionFD), "
                                "balanced truncation, run on p - p_k from zero state at each update"},
                 {"reduced_model", {{"order", a.flex_reduced.order}, {"rel_tol", a.flex_reduced.rel_tol},
                                    {"relinearize_every", a.flex_reduced.relinearize_every},
                                    {"note", "order 0: the smallest order with 2 sum(tail HSV) <= rel_tol max(|G(1)|, |G(-1)|)"}}},
                 {"reference", fmt::format("the same pad stepped by MuJoCo at {} Hz", o.haptic_rate_hz)},
                 {"haptic_rate_hz", o.haptic_rate_hz},
                 {"model_rate_hz", o.model_rate_hz},
                 {"stimulus", fmt::format("sphere indentation r(t) ({} + {} sin 2 pi {} t) m, tangential {} sin(2 pi {} t) m",
                                          o.depth_m, o.amplitude_m, o.frequency_hz, o.tangential_m, 0.7 * o.frequency_hz)},
                 {"definitions", "snr_db, lag_ms: normal force against the reference, as in haptics paradigms"},
                 {"paradigms", table},
                 {"units", {{"reduced_model.rel_tol", "1"}, {"reduced_model.relinearize_every", "count"},
                            {"paradigms.*.full_updates", "count"}, {"paradigms.*linearizations", "count"}}}};
  json trace = {{"time_s", runs.front().time_s}, {"haptic_rate_hz", o.haptic_rate_hz},
                {"model_rate_hz", o.model_rate_hz}, {"reference_n", ref}, {"runs", plot_runs},
                {"units", {{"reference_n.*", "N"}, {"runs.force_n.*", "N"}}}};
  HapticsMultirateResult run;
  run.paradigms = ps;
  run.runs = std::move(runs);
  run.report = std::move(report);
  run.trace = std::move(trace);
  run.pad_vertices = probe.vertices();
  return run;
}

// `haptics multirate` on the lumped element slab (options checked).
HapticsMultirateResult RunLemMultirateJob(const HapticsMultirateOptions& a, const JobProgress& progress) {
  const haptics::Slab s = MakeJobSlab(a.slab);  // its ranges first
  for (haptics::MultirateParadigm p : a.paradigms) {
    if (p == haptics::MultirateParadigm::kLocal || p == haptics::MultirateParadigm::kReduced) {
      RequireDampedSlab(a.slab, "the local and reduced paradigms");
    }
  }
  const std::vector<haptics::MultirateParadigm>& ps = a.paradigms;
  haptics::MultirateOptions o = a.o;
  o.local = SlabLocalOptions(s, a.layers, a.local_kind);
  try {
    haptics::ValidateMultirateOptions(o);
    const double height = a.slab.width_m * a.slab.ny / a.slab.nx;
    if (o.depth_m + o.amplitude_m >= 0.8 * height) {
      throw OptionError("depth", fmt::format("depth + amplitude must stay below 80% of the slab's height, {:g} m "
                                             "(got {:g} + {:g} m)",
                                             height, o.depth_m, o.amplitude_m));
    }
  } catch (const OptionError&) {
    throw;  // names its field: the front ends print their flag or keyword
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("multirate: {}", e.what()));
  }
  haptics::TissueLti reduced;
  json reduced_info;
  for (haptics::MultirateParadigm p : ps) {
    if (p != haptics::MultirateParadigm::kReduced) continue;
    const haptics::TissueLti full = haptics::LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
    const auto red = haptics::ReduceBalanced(full, std::min(a.order, full.states()), 0);
    reduced = red.reduced;
    reduced_info = {{"full_order", full.states()}, {"order", reduced.states()}, {"hinf_error", red.hinf_error},
                    {"linearisation", "rest configuration (computed once)"}};
  }
  o.reduced = &reduced;
  json plot_runs = json::array(), table = json::object();
  HapticsMultirateResult run;
  for (haptics::MultirateParadigm p : ps) {
    const std::string n = haptics::ToString(p);
    o.paradigm = p;
    run.runs.push_back(haptics::RunMultirate(s.mesh, s.contact, o, [&](int done, int total) {
      if (progress) progress(n, done, total);
    }));
    const haptics::MultirateRun& last = run.runs.back();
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
  const haptics::MultirateRun& last = run.runs.back();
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
                 {"local_layers", a.layers},
                 {"local_kind", LocalKindName(a.local_kind)},
                 {"stimulus", fmt::format("indentation r(t) ({} + {} sin 2 pi {} t) m, tangential {} sin(2 pi {} t) m",
                                          o.depth_m, o.amplitude_m, o.frequency_hz, o.tangential_m,
                                          0.7 * o.frequency_hz)},
                 {"definitions", "snr_db, lag_ms: normal force against the reference, as in haptics paradigms"},
                 {"paradigms", table},
                 {"units", {{"local_layers", "count"}, {"paradigms.*.full_updates", "count"},
                            {"reduced.hinf_error", "N/m"}}}};
  if (!reduced_info.is_null()) report["reduced"] = reduced_info;
  json trace = {{"time_s", last.time_s}, {"haptic_rate_hz", o.haptic_rate_hz}, {"model_rate_hz", o.model_rate_hz},
                {"reference_n", ref}, {"runs", plot_runs},
                {"units", {{"reference_n.*", "N"}, {"runs.force_n.*", "N"}}}};
  run.paradigms = ps;
  run.report = std::move(report);
  run.trace = std::move(trace);
  return run;
}

}  // namespace

HapticsMultirateResult RunHapticsMultirate(const HapticsMultirateOptions& o, const JobProgress& progress) {
  CheckHapticsMultirateOptions(o);
  return o.tissue == HapticsTissue::kFlex ? RunFlexMultirateJob(o, progress) : RunLemMultirateJob(o, progress);
}

}  // namespace rtw::experiments
