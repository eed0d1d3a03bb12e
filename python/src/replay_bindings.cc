// rtwin.read_trial, rtwin.replay, rtwin.search_ports, rtwin.merge_shards: the
// replay of tracked trials (replay/, docs/replay.md) with the settings of
// `rtwin replay` and `rtwin ports`, results as dicts (report.json) and numpy
// arrays (joints in the joints-CSV column order, statuses as uint8 codes).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>

#include <array>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "python/src/bindings.h"
#include "rtwin/replay/dynamic_replay.h"
#include "rtwin/replay/placement.h"
#include "rtwin/replay/ports.h"
#include "rtwin/replay/replay.h"
#include "rtwin/replay/report.h"
#include "rtwin/replay/run.h"
#include "rtwin/replay/setup.h"
#include "rtwin/replay/trial.h"
#include "rtwin/src/base/output.h"
#include "rtwin/src/base/parallel.h"
#include "rtwin/src/geometry_io.h"

namespace rtw::python {
namespace {

using namespace rtw::replay;  // NOLINT: this file binds that library

// The joints of a replay are SlaveJoints<double>: l, t, m4, m5, m6 are the 12
// leading doubles in the joints-CSV order, so numpy views them without a copy.
static_assert(sizeof(SlaveJoints<double>) == 15 * sizeof(double));
static_assert(offsetof(SlaveJoints<double>, t) == 3 * sizeof(double));
static_assert(offsetof(SlaveJoints<double>, m4) == 9 * sizeof(double));
static_assert(offsetof(SlaveJoints<double>, m6) == 11 * sizeof(double));

std::vector<std::string> Paths(const std::vector<nb::object>& objects, const char* name) {
  return PathListArgument(objects, name);
}

// The shared settings of `rtwin replay` and `rtwin ports` (replay/setup.h),
// with geometry and placement as Python arguments: None, a path, or a
// Geometry / a placement dict (None: replay::DefaultPlacementFor the trials);
// words parsed as the CLI does, a message naming the keyword.
struct SetupInputs {
  std::optional<SlaveGeometry> geometry;
  std::optional<PlacementChoice> placement;
  ReplaySettings settings;
};

SetupInputs ParseSetup(const nb::handle& geometry, const nb::handle& placement,
                       const std::string& limits, const std::string& format, double rate,
                       bool exact_legs, double singular_deg, double idle_speed, double idle_angular,
                       double idle_min_time, int jobs) {
  SetupInputs in;
  if (!geometry.is_none()) in.geometry = GeometryArgument(geometry);
  ReplaySettings& settings = in.settings;
  settings.format = TrialFormatFromWord(format);
  if (nb::isinstance<nb::dict>(placement)) {
    PlacementChoice p;
    p.source = "(python placement)";
    p.placement = PlacementFromJson(PythonToJson(placement, "placement"), p.source);
    in.placement = std::move(p);
  } else if (!placement.is_none()) {
    const std::string path = PathArgument(placement, "placement");
    in.placement = PlacementChoice{LoadPlacement(path), path};
  }
  settings.limits = ParseLimitSetWord(limits, "limits");
  settings.rate = rate;
  settings.jobs = jobs;
  settings.exact_legs = exact_legs;
  settings.singular_deg = singular_deg;
  settings.idle_speed = idle_speed;
  settings.idle_angular = idle_angular;
  settings.idle_min_time = idle_min_time;
  return in;
}

// The keyword arguments of ParseSetup, in order.
#define RTW_SETUP_ARGS                                                                      \
  nb::arg("geometry") = nb::none(), nb::arg("placement") = nb::none(),                     \
  nb::arg("limits") = "", nb::arg("format") = "auto", nb::arg("rate") = 0.0,              \
  nb::arg("exact_legs") = false, nb::arg("singular_deg") = 10.0,                           \
  nb::arg("idle_speed") = 0.0, nb::arg("idle_angular") = 0.2, nb::arg("idle_min_time") = 1.0, \
  nb::arg("jobs") = 0
#define RTW_SETUP_DOC                                                                        \
  " Settings as `rtwin replay`: geometry (None: reference, a path or a Geometry), placement " \
  "(None: the training box, a path or a dict of the placement schema), limits ('', "          \
  "'as_built', 'next_generation'), format ('auto', 'rtwin', 'jigsaws', 'dlfd'), rate (Hz of " \
  "formats without time stamps; 0: the format's), exact_legs, singular_deg (deg), "           \
  "idle_speed (m/s; 0 keeps every sample), idle_angular (rad/s), idle_min_time (s), jobs "    \
  "(threads; 0: all cores)."

ReplayRunResult Replay(const std::vector<nb::object>& trial_paths, const std::string& shard,
                       const nb::handle& geometry, const nb::handle& placement,
                       const std::string& limits, const std::string& format, double rate,
                       bool exact_legs, double singular_deg, double idle_speed, double idle_angular,
                       double idle_min_time, int jobs, bool sim, const std::string& sim_scene) {
  ReplayRunOptions o;
  o.shard = shard.empty() ? Shard{} : ParseShard(shard, "shard");
  SetupInputs in = ParseSetup(geometry, placement, limits, format, rate, exact_legs, singular_deg,
                              idle_speed, idle_angular, idle_min_time, jobs);
  o.trials = Paths(trial_paths, "trials");
  o.geometry = std::move(in.geometry);
  o.placement = std::move(in.placement);
  o.settings = in.settings;
  o.sim = sim;
  o.sim_scene = sim_scene.empty() ? MjcfDir() + "/scene_bimanual.xml" : sim_scene;
  nb::gil_scoped_release release;
  return RunReplay(o);
}

int ArmIndex(const std::string& arm) {
  if (arm == "left") return static_cast<int>(Arm::kLeft);
  if (arm == "right") return static_cast<int>(Arm::kRight);
  throw std::invalid_argument(fmt::format("arm '{}': expected left or right", arm));
}

std::vector<double> ParseGrid(const std::vector<double>& values, double unit, const char* name) {
  if (values.empty()) throw std::invalid_argument(fmt::format("{}: no values", name));
  std::vector<double> out;
  for (double v : values) out.push_back(v * unit);
  return out;
}

nb::dict SearchPortsPy(const std::vector<nb::object>& trial_paths,
                       const std::vector<double>& elevation_deg,
                       const std::vector<double>& azimuth_deg, const std::vector<double>& distance,
                       const std::vector<double>& tilt_deg, int tilt_directions, int stride,
                       int top, const nb::handle& geometry, const nb::handle& placement,
                       const std::string& limits, const std::string& format, double rate,
                       bool exact_legs, double singular_deg, double idle_speed,
                       double idle_angular, double idle_min_time, int jobs) {
  SetupInputs in = ParseSetup(geometry, placement, limits, format, rate, exact_legs, singular_deg,
                              idle_speed, idle_angular, idle_min_time, jobs);
  PlacementChoice p = in.placement ? *std::move(in.placement)
                                   : DefaultPlacementFor(in.settings.format, Paths(trial_paths, "trials"));
  const ReplaySetup s = MakeReplaySetup(std::move(in.geometry), std::move(p.placement),
                                        std::move(p.source), in.settings);
  PortSearchOptions o;
  o.elevations = ParseGrid(elevation_deg, kDeg, "elevation_deg");
  o.azimuth_offsets = ParseGrid(azimuth_deg, kDeg, "azimuth_deg");
  o.distances = ParseGrid(distance, 1.0, "distance");
  o.tilts = ParseGrid(tilt_deg, kDeg, "tilt_deg");
  o.tilt_directions = tilt_directions;
  o.stride = stride;
  o.top = top;
  ValidatePortSearchOptions(o);
  o.jobs = s.jobs;
  const std::vector<std::string> paths = Paths(trial_paths, "trials");
  PortSearchResult result;
  Placement best = s.placement;
  {
    nb::gil_scoped_release release;
    const std::vector<Trial> trials = ReadTrials(paths, s.format, s.rate);
    for (const Trial& t : trials) ResolvePlacement(s.placement, t, s.geometry);  // checks names
    result = SearchPorts(s.geometry, s.placement, trials, s.options, o);
  }
  nlohmann::json arms;
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const int a = static_cast<int>(arm);
    nlohmann::json j;
    j["searched"] = result.searched[a];
    j["scores"] = nlohmann::json::array();
    for (const PortScore& sc : result.scores[a]) j["scores"].push_back(ToJson(sc));
    if (result.searched[a]) best.arms[a].X_SF = result.scores[a].front().X_SF;
    arms[ArmName(arm)] = j;
  }
  nb::dict out;
  out["arms"] = JsonToPython(arms);
  out["placement_best"] = JsonToPython(PlacementToJson(best));
  return out;
}

}  // namespace

void BindReplay(nb::module_& m) {
  nb::class_<Stream>(m, "Stream", "One tracked instrument of a trial.")
      .def_ro("name", &Stream::name, "Stream name (placement key): left, right, arm1, ...")
      .def_prop_ro(
          "t",
          [](nb::handle self) {
            const Stream& s = nb::cast<const Stream&>(self);
            return nb::ndarray<nb::numpy, const double>(s.t.data(), {s.t.size()}, self);
          },
          nb::rv_policy::automatic, "Sample times (s), strictly increasing (n,): a read-only view.")
      .def_prop_ro(
          "poses",
          [](const Stream& s) {
            std::vector<double> v(7 * s.X.size());
            for (std::size_t k = 0; k < s.X.size(); ++k) {
              const Eigen::Quaterniond q = QuaternionFromRotation(s.X[k].R);
              const double row[7] = {s.X[k].p.x(), s.X[k].p.y(), s.X[k].p.z(),
                                     q.w(), q.x(), q.y(), q.z()};
              std::copy(row, row + 7, &v[7 * k]);
            }
            return TakeArray(std::move(v), {s.X.size(), 7});
          },
          nb::rv_policy::automatic,
          "Tracked poses X_X,tool in the tracker frame X (n, 7): x, y, z (m), qw, qx, qy, qz.");

  nb::class_<Trial>(m, "Trial", "A tracked trial read and validated by rtwin's readers.")
      .def_ro("name", &Trial::name)
      .def_ro("path", &Trial::path)
      .def_ro("format", &Trial::format)
      .def_ro("streams", &Trial::streams)
      .def_ro("comments", &Trial::comments);

  m.def(
      "read_trial",
      [](const nb::object& path, const std::string& format, double rate) {
        const std::string p = RequiredPathArgument(path, "path");
        nb::gil_scoped_release release;
        return ReadTrial(p, TrialFormatFromWord(format), rate);
      },
      nb::arg("path"), nb::arg("format") = "auto", nb::arg("rate") = 0.0,
      "Reads one trial (rtwin CSV, JIGSAWS .txt, d-lfd Arm1_/Arm2_*.csv; format 'auto' "
      "guesses from the name). rate: Hz of formats without time stamps (0: the format's). "
      "Bad input raises InputError 'file:line:column: ...'.");
  m.def(
      "unique_trial_paths",
      [](const std::vector<nb::object>& paths, const std::string& format) {
        return UniqueTrialPaths(Paths(paths, "paths"), TrialFormatFromWord(format));
      },
      nb::arg("paths"), nb::arg("format") = "auto",
      "The paths naming distinct trials, in order (one per d-lfd pair).");

  nb::class_<ReplayRunResult>(m, "ReplayRun",
                              "A finished replay: report (report.json as a dict), per-arm numpy "
                              "arrays, and write() for the files of `rtwin replay`.")
      .def_prop_ro(
          "report", [](const ReplayRunResult& r) { return JsonToPython(r.report); },
          "report.json of `rtwin replay` as a dict (docs/replay.md).")
      .def_prop_ro("trial_names",
                   [](const ReplayRunResult& r) {
                     std::vector<std::string> out;
                     for (const TrialResult& t : r.trials) out.push_back(t.name);
                     return out;
                   })
      .def(
          "arm",
          [](nb::handle self, int trial, const std::string& arm) -> nb::object {
            const ReplayRunResult& r = nb::cast<const ReplayRunResult&>(self);
            if (trial < 0 || trial >= static_cast<int>(r.trials.size())) {
              throw std::invalid_argument(
                  fmt::format("trial {}: the run has {} trials", trial, r.trials.size()));
            }
            const TrialArmResult& a = r.trials[trial].arms[ArmIndex(arm)];
            if (!a.placement.active) return nb::none();
            const ArmReplay& p = a.replay;
            std::vector<std::uint8_t> status;
            for (Status s : p.status) status.push_back(static_cast<std::uint8_t>(s));
            nb::dict d;
            const size_t n = p.t.size();
            // Views into the run (self keeps it alive).
            d["t"] = nb::ndarray<nb::numpy, const double>(p.t.data(), {n}, self);
            d["joints"] = nb::ndarray<nb::numpy, const double>(
                reinterpret_cast<const double*>(p.q.data()), {n, 12}, self, {15, 1});
            d["status"] = TakeArray(std::move(status), {n});
            d["stream"] = a.placement.stream;
            d["t6_turns"] = p.t6_turns;
            d["m6_turns"] = p.m6_turns;
            return d;
          },
          nb::arg("trial"), nb::arg("arm"),
          "Arrays of one replayed arm ('left' or 'right') of trial `trial` (index): t (n,) s, "
          "status (n,) uint8 codes, joints (n, 12) in JOINT_COLUMNS order (m, rad; unwrapped, "
          "NaN when unsolved; a read-only view, no copy), stream, t6_turns, m6_turns. None "
          "when the arm was not replayed.")
      .def(
          "write",
          [](const ReplayRunResult& r, const nb::object& out_dir, const Provenance* provenance) {
            const std::string dir = RequiredPathArgument(out_dir, "out_dir");
            nb::gil_scoped_release release;
            WriteReplayOutputs(r.report, r.trials, dir, nullptr, provenance);
          },
          nb::arg("out_dir"), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
          "Writes report.json and joints_<arm>.csv into out_dir, as `rtwin replay --no-plots` "
          "(every file atomically).")
      .def(
          "summary", [](const ReplayRunResult& r) { return SummaryTable(r.report); },
          "The Table 3.2-style summary `rtwin replay` prints (deg, mm).")
      .def(
          "per_trial_table", [](const ReplayRunResult& r) { return PerTrialTable(r.report); },
          "The table `rtwin replay --per-trial` prints: one row per trial and arm of "
          "report['per_trial'] (deg, mm, samples).");

  m.def("replay", &Replay, nb::arg("trials"), nb::arg("shard") = "", RTW_SETUP_ARGS,
        nb::arg("sim") = false, nb::arg("sim_scene") = "",
        "Replays trial files through the slave IK exactly as `rtwin replay TRIAL...`; shard "
        "'I/N' replays only that block of the trials (merge_shards combines them)." RTW_SETUP_DOC
        " sim: also drive the MuJoCo twin with each joint trajectory through its 1 kHz servo, "
        "as `rtwin replay --sim` (report['trials'][k]['sim']: tool-tip tracking error in m, "
        "loop residuals, contact steps; report['complete'] is False and report['fault'] "
        "gives time_s, cause and trial when a MuJoCo instability, NaN or warning stopped a "
        "simulation, the later trials then not simulated); sim_scene: its scene ('' : "
        "MJCF_DIR/scene_bimanual.xml; its ports must be the placement's). The GIL is released "
        "while it runs.");
  m.def("search_ports", &SearchPortsPy, nb::arg("trials"),
        nb::arg("elevation_deg") = std::vector<double>{0, 10, 20, 30, 40, 50, 60},
        nb::arg("azimuth_deg") = std::vector<double>{-60, -45, -30, -15, 0, 15, 30, 45, 60},
        nb::arg("distance") = std::vector<double>{0.2},
        nb::arg("tilt_deg") = std::vector<double>{0, 10}, nb::arg("tilt_directions") = 4,
        nb::arg("stride") = 0, nb::arg("top") = 5, RTW_SETUP_ARGS,
        "Port placement search of `rtwin ports` over the grid (deg, m). Returns {'arms': "
        "{'left'|'right': {'searched': bool, 'scores': [every candidate, best first, as in "
        "ports.json]}}, 'placement_best': placement dict}." RTW_SETUP_DOC);
  // The output policy of every rtwin command (src/base/output.h), for the
  // batch: written beside the target, swapped in by commit(); an existing
  // folder is replaced only when empty or holding rtwin's marker.
  nb::class_<OutputFolder>(m, "OutputFolder",
                           "An output set written into `<path>.tmp-<pid>` and swapped into "
                           "place by commit() (docs/formats.md, 'Outputs'); a folder that is "
                           "neither empty nor marked .rtwin-output is refused (InputError); its "
                           "JSON reports get `provenance` (a Provenance, or None) at commit().")
      .def(nb::init<std::string, std::string, const Provenance*>(), nb::arg("path"), nb::arg("command"),
           nb::arg("provenance").none() = nb::none())
      .def_prop_ro("path", &OutputFolder::path)
      .def_prop_ro("temporary_path", &OutputFolder::temporary_path,
                   "The temporary folder (its files are committed and listed).")
      .def("file", &OutputFolder::File, nb::arg("name"),
           "Path of `name` inside the temporary folder (removed on a signal).")
      .def("commit", &OutputFolder::Commit, "Writes the marker and swaps the set into place.")
      .def("abort", &OutputFolder::Abort, "Removes the temporary folder; the target stays.");
  // A child that writes into an output set's temporary folder (the plot
  // scripts): spawned through SpawnChild, so a SIGTERM/SIGHUP kills and
  // reaps it before the temporaries go; a Python signal (KeyboardInterrupt)
  // kills it too, before the exception reaches the output set's abort().
  m.def(
      "_run_output_child",
      [](const std::vector<std::string>& argv, const std::string& stderr_path) {
        if (argv.empty()) throw std::invalid_argument("argv: empty");
        std::vector<char*> args;
        for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
        args.push_back(nullptr);
        posix_spawn_file_actions_t actions;
        posix_spawn_file_actions_init(&actions);
        posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
        posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
        posix_spawn_file_actions_addopen(&actions, 2, stderr_path.empty() ? "/dev/null" : stderr_path.c_str(),
                                         O_WRONLY | O_CREAT | O_TRUNC, 0600);
        pid_t pid = 0;
        const int rc = SpawnChild(&pid, args[0], &actions, args.data());
        posix_spawn_file_actions_destroy(&actions);
        if (rc != 0) throw std::runtime_error(fmt::format("cannot start {}: {}", argv[0], std::strerror(rc)));
        while (true) {
          siginfo_t info{};
          int w;
          {
            nb::gil_scoped_release release;
            w = waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOWAIT | WNOHANG);
            if (w == 0 && info.si_pid == 0) {
              const timespec pause{0, 20'000'000};  // 20 ms
              nanosleep(&pause, nullptr);
            }
          }
          if (w == 0 && info.si_pid != 0) break;
          if (w < 0 && errno != EINTR) break;
          if (PyErr_CheckSignals() != 0) {
            kill(pid, SIGKILL);
            WaitChild(pid, nullptr);
            throw nb::python_error();
          }
        }
        int status = 0;
        WaitChild(pid, &status);
        if (WIFEXITED(status)) return WEXITSTATUS(status);
        return WIFSIGNALED(status) ? -WTERMSIG(status) : -1;
      },
      nb::arg("argv"), nb::arg("stderr_path") = "",
      "Runs argv (stdin and stdout /dev/null, stderr into stderr_path) as a child of the output "
      "policy (src/base/output.h): killed on SIGINT/SIGTERM/SIGHUP before the temporaries are "
      "removed. Returns its exit status (-N: killed by signal N).");
  m.def(
      "merge_shards",
      [](const std::vector<nb::object>& dirs, const nb::object& out_dir, const Provenance* provenance) {
        const std::vector<std::string> paths = Paths(dirs, "dirs");
        const std::string out = RequiredPathArgument(out_dir, "out_dir");
        nlohmann::json merged;
        {
          nb::gil_scoped_release release;
          merged = MergeShards(paths, out, nullptr, provenance);
        }
        return JsonToPython(merged);
      },
      nb::arg("dirs"), nb::arg("out_dir"), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
      "`rtwin replay-merge`: merges shard folders into out_dir; returns the merged report.");
  m.def(
      "summary_table",
      [](const nb::handle& report) { return SummaryTable(PythonToJson(report, "report")); },
      nb::arg("report"), "The Table 3.2-style summary of a report dict.");
  m.def(
      "per_trial_table",
      [](const nb::handle& report) { return PerTrialTable(PythonToJson(report, "report")); },
      nb::arg("report"),
      "The per-trial table of a report dict (its 'per_trial' rows), as `rtwin replay "
      "--per-trial` prints it.");
}

}  // namespace rtw::python
