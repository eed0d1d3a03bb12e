#include "cli/twin_commands.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "rtwin/experiments/indentation.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/output.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/fault_report.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/simulation.h"

namespace rtw::cli {
namespace {

using twin::ArmBinding;

struct LoadedScene {
  twin::ModelPtr model;
  std::vector<ArmBinding> arms;
  std::vector<SlaveGeometry> geometries;
};

LoadedScene Load(const std::string& path) {
  LoadedScene s;
  s.model = twin::LoadModel(path);
  for (const std::string& p : twin::ArmPrefixes(s.model.get())) {
    s.arms.push_back(twin::BindArm(s.model.get(), p));
    s.geometries.push_back(twin::GeometryFromModel(s.model.get(), s.arms.back()));
  }
  if (s.arms.empty()) throw std::invalid_argument(path + ": no RTW arm in this model");
  return s;
}

int ArmIndex(const LoadedScene& s, const std::string& arm) {
  for (std::size_t k = 0; k < s.arms.size(); ++k) {
    if (s.arms[k].prefix == arm + "_" || (s.arms[k].prefix.empty() && s.arms.size() == 1)) {
      return static_cast<int>(k);
    }
  }
  throw std::invalid_argument(fmt::format("no arm '{}' in this model", arm));
}

void ResetHome(const mjModel* m, mjData* d) {
  const int key = mj_name2id(m, mjOBJ_KEY, "home");
  if (key >= 0) {
    mj_resetDataKeyframe(m, d, key);
  } else {
    mj_resetData(m, d);
  }
}

}  // namespace

void AddTwinCommands(CLI::App* app, const Provenance* provenance) {
  CLI::App* model = app->add_subcommand("model", "Inspect the MuJoCo twin");
  model->require_subcommand(1);

  auto scene = std::make_shared<std::string>();
  CLI::App* check = model->add_subcommand(
      "check", "Print sizes and the largest equality residual at `home` as JSON");
  check->add_option("--scene", *scene, "MJCF scene (default: the training box)");
  check->callback([scene] {
    LoadedScene s = Load(scene->empty() ? DefaultScene() : *scene);
    const mjModel* m = s.model.get();
    twin::DataPtr d = twin::MakeData(m);
    ResetHome(m, d.get());
    const double residual = twin::MaxEqualityResidual(m, d.get());
    nlohmann::json j = {{"nq", m->nq},       {"nv", m->nv},     {"nu", m->nu},
                        {"neq", m->neq},     {"nflex", m->nflex},
                        {"nflexvert", m->nflexvert},
                        {"max_equality_residual_home", residual}};
    std::cout << j.dump(2) << "\n";
  });

  struct QposArgs {
    std::string scene, arm = "left", joints;
  };
  auto qa = std::make_shared<QposArgs>();
  CLI::App* qpos = model->add_subcommand(
      "qpos", "Full qpos (JSON array, model order) for one arm's actuated joints; the "
              "other arm at home");
  qpos->add_option("--scene", qa->scene, "MJCF scene (default: the training box)");
  qpos->add_option("--arm", qa->arm, "left or right")->check(CLI::IsMember({"left", "right"}));
  qpos->add_option("--joints", qa->joints, "l1,l2,l3,t6,m5,m6 (m, rad); optional 7th: grip (m)")
      ->required();
  qpos->callback([qa] {
    LoadedScene s = Load(qa->scene.empty() ? DefaultScene() : qa->scene);
    const mjModel* m = s.model.get();
    std::vector<double> v;
    std::stringstream ss(qa->joints);
    std::string item;
    while (std::getline(ss, item, ',')) {
      char* end = nullptr;
      const double x = std::strtod(item.c_str(), &end);
      if (item.empty() || *end != '\0' || !std::isfinite(x)) {
        throw std::invalid_argument(fmt::format("--joints: '{}' is not a finite number", item));
      }
      v.push_back(x);
    }
    if (v.size() != 6 && v.size() != 7) {
      throw std::invalid_argument(fmt::format(
          "--joints: expected 6 values l1,l2,l3,t6,m5,m6 (or 7 with grip), got {}", v.size()));
    }
    twin::ActuatedJoints j;
    j.l = {v[0], v[1], v[2]};
    j.t6 = v[3];
    j.m5 = v[4];
    j.m6 = v[5];
    j.grip = v.size() == 7 ? v[6] : 0.0;
    twin::DataPtr d = twin::MakeData(m);
    ResetHome(m, d.get());
    twin::DataPtr scratch = twin::MakeData(m);
    const int k = ArmIndex(s, qa->arm);
    std::vector<double> q(d->qpos, d->qpos + m->nq);
    const Status st = twin::FullQpos(m, scratch.get(), s.arms[k], s.geometries[k], j, q.data());
    if (st != Status::kOk) {
      throw std::invalid_argument(fmt::format("--joints: not reachable: {}", StatusWord(st)));
    }
    std::cout << nlohmann::json(q).dump() << "\n";
  });

  struct IndentArgs {
    std::string scene, out;
    double radius = 0.005, max_depth = 0.003, speed = 0.002;
    std::vector<double> at;
    bool plot = true;
  };
  auto ia = std::make_shared<IndentArgs>();
  CLI::App* indent = model->add_subcommand(
      "indent", "Press a rigid sphere into the scene's tissue (flex `pad` at the target, or a "
                "palpation scene's flex `gel` at gel_top) and compare the force-indentation "
                "curve with the bonded elastic layer");
  indent->add_option("--scene", ia->scene, "MJCF scene (default: the training box)");
  indent->add_option("--radius", ia->radius,
                     "Sphere radius (m, default 0.005); at least the tissue's vertex spacing, and its "
                     "section at the surface at --max-depth, sqrt(d (2R - d)), within the tissue around --at")
      ->check(CLI::Range(1e-4, 0.05));
  indent->add_option("--max-depth", ia->max_depth, "Deepest indentation (m, default 0.003)")
      ->check(CLI::Range(1e-4, 0.009));
  indent->add_option("--speed", ia->speed, "Indentation speed (m/s, default 0.002); the ramp (0.3 s settle, 1 mm "
                     "approach, --max-depth) is at most 20,000 steps of the scene's timestep")
      ->check(CLI::Range(1e-4, 0.1));
  indent->add_option("--at", ia->at,
                     "Where on the surface: x,y (m) in the target frame (gel_top in the palpation "
                     "scenes: x along the long axis; the rod is at x = -0.03); default 0,0")
      ->expected(2)
      ->delimiter(',')
      ->check(CLI::Range(-0.06, 0.06));
  indent->add_option("--out", ia->out,
                     "Folder: indentation.csv (depth_m, force_N, bonded_layer_N, hertz_N), "
                     "indentation.json (table, material), indentation.png")
      ->required();
  indent->add_flag("!--no-plot", ia->plot, "Skip the plot");
  indent->callback([ia, provenance] {
    experiments::IndentationOptions o;
    o.radius = ia->radius;
    o.max_depth = ia->max_depth;
    o.speed = ia->speed;
    if (ia->at.size() == 2) o.at = Eigen::Vector2d(ia->at[0], ia->at[1]);
    const std::string scene = ia->scene.empty() ? DefaultScene() : ia->scene;
    // The folder first: a bad --out fails before the run, and nothing is in
    // place until the set (with its plot) is complete.
    OutputFolder folder(ia->out, "rtwin model indent", provenance);
    const experiments::IndentationResult r = experiments::MeasureIndentation(scene, o);
    experiments::WriteIndentationFiles(r, &folder);
    for (const experiments::IndentationSample& t : r.table) {
      std::cerr << fmt::format("depth {:.2f} mm: {:.3f} N, bonded layer {:.3f} N (x{:.2f})\n",
                               1e3 * t.depth, t.force, t.analytic, t.force / t.analytic);
    }
    if (ia->plot) {
      const std::string png = folder.File("indentation.png");
      std::string why;
      const std::string title =
          fmt::format("sphere R = {:g} mm, E = {:g} kPa", 1e3 * r.radius, 1e-3 * r.young);
      if (!RunPlotScript(PlotPython(), ScriptPath("plot_indentation.py"),
                         {folder.File("indentation.csv"), png, title}, &why)) {
        std::remove(png.c_str());
        std::cerr << "rtwin model indent: warning: no plot: " << why << "\n";
      }
    }
    folder.Commit();
  });

  struct SimArgs {
    std::string scene, joints, out;
    double duration = -1, heartbeat_stop = -1, watchdog_timeout = -1;
  };
  auto sa = std::make_shared<SimArgs>();
  CLI::App* sim = app->add_subcommand(
      "sim", "Drive the MuJoCo twin along joint trajectories through its 1 kHz servo");
  sim->add_option("--scene", sa->scene, "MJCF scene (default: the training box)");
  sim->add_option("--joints", sa->joints,
                  "CSV t,arm,l1,l2,l3,t6,m5,m6,grip (s, left|right, m, rad, m)")
      ->required();
  sim->add_option("--out", sa->out,
                  "CSV per control step and arm: t,arm,x,y,z,qw,qx,qy,qz (wrist_center in "
                  "the world, m), e_l1,e_l2,e_l3 (m), e_t6,e_motor1..3 (rad), "
                  "eq_residual, heartbeat")
      ->required();
  sim->add_option("--duration", sa->duration,
                  "Simulated time (s); default: to the last sample")
      ->check(CLI::Range(0.0, 3600.0));
  sim->add_option("--stop-heartbeat", sa->heartbeat_stop,
                  "Stop the control heartbeat at this time (s), to test the watchdog")
      ->check(CLI::Range(0.0, 3600.0));  // --duration's bound: a later stop is never reached
  sim->add_option("--watchdog-timeout", sa->watchdog_timeout,
                  "Cut the power after this long without a heartbeat (s; a whole number of "
                  "control periods, default 0.010)")
      ->check(CLI::Range(1e-6, 60.0));
  sim->callback([sa] {
    LoadedScene s = Load(sa->scene.empty() ? DefaultScene() : sa->scene);
    const mjModel* m = s.model.get();
    double t_end = 0;
    const std::vector<twin::ArmTrajectory> trajectories =
        twin::ReadJointTrajectories(sa->joints, s.arms, &t_end);
    twin::SimulationOptions options;
    options.duration = sa->duration >= 0 ? sa->duration : t_end;
    if (sa->heartbeat_stop >= 0) options.loop.heartbeat_stop_at = sa->heartbeat_stop;
    if (sa->watchdog_timeout > 0) {
      // Counted in control periods: it must be a whole number of them.
      const double periods = sa->watchdog_timeout / m->opt.timestep;
      if (std::abs(periods - std::round(periods)) > 1e-6 * std::max(1.0, periods)) {
        throw std::invalid_argument(fmt::format(
            "--watchdog-timeout: {} s is not a whole number of control periods ({} s)",
            sa->watchdog_timeout, m->opt.timestep));
      }
      options.loop.watchdog_timeout = std::round(periods) * m->opt.timestep;
    }
    twin::DataPtr d = twin::MakeData(m);
    ResetHome(m, d.get());
    AtomicFile file(sa->out, nullptr);  // a CSV
    std::ostream& out = file.stream();
    out << "# rtwin sim: wrist_center pose in the world frame (m, unit quaternion), "
           "tracking errors target - measured (m, rad)\n";
    out << "t,arm,x,y,z,qw,qx,qy,qz,e_l1,e_l2,e_l3,e_t6,e_motor1,e_motor2,e_motor3,"
           "eq_residual,heartbeat\n";
    twin::SimulationSummary summary;
    try {
      summary = twin::Simulate(
          m, d.get(), s.arms, s.geometries, trajectories, options,
          [&](const twin::ArmStepRecord& r) {
            const Eigen::Quaterniond q = QuaternionFromRotation(r.X_WE.R);
            const std::string& prefix = s.arms[r.arm].prefix;
            out << fmt::format("{:.4f},{},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g}", r.t,
                               prefix.empty() ? "arm" : prefix.substr(0, prefix.size() - 1),
                               r.X_WE.p.x(), r.X_WE.p.y(), r.X_WE.p.z(), q.w(),
                               q.x(), q.y(), q.z());
            for (double e : r.error) out << fmt::format(",{:.6g}", e);
            out << fmt::format(",{:.3g},{}\n", r.equality_residual,
                               r.heartbeat_ok ? "ok" : "lost");
          });
    } catch (const twin::SimulationError& e) {
      // Keep the rows up to the fault, marked incomplete on their first line;
      // main() reports the fault and exits 3.
      file.CommitWithPreamble(twin::IncompleteCsvLine(e.fault()));
      std::cerr << fmt::format("rtwin sim: the rows up to the fault are in {}, marked "
                               "incomplete (first line)\n",
                               sa->out);
      throw;
    }
    file.Commit();
    std::cerr << fmt::format("rtwin sim: {} steps, max equality residual {:.3g}", summary.steps,
                             summary.max_equality_residual);
    if (summary.watchdog_tripped) {
      std::cerr << fmt::format(", heartbeat lost: power cut at t = {:.3f} s",
                               summary.watchdog_tripped_at);
    }
    std::cerr << "\n";
  });
}

}  // namespace rtw::cli
