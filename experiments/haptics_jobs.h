// `rtwin haptics local` and `rtwin haptics multirate` as library calls
// (docs/haptics.md): the reports and the data files of the two commands, for
// the CLI layer (cli/haptics_commands.cc) and the Python package
// (python/src/haptics_bindings.cc) alike.
//
// Each Run* function computes everything in memory; Write puts the command's
// JSON files into a folder (each file written to a temporary and renamed).
// The plots are the caller's (scripts/plot_haptics.py). Bad options throw
// std::invalid_argument with the CLI's message. SI units: m, N, s, Hz, Pa.
#ifndef RTW_EXPERIMENTS_HAPTICS_JOBS_H_
#define RTW_EXPERIMENTS_HAPTICS_JOBS_H_

#include <complex>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "experiments/flex_tissue.h"
#include "haptics/lem.h"
#include "haptics/linear_model.h"
#include "haptics/local_model.h"
#include "haptics/multirate.h"

namespace rtw::experiments {

// ---- JSON of the haptics commands' files --------------------------------
nlohmann::json MatrixJson(const Eigen::MatrixXd& m);  // array of rows
// A linear tissue model (A..E, states, the convention) as in reduced.json.
nlohmann::json SystemJson(const haptics::TissueLti& g, const std::string& what);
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

// Creates `out` (and parents); std::invalid_argument "--out DIR: cannot
// create the directory" when it cannot.
std::filesystem::path MakeCommandDir(const std::string& out);
// j.dump(1) into `path` through a temporary file.
void WriteCommandJson(const std::filesystem::path& path, const nlohmann::json& j);

// ---- haptics local --------------------------------------------------------
struct LocalCommandRun {
  nlohmann::json report, bode, chain_bode, scaling, local_fixed, local_scaled;
  // bode.json, chain_bode.json, scaling.json, local_fixed.json,
  // local_scaled.json, report.json into `out`.
  void Write(const std::string& out) const;
};
// Local models of thesis 6.4 (`layers` in [1, 20]) against the full and the
// balanced reduced slab, the four-layer chain and the block scaling.
LocalCommandRun RunLocalCommand(const haptics::Slab& s, int layers);

// ---- haptics multirate ----------------------------------------------------
struct MultirateCommandOptions {
  haptics::MultirateOptions o;                  // rates, stimulus, duration
  std::string paradigm = "all";        // zoh | lpf | local | reduced | all
  std::string local_kind = "fixed";    // fixed | scaled
  int layers = 1, order = 20;          // local model layers; reduced model order
  FlexPadOptions pad;                  // the flex pad (RunFlexMultirateCommand)
  FlexReducedOptions flex_reduced;     // the flex pad's reduced paradigm
};
// Checks the options the CLI's parser checks (paradigm, local_kind, layers
// [1, 20], order [1, 10000], cells [2, 64], vertices_per_cell [1, 8]).
void CheckMultirateCommandOptions(const MultirateCommandOptions& o);

struct MultirateCommandRun {
  nlohmann::json report, trace;
  std::vector<std::string> names;  // the paradigms run, in order
  int pad_vertices = 0;            // flex only
  // trace.json, report.json into `out`.
  void Write(const std::string& out) const;
};
// progress(what, done, total): the paradigm (or "flex pad") and its steps.
using CommandProgress = std::function<void(const std::string& what, int done, int total)>;
// The multirate loop over the nonlinear lumped element slab (--tissue lem).
MultirateCommandRun RunLemMultirateCommand(const haptics::Slab& s, const MultirateCommandOptions& a,
                                           const CommandProgress& progress = {});
// The same over the twin's MuJoCo flex pad (--tissue flex).
MultirateCommandRun RunFlexMultirateCommand(const MultirateCommandOptions& a, const CommandProgress& progress = {});

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_HAPTICS_JOBS_H_
