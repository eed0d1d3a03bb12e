// Stepping speed of the twin: mj_step plus rtwin's servo at dt = 1 ms, single
// thread. Prints steps/s and the real-time factor for the arm alone, both
// arms, and both arms with the 1024-vertex flex pad.
//
//   build/bench/twin_bench
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include <benchmark/benchmark.h>

#include "twin/arm_binding.h"
#include "twin/model.h"
#include "twin/servo.h"
#include "twin/simulation.h"

namespace rtw::twin {
namespace {

const std::string kMjcf = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/";

void StepScene(benchmark::State& state, const std::string& file) {
  ModelPtr m = LoadModel(kMjcf + file);
  DataPtr d = MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  std::vector<ArmBinding> arms;
  std::vector<ActuatedJoints> home;
  for (const std::string& p : ArmPrefixes(m.get())) {
    arms.push_back(BindArm(m.get(), p));
    home.push_back(ActuatedFromQpos(arms.back(), d->qpos));
  }
  // A slow sinusoidal motion of every actuated joint around home.
  FunctionController controller([&](double t, std::span<ServoTarget> targets) {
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
  SteppingLoop loop(m.get(), d.get(), arms, &controller);
  const double dt = m->opt.timestep;
  for (auto _ : state) loop.Step();
  state.SetItemsProcessed(state.iterations());
  state.counters["realtime_factor"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * dt, benchmark::Counter::kIsRate);
  state.counters["nv"] = m->nv;
}

void BM_StepArm(benchmark::State& s) { StepScene(s, "rtw_arm.xml"); }
void BM_StepBimanual(benchmark::State& s) { StepScene(s, "scene_bimanual.xml"); }
void BM_StepBimanualPad(benchmark::State& s) { StepScene(s, "scene_training_box.xml"); }
BENCHMARK(BM_StepArm)->MinTime(2.0);
BENCHMARK(BM_StepBimanual)->MinTime(2.0);
BENCHMARK(BM_StepBimanualPad)->MinTime(2.0);

}  // namespace
}  // namespace rtw::twin

BENCHMARK_MAIN();
