// Speed of the palpation experiment: one 10 s trial of each
// controller on the 10 mm sample, single thread, against the peer measured
// in the same run: the same scene stepped for 10 s through the same stepping
// loop with a controller that holds the arm (no teleoperator, no contact
// with the gel). Counters: real-time factor (simulated s per wall s), CPU s
// per trial, and the ratio of the trial's time to the peer's.
//
//   build/bench/palpation_bench [--benchmark_filter=...]
#include <chrono>
#include <cstdio>
#include <span>
#include <string>

#include <benchmark/benchmark.h>

#include "rtwin/experiments/palpation_trial.h"
#include "rtwin/src/base/cpu_clock.h"
#include "rtwin/teleop/design.h"
#include "rtwin/teleop/model.h"
#include "rtwin/twin/palpation.h"
#include "rtwin/twin/simulation.h"
#include "rtwin/twin/stepping_loop.h"

namespace rtw::experiments {
namespace {

const twin::PalpationScene& Scene() {
  static const twin::PalpationScene s =
      twin::LoadPalpationScene(twin::PalpationScenePath(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw", 10));
  return s;
}

double g_peer_seconds = 0.0;

// The peer: 10 s of the scene holding the home configuration.
void BM_SceneHold10s(benchmark::State& state) {
  const twin::PalpationScene& scene = Scene();
  double wall = 0, cpu = 0;
  for (auto _ : state) {
    twin::DataPtr d = twin::MakeData(scene.model.get());
    twin::ResetPalpation(scene, d.get());
    const twin::ActuatedJoints home = twin::ActuatedFromQpos(scene.arm, d->qpos);
    twin::FunctionController hold([&](double, std::span<twin::ServoTarget> t) { t[0].position = home; });
    twin::SteppingLoop loop(scene.model.get(), d.get(), {scene.arm}, &hold);
    loop.StartHere();
    const auto w0 = std::chrono::steady_clock::now();
    const double c0 = ThreadCpuSeconds();
    for (int k = 0; k < 10000; ++k) loop.Step();
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    cpu += ThreadCpuSeconds() - c0;
  }
  const double n = static_cast<double>(state.iterations());
  g_peer_seconds = wall / n;
  state.counters["real_time_factor"] = 10.0 * n / wall;
  state.counters["cpu_s"] = cpu / n;
}

void BM_PalpationTrial10s(benchmark::State& state) {
  const auto kind = static_cast<teleop::ControllerKind>(state.range(0));
  const teleop::Model m = teleop::PhantomModel();
  TrialOptions o;
  o.controller = kind;
  if (kind != teleop::ControllerKind::kProbe) o.gains = teleop::Design(m, teleop::ControllerArchitecture(kind), 0.5).gains;
  double wall = 0, cpu = 0;
  bool stable = true;
  for (auto _ : state) {
    const PalpationTrialResult r = RunPalpationTrial(Scene(), m, o, false);
    wall += r.wall_seconds;
    cpu += r.cpu_seconds;
    stable &= r.metrics.stable();
  }
  const double n = static_cast<double>(state.iterations());
  state.SetLabel(std::string(teleop::ControllerName(kind)) + (stable ? "" : " (UNSTABLE)"));
  state.counters["real_time_factor"] = 10.0 * n / wall;
  state.counters["cpu_s"] = cpu / n;
  if (g_peer_seconds > 0) state.counters["ratio_to_hold"] = (wall / n) / g_peer_seconds;
}

BENCHMARK(BM_SceneHold10s)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_PalpationTrial10s)
    ->Arg(static_cast<int>(teleop::ControllerKind::kProbe))
    ->Arg(static_cast<int>(teleop::ControllerKind::kPerr))
    ->Arg(static_cast<int>(teleop::ControllerKind::kKff))
    ->Arg(static_cast<int>(teleop::ControllerKind::kPff))
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace
}  // namespace rtw::experiments

BENCHMARK_MAIN();
