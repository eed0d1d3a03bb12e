// `rtwin teleop run` and `rtwin teleop compare` as library calls (docs/teleop.md,
// "Teleoperation in the twin"): the option checks, the gains, the trial CSV
// and the report JSON of the palpation experiment of thesis 4.6, for the CLI
// layer (cli/teleop_run_commands.cc) and the Python package
// (python/src/teleop_bindings.cc) alike.
//
// Options are typed (enums, integers, vectors) in the units of the command
// line (delay and jitter in ms, k_hop N/mm as the thesis's operator set,
// forces N, duration s), converted to SI in MakePalpationTrialOptions; a bad option throws rtw::OptionError naming its field
// ("delay_ms: ..."; the CLI names its flag), a bad gains file rtw::InputError.
// Nothing here writes a file except WriteTrialCsv; the callers put the set in
// place with rtw::OutputFolder.
#ifndef RTW_EXPERIMENTS_PALPATION_RUN_H_
#define RTW_EXPERIMENTS_PALPATION_RUN_H_

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtwin/teleop/bilateral.h"
#include "rtwin/experiments/palpation_trial.h"
#include "rtwin/twin/palpation.h"

namespace rtw::experiments {

// The options both commands share.
struct PalpationCommonOptions {
  double delay_ms = 0.0, jitter_ms = 0.0, loss = 0.0;  // one-way channel: ms, ms, probability
  std::uint64_t seed = 1;
  double weber = teleop::ObserverOptions{}.weber;
  double target_force = teleop::OperatorOptions{}.target_force;  // N
  double k_hop = teleop::OperatorOptions{}.k_hop / teleop::kMm;  // N/mm (1.51; SI in TrialOptions)
  double scale = 1.0;                                    // slave m per master m
  double duration = 10.0;                                // s
};

// Throws std::invalid_argument naming the first bad option.
void CheckPalpationCommon(const PalpationCommonOptions& c);

// The trial options of one run (the operator's timeline scaled to duration).
TrialOptions MakePalpationTrialOptions(const PalpationCommonOptions& c, teleop::ControllerKind kind, const teleop::Gains& g,
                                       std::uint64_t seed);

// Words of the front ends (`option` names what the user typed, for the
// message): "perr" | "kff" | "pff" | "probe"; else std::invalid_argument
// "<option>: unknown controller ...".
teleop::ControllerKind ParseControllerOption(const std::string& s, const char* option);
// "8" | "10" | "12" | "14" (rod depth, mm); else std::invalid_argument.
int ParseSampleDepth(const std::string& s, const char* option);
// The items of a comma-separated list, blanks around them trimmed.
std::vector<std::string> SplitWordList(const std::string& list);
// Lists of the above words, each item once, not empty.
std::vector<teleop::ControllerKind> ParseControllerList(const std::vector<std::string>& words, const char* option);
std::vector<int> ParseSampleList(const std::vector<std::string>& words, const char* option);

// Gains of `kind` (SI) from a design.json of `rtwin teleop design`
// (designs.<arch>) or one design object (with "arch"); InputError naming the
// file and field. Gains are SI where the design or the file says "units":
// "SI", else the thesis's N/mm, N s/mm of earlier design.json files.
teleop::Gains LoadPalpationGains(const std::string& path, teleop::ControllerKind kind);
// The design tools' optimum for the controller's architecture (P+FF at alpha
// 0.5); all zero for the probe.
teleop::Gains DesignedPalpationGains(teleop::ControllerKind kind);
// {kp_N_per_mm, kd_N_s_per_mm, kf, alpha} of SI gains (shown in N/mm as the
// names say), null for the probe.
nlohmann::json PalpationGainsJson(teleop::ControllerKind kind, const teleop::Gains& g);

// trial.csv of `rtwin teleop run` (units in its header; docs/formats.md).
void WriteTrialCsv(const std::string& path, const PalpationTrialResult& r, const std::string& what);

// ---- run ---------------------------------------------------------------
struct TeleopRunOptions {
  PalpationCommonOptions common;
  teleop::ControllerKind controller = teleop::ControllerKind::kPff;
  int sample_depth_mm = 10;  // the rod depth of the gel sample: 8, 10, 12 or 14
  std::string gains;     // design.json path; empty: DesignedPalpationGains
  std::string mjcf_dir;  // folder of the palpation scenes (the bundled mjcf/rtw)
};

// A checked run with its scene loaded.
struct TeleopRun {
  teleop::ControllerKind kind = teleop::ControllerKind::kPff;
  int depth = 10;
  teleop::Gains gains;
  std::string scene_path;
  std::unique_ptr<twin::PalpationScene> scene;
  TrialOptions trial;
};

// Checks the options (in the CLI's order), reads the gains and loads the scene.
TeleopRun PrepareTeleopRun(const TeleopRunOptions& o);
// The "what" line of trial.csv's header.
std::string TeleopRunDescription(const TeleopRunOptions& o, const TeleopRun& run);
// report.json of `rtwin teleop run` without the video block (timing fields
// wall_s, cpu_s, real_time_factor included).
nlohmann::json TeleopRunReport(const TeleopRunOptions& o, const TeleopRun& run, const PalpationTrialResult& r);

// ---- compare -----------------------------------------------------------
// The palpation task: the thesis's scan (a 2 Hz, 0.8 mm palpation of the
// depth while scanning, force content below 5 Hz), or tapping (the same scan
// with a 20 Hz, 0.3 mm palpation: force content at 20-40 Hz, where the
// designs' |dZ_t/dZ_e| differ most).
enum class PalpationTask { kScan, kTap };
const char* PalpationTaskName(PalpationTask t);  // "scan", "tap"
// "scan" | "tap"; else std::invalid_argument naming `option`.
PalpationTask ParsePalpationTask(const std::string& s, const char* option);

// A seeded operator profile, the thesis's three subjects: factors on the
// common options' push (target_force) and Weber fraction, the palpation's
// rate and amplitude (the strategy), the tremor, and the scan's half length
// (its speed: the same timeline over a longer line).
struct SubjectProfile {
  const char* name;
  double force_factor, weber_factor, palpation_rate_factor, palpation_amplitude_factor, tremor_factor;
  double scan_half_length;  // m
};
inline constexpr int kSubjectCount = 3;
const SubjectProfile& Subject(int index);  // 0 .. kSubjectCount - 1

// The trial options of `subject` (0-based) on `task`: MakePalpationTrialOptions
// with the profile applied.
TrialOptions MakeSubjectTrialOptions(const PalpationCommonOptions& c, teleop::ControllerKind kind,
                                     const teleop::Gains& g, std::uint64_t seed, int subject, PalpationTask task);

struct TeleopCompareOptions {
  PalpationCommonOptions common;
  std::vector<teleop::ControllerKind> controllers = {teleop::ControllerKind::kPerr, teleop::ControllerKind::kKff,
                                                     teleop::ControllerKind::kPff, teleop::ControllerKind::kProbe};
  std::vector<int> sample_depths_mm = {8, 10, 12, 14};  // rod depths, each once
  int trials = 20, jobs = 0;  // jobs: worker threads, 0 all cores
  int subjects = 1;           // operator profiles 1 .. subjects (Subject), in [1, kSubjectCount]
  PalpationTask task = PalpationTask::kScan;
  double position_weber = ObserverSet{}.position_weber;  // compliance observer, in [0.01, 2]
  double ideal_force_sd = ObserverSet{}.ideal_force_sd;  // ideal observer, N per 10 ms, in [0.01, 10]
  std::string mjcf_dir;
};

struct TeleopCompare {
  TeleopCompareOptions options;
  std::vector<teleop::ControllerKind> kinds;
  std::vector<int> depths;
  std::vector<teleop::Gains> gains;
  std::map<int, std::string> scene_paths;
  std::map<int, std::unique_ptr<twin::PalpationScene>> scenes;
  int threads = 1;
  std::size_t trial_count() const {
    return kinds.size() * depths.size() * static_cast<std::size_t>(options.trials) *
           static_cast<std::size_t>(options.subjects);
  }
};

// Checks the options (in the CLI's order): rtw::OptionError naming the field.
void CheckTeleopCompareOptions(const TeleopCompareOptions& o);
// Checks the options, loads the scenes and designs the gains.
TeleopCompare PrepareTeleopCompare(const TeleopCompareOptions& o);

// The seed of run (subject, depth, trial) of the experiment, from the base
// seed. It does not depend on the controller: every controller meets the
// same operator (intent, tremor, noise), sensor noise, scan direction and
// observer noise in that run (common random numbers, a paired design).
std::uint64_t CompareTrialSeed(std::uint64_t base, int subject, int depth, int trial);

// Runs every trial on `threads` threads (adding 1 to *progress per finished
// trial when given) and returns report.json of `rtwin teleop compare` (its
// "table" the text the CLI prints; timing fields wall_s, cpu_s and each run's
// wall_s, cpu_s). Each run carries its subject, every observer's verdict and
// exact expected percent correct, the felt and true contrast (rod half over
// away half) and the felt stiffness next to the two-port's Z_t(0) at the
// run's measured environment. The statistics across runs (intervals, paired
// tests, the GLM) are the Python study's (scripts/plot_teleop_study.py). A
// failed trial throws std::runtime_error.
nlohmann::json RunTeleopCompare(const TeleopCompare& c, std::atomic<std::int64_t>* progress = nullptr);

// ---- a study in parts (python -m rtwin.batch teleop-compare) -------------
// A part of the study: the runs of these subjects (0-based profile index),
// rod depths (mm), trials (0-based) and controllers, each a member of the
// study's; an empty list is all of the study's.
struct TeleopCompareSubset {
  std::vector<int> subjects, sample_depths_mm, trials;
  std::vector<teleop::ControllerKind> controllers;
};

// rtw::OptionError naming "subset.<list>" for an item outside the study of
// the (checked) options `o` or given twice.
void CheckTeleopCompareSubset(const TeleopCompareOptions& o, const TeleopCompareSubset& s);

// Runs the subset's runs of the study `c` (as RunTeleopCompare, on c.threads
// threads) and returns the part, a JSON object: "kind" "teleop-compare-part",
// "runs" (per run its controller, subject index, sample_depth_mm, trial and
// seed, the run's entry of the report and the exact values the report's
// means are made of), "wall_s", "cpu_s". The values a part holds round-trip
// through JSON text exactly (non-finite ones are null), so a part stored on
// disk merges as it was made.
nlohmann::json RunTeleopCompareSubset(const TeleopCompare& c, const TeleopCompareSubset& s,
                                      std::atomic<std::int64_t>* progress = nullptr);

// report.json of the study `c` from parts (in any order, split in any way)
// that together hold each of its runs once: the report RunTeleopCompare
// makes, with wall_s and cpu_s as given. std::invalid_argument naming the
// first run missing, given twice, outside the study or of another seed.
nlohmann::json MergeTeleopCompare(const TeleopCompare& c, const std::vector<nlohmann::json>& parts,
                                  double wall_s, double cpu_s);

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_PALPATION_RUN_H_
