// Stepping speed of the twin: mj_step plus rtwin's servo at dt = 1 ms, single
// thread. Prints steps/s and the real-time factor for the arm alone, both
// arms, and both arms with the flex pad; then, with MuJoCo's timers
// (mjcb_time), where a step of each scene goes, and the pad scene's speed as a
// ratio of the bimanual scene's measured in the same run.
//
//   build/bench/twin_bench [SCENE.xml ...]   (extra scenes, relative to mjcf/rtw/, profiled too)

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <span>
#include <map>
#include <string>

#include <benchmark/benchmark.h>

#include "rtwin/src/base/cpu_clock.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/servo.h"
#include "rtwin/twin/simulation.h"

namespace rtw::twin {
namespace {

const std::string kMjcf = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/";

// A slow sinusoidal motion of every actuated joint around home, through the
// stepping loop (heartbeat, servo, one control period per MuJoCo step).
struct Runner {
  ModelPtr m;
  DataPtr d;
  std::vector<ArmBinding> arms;
  std::vector<ActuatedJoints> home;
  std::unique_ptr<FunctionController> controller;
  std::unique_ptr<SteppingLoop> loop;

  explicit Runner(const std::string& file) : m(LoadModel(kMjcf + file)), d(MakeData(m.get())) {
    mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
    for (const std::string& p : ArmPrefixes(m.get())) {
      arms.push_back(BindArm(m.get(), p));
      home.push_back(ActuatedFromQpos(arms.back(), d->qpos));
    }
    controller = std::make_unique<FunctionController>(
        [this](double t, std::span<ServoTarget> targets) {
          const double s = std::sin(2 * kPi * 0.5 * t);
          for (std::size_t k = 0; k < targets.size(); ++k) {
            ServoTarget& target = targets[k];
            target.position = home[k];
            for (double& l : target.position.l) l += 0.005 * s;
            target.position.t6 += 0.3 * s;
            target.position.m5 = 0.4 + 0.2 * s;
            target.position.m6 += 0.3 * s;
          }
        });
    loop = std::make_unique<SteppingLoop>(m.get(), d.get(), arms, controller.get());
    mj_forward(m.get(), d.get());
    loop->StartHere();
  }
};

void StepScene(benchmark::State& state, const std::string& file) {
  Runner r(file);
  const double dt = r.m->opt.timestep;
  for (auto _ : state) r.loop->Step();
  state.SetItemsProcessed(state.iterations());
  state.counters["realtime_factor"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * dt, benchmark::Counter::kIsRate);
  state.counters["nv"] = r.m->nv;
}

mjtNum NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// CPU time of this thread (s): on a shared machine the wall clock counts the
// time other processes held the core.
// Steps the scene `steps` times with MuJoCo's timers on; prints steps/s (wall
// and thread CPU time) and the mean time of each stage per step (us, wall).
// Returns steps per CPU second.
double Profile(const std::string& file, int steps) {
  Runner r(file);
  for (int k = 0; k < 200; ++k) r.loop->Step();  // past the start
  mjcb_time = NowSeconds;
  for (int i = 0; i < mjNTIMER; ++i) r.d->timer[i] = mjTimerStat{};
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = ThreadCpuSeconds();
  for (int k = 0; k < steps; ++k) r.loop->Step();
  const double cpu = ThreadCpuSeconds() - c0;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  mjcb_time = nullptr;
  const char* names[mjNTIMER] = {"step", "forward", "inverse", "position", "velocity",
                                 "actuation", "constraint", "advance", "pos_kinematics",
                                 "pos_inertia", "pos_collision", "pos_make", "pos_project",
                                 "col_broadphase", "col_narrowphase"};
  std::printf(
      "\n%s: nv %ld, nflexvert %ld, ncon %d, %.0f steps/s wall, %.0f steps per CPU second "
      "(servo included); per step (wall):\n",
      file.c_str(), static_cast<long>(r.m->nv), static_cast<long>(r.m->nflexvert),
      static_cast<int>(r.d->ncon), steps / wall, steps / cpu);
  const auto us = [&](int i) { return 1e6 * r.d->timer[i].duration / steps; };
  for (int i = 0; i < mjNTIMER; ++i) {
    if (r.d->timer[i].number == 0) continue;
    std::printf("  %-16s %8.1f us\n", names[i], us(i));
  }
  // What the stages leave of forward: the acceleration stage (with the
  // discrete integrator, the solve in the effective metric M + hD + h^2 K).
  std::printf("  %-16s %8.1f us  (forward - position - velocity - actuation - constraint)\n",
              "acceleration", us(mjTIMER_FORWARD) - us(mjTIMER_POSITION) - us(mjTIMER_VELOCITY) -
                                  us(mjTIMER_ACTUATION) - us(mjTIMER_CONSTRAINT));
  std::printf("  %-16s %8.1f us  (position - kinematics - inertia - collision - make - project)\n",
              "position_other", us(mjTIMER_POSITION) - us(mjTIMER_POS_KINEMATICS) -
                                    us(mjTIMER_POS_INERTIA) - us(mjTIMER_POS_COLLISION) -
                                    us(mjTIMER_POS_MAKE) - us(mjTIMER_POS_PROJECT));
  std::printf("  %-16s %8.1f us  (wall per step, servo included)\n", "total", 1e6 * wall / steps);
  return steps / cpu;
}

void BM_StepArm(benchmark::State& s) { StepScene(s, "rtw_arm.xml"); }
void BM_StepBimanual(benchmark::State& s) { StepScene(s, "scene_bimanual.xml"); }
void BM_StepBimanualPad(benchmark::State& s) { StepScene(s, "scene_training_box.xml"); }
BENCHMARK(BM_StepArm)->MinTime(2.0);
BENCHMARK(BM_StepBimanual)->MinTime(2.0);
BENCHMARK(BM_StepBimanualPad)->MinTime(2.0);

}  // namespace
}  // namespace rtw::twin

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  // Profile and peer ratio in the same run (the machine is shared: compare
  // ratios, not absolute rates).
  const double arm = rtw::twin::Profile("rtw_arm.xml", 20000);
  const double both = rtw::twin::Profile("scene_bimanual.xml", 5000);
  const double pad = rtw::twin::Profile("scene_training_box.xml", 2000);
  std::printf("\nratios (same run, CPU time): pad scene / bimanual %.3f, arm / bimanual %.2f\n",
              pad / both, arm / both);
  std::printf(
      "targets: pad scene >= 2000 steps/s (%.0f per CPU second here), arm >= 50000 steps/s (%.0f "
      "here)\n",
              pad, arm);
  // Further scenes named on the command line (paths relative to mjcf/rtw/),
  // e.g. an older pad, profiled in the same run.
  for (int i = 1; i < argc; ++i) {
    const double other = rtw::twin::Profile(argv[i], 2000);
    std::printf("ratio (same run, CPU time): %s / bimanual %.3f\n", argv[i], other / both);
  }
  return 0;
}
