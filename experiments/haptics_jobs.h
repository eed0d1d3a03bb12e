// `rtwin haptics paradigms | reduce | local | multirate` as library calls
// (docs/haptics.md): typed options and results, the reports and the data
// files of the jobs, for the CLI layer (cli/haptics_commands.cc) and the
// Python package (python/src/haptics_bindings.cc) alike.
//
// Each Run* function computes everything in memory; the Write* functions put
// the job's JSON files into an rtw::OutputFolder the caller commits (after
// its plots, scripts/plot_haptics.py, where it draws them). A bad option
// throws rtw::OptionError naming its field, the name the front ends give the
// option ("layers: ..."; the CLI names its flag, Python the keyword
// argument); the words of the front ends ("all", "scaled", "flex") are parsed
// there by the Parse* helpers below. SI units: m, N, s, Hz, Pa.
#ifndef RTW_EXPERIMENTS_HAPTICS_JOBS_H_
#define RTW_EXPERIMENTS_HAPTICS_JOBS_H_

#include <complex>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "rtwin/experiments/flex_tissue.h"
#include "rtwin/haptics/lem.h"
#include "rtwin/haptics/linear_model.h"
#include "rtwin/haptics/local_model.h"
#include "rtwin/haptics/multirate.h"
#include "rtwin/haptics/paradigms.h"
#include "rtwin/haptics/reduction.h"
#include "rtwin/src/base/output.h"

namespace rtw::experiments {

// ---- JSON of the haptics jobs' files ------------------------------------
nlohmann::json MatrixJson(const Eigen::MatrixXd& m);  // array of rows
// The state coordinates of a written tissue model, which give its units
// (inputs m, outputs N in both).
enum class LtiCoordinates {
  // LinearModelFromMatrices' z = [q; w]: the free nodes' displacements (m)
  // and their shifted velocities (m/s).
  kMesh,
  // Balanced coordinates (balanced truncation): equal controllability and
  // observability Gramians, diagonal in N/m, make every state sqrt(N m s).
  kBalanced,
};
// A linear tissue model (A..E, states, the convention) as in reduced.json,
// each matrix K with its K_units {"rows", "columns"} (docs/haptics.md).
nlohmann::json SystemJson(const haptics::TissueLti& g, const std::string& what, LtiCoordinates coordinates);
// The slab block of a report (mesh, material, contact node).
nlohmann::json SlabJson(const haptics::Slab& s);
// Magnitude (dB of N/m) and unwrapped phase (deg) per channel (row-major
// output x input) of a system over a frequency grid, for plot_haptics.py.
nlohmann::json BodeJson(const std::string& name, const std::string& style, const std::vector<Eigen::MatrixXcd>& G);
// Largest relative error of the normal-normal response over [w_lo, w_hi] (rad/s).
double BandError(const std::vector<double>& w, const std::vector<Eigen::MatrixXcd>& g,
                 const std::vector<Eigen::MatrixXcd>& ref, double w_lo, double w_hi);
std::vector<double> LogGrid(double lo, double hi, int n);
// The names of the four channels of a 2 x 2 response.
extern const char* const kResponseChannels[4];
// Local model options of the slab: `layers` around the contact, its top
// surface free.
haptics::LocalModelOptions SlabLocalOptions(const haptics::Slab& s, int layers, haptics::LocalKind kind);

// j.dump(1) and a newline into `path`, the format of every JSON file of the
// haptics jobs; std::runtime_error on a write error.
void WriteJobJson(const std::string& path, const nlohmann::json& j);

// ---- words of the front ends ------------------------------------------------
// `option` names what the user typed, for the message; else
// std::invalid_argument "<option>: '<word>' is not one of ...".
// "zoh" | "lpf" | "local" | "reduced", or "all": the four in that order.
std::vector<haptics::MultirateParadigm> ParseMultirateParadigms(const std::string& word, const char* option);
// "fixed" (Fig. 6.8) | "scaled" (Fig. 6.10).
haptics::LocalKind ParseLocalKind(const std::string& word, const char* option);
const char* LocalKindName(haptics::LocalKind kind);

// The tissue of `haptics multirate`: the lumped element slab or the twin's
// MuJoCo flex pad.
enum class HapticsTissue { kLem, kFlex };
HapticsTissue ParseHapticsTissue(const std::string& word, const char* option);  // "lem" | "flex"

// The flex pad's size (cells [2, 16], vertices_per_cell [1, 8], at most a
// 49 x 49 x 3 vertex grid; flex_tissue.h) and the
// reduced paradigm's settings (order, rel_tol, relinearize_every), each
// naming its field; the pad's own checks are ValidateFlexPadOptions'.
void CheckFlexPadJobOptions(const FlexPadOptions& pad);
void CheckFlexReducedJobOptions(const FlexReducedOptions& reduced);

// The slab of the haptics jobs: haptics::MakeSlab, a bad option
// std::invalid_argument "slab: <field>: ...".
haptics::Slab MakeJobSlab(const haptics::SlabOptions& o);

// ---- haptics paradigms ----------------------------------------------------
struct HapticsParadigmsOptions {
  haptics::ParadigmOptions o;
  bool sweep = false;  // also sweep the model rate (5 Hz to the haptic rate)
};
struct HapticsParadigmsResult {
  haptics::ParadigmRun run;
  nlohmann::json report, trace;
  nlohmann::json sweep;  // sweep.json's data; null without the sweep
};
// The four paradigms of thesis 6.1 on the skin spring; a bad option
// std::invalid_argument "paradigms: <field>: ...".
HapticsParadigmsResult RunHapticsParadigms(const HapticsParadigmsOptions& o);
// trace.json, sweep.json (with the sweep), report.json into `out`.
void WriteHapticsParadigms(const HapticsParadigmsResult& r, OutputFolder* out);

// ---- haptics reduce -------------------------------------------------------
struct HapticsReduceOptions {
  haptics::SlabOptions slab;
  int order = 0;       // of the reduced model, at most the full order; 0: by tol
  double tol = 1e-6;   // the bound 2 sum(tail HSV) <= tol ||G||inf, > 0
};
struct HapticsReduceResult {
  haptics::Slab slab;
  haptics::TissueLti full;       // linearised at rest
  haptics::Reduction reduction;  // balanced truncation
  nlohmann::json report, bode, states;  // report.json, bode.json, states.json (Fig. 6.6)
};
// Balanced truncation of the linearised slab (thesis 6.3).
HapticsReduceResult RunHapticsReduce(const HapticsReduceOptions& o);
// full.json, reduced.json, bode.json, states.json, report.json into `out`.
void WriteHapticsReduce(const HapticsReduceResult& r, OutputFolder* out);

// ---- haptics local --------------------------------------------------------
struct HapticsLocalOptions {
  haptics::SlabOptions slab;
  int layers = 1;  // of nodes around the instrument, [1, 20]
};
// One model's agreement with the full slab (report.json's entry).
struct LocalModelSummary {
  std::string name;  // local_fixed, local_scaled, reduced_same_order
  int states = 0;
  double dc_gain_ratio = 0, max_rel_error_10_1000hz = 0, hinf_error = 0;  // -, -, N/m
};
struct HapticsLocalResult {
  std::vector<LocalModelSummary> models;  // local_fixed, local_scaled, reduced_same_order
  nlohmann::json report, bode, chain_bode, scaling, local_fixed, local_scaled;
};
// Local models of thesis 6.4 against the full and the balanced reduced slab,
// the four-layer chain and the block scaling.
HapticsLocalResult RunHapticsLocal(const HapticsLocalOptions& o);
// bode.json, chain_bode.json, scaling.json, local_fixed.json,
// local_scaled.json, report.json into `out`.
void WriteHapticsLocal(const HapticsLocalResult& r, OutputFolder* out);

// ---- haptics multirate ----------------------------------------------------
struct HapticsMultirateOptions {
  HapticsTissue tissue = HapticsTissue::kLem;
  // Rates, stimulus, duration (its paradigm, local and reduced are set per run).
  haptics::MultirateOptions o;
  std::vector<haptics::MultirateParadigm> paradigms = {
      haptics::MultirateParadigm::kZoh, haptics::MultirateParadigm::kLpf, haptics::MultirateParadigm::kLocal,
      haptics::MultirateParadigm::kReduced};  // run in this order, not empty
  // lem: the slab, the local model (layers [1, 20]) and the reduced model's
  // order ([1, 10000], balanced truncation at rest).
  haptics::SlabOptions slab;
  haptics::LocalKind local_kind = haptics::LocalKind::kFixed;
  int layers = 1, order = 20;
  // flex: the pad and its reduced paradigm.
  FlexPadOptions pad;
  FlexReducedOptions flex_reduced;
};
// Checks the options that name a field (paradigms, layers, order, cells,
// vertices_per_cell; flex: flex_reduced's); the rates and the stimulus are
// checked by the run ("multirate: <field>: ...").
void CheckHapticsMultirateOptions(const HapticsMultirateOptions& o);

struct HapticsMultirateResult {
  std::vector<haptics::MultirateParadigm> paradigms;  // as run
  std::vector<haptics::MultirateRun> runs;            // one per paradigm
  int pad_vertices = 0;                               // flex only
  nlohmann::json report, trace;
};
// progress(what, done, total): the paradigm (or "flex pad") and its steps.
using JobProgress = std::function<void(const std::string& what, int done, int total)>;
// The multirate loop over the nonlinear lumped element slab or the twin's
// MuJoCo flex pad.
HapticsMultirateResult RunHapticsMultirate(const HapticsMultirateOptions& o, const JobProgress& progress = {});
// trace.json, report.json into `out`.
void WriteHapticsMultirate(const HapticsMultirateResult& r, OutputFolder* out);

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_HAPTICS_JOBS_H_
