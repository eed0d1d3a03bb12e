// rtwin demo: the suturing-box IK over the built-in bimanual trajectory,
// printing the joint ranges the motion needs (thesis Table 3.2 style).
#include <algorithm>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>

#include <fmt/format.h>

#include "cli/common.h"
#include "cli/core_commands.h"
#include "rtwin/src/continuity.h"
#include "rtwin/src/demo_trajectory.h"
#include "rtwin/src/kinematics.h"

namespace rtw::cli {
namespace {

struct MinMax {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void Add(double x) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
};

}  // namespace

void AddDemoCommand(CLI::App* app) {
  struct Args {
    std::string geometry;
    double duration = 10.0, rate = 100.0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "demo", "IK of both arms over the built-in suturing motion; prints joint ranges");
  AddGeometryOption(cmd, &args->geometry);
  cmd->add_option("--duration", args->duration, "Motion duration (s)")
      ->check(CLI::Range(0.1, 3600.0));
  cmd->add_option("--rate", args->rate, "Sample rate (Hz)")->check(CLI::Range(1.0, 10000.0));
  cmd->callback([args] {
    const SlaveGeometry g = ActiveGeometry(args->geometry);
    constexpr double kDegPerRad = 180.0 / kPi;
    fmt::print("rtwin demo: built-in needle-driving motion in the training box, "
               "{:.1f} s at {:.0f} Hz, as-built limits\n\n",
               args->duration, args->rate);
    fmt::print("{:<6} {:>8} {:>10} {:>10} {:>10}\n", "arm", "joint", "min", "max", "range");
    for (Arm arm : {Arm::kLeft, Arm::kRight}) {
      const auto traj = DemoWristTrajectory(g, arm, args->duration, args->rate);
      std::map<std::string, MinMax> ranges;
      std::map<Status, int> statuses;
      SlaveJoints<double> previous;
      bool have_previous = false;
      for (const TimedPose& s : traj) {
        IkOptions options;
        options.previous = have_previous ? &previous : nullptr;
        IkSolution<double> ik = SolveIk(g, s.X, options);
        ++statuses[ik.status];
        if (JointsComputed(ik.status)) {
          if (have_previous) UnwrapMultiTurn(previous, &ik.q);
          previous = ik.q;
          have_previous = true;
          ranges["l1 (mm)"].Add(ik.q.l[0] * 1e3);
          ranges["l2 (mm)"].Add(ik.q.l[1] * 1e3);
          ranges["l3 (mm)"].Add(ik.q.l[2] * 1e3);
          ranges["m4 (mm)"].Add(ik.q.m4 * 1e3);
          ranges["m5 (deg)"].Add(ik.q.m5 * kDegPerRad);
          ranges["m6 (deg)"].Add(ik.q.m6 * kDegPerRad);
          ranges["t6 (deg)"].Add(ik.q.t[5] * kDegPerRad);
        }
      }
      for (const auto& [name, r] : ranges) {
        fmt::print("{:<6} {:>8} {:>10.2f} {:>10.2f} {:>10.2f}\n", ArmName(arm), name,
                   r.lo, r.hi, r.hi - r.lo);
      }
      std::string summary;
      for (const auto& [status, count] : statuses) {
        summary += fmt::format(" {}={}", StatusWord(status), count);
      }
      fmt::print("{:<6} samples={}{}\n\n", ArmName(arm), traj.size(), summary);
    }
  });
}

}  // namespace rtw::cli
