// Speed of the haptics pieces (thesis ch. 6), single thread:
//   BM_ReduceSlab12x12/P     balanced truncation of the 12x12 slab (524
//       states) to order 20; target < 1 s (CPU time of this thread, the
//       balanced truncation alone). P = 1: modal coordinates (the slab has
//       Rayleigh damping, haptics' default); P = 0: the general path of
//       rtw::control (one real Schur form for both gramians, dtrsyl3).
//       Counter hinf_cpu_s: the two H-inf norms ReduceBalanced also reports
//       (||G||inf and ||G - Gr||inf, rtw::control's level-set method).
//   BM_LocalModelStep        one 1 kHz step of the 20-state local model;
//       target < 20 us. Peer: BM_FullStep12x12, one implicit step of the
//       whole nonlinear 12x12 slab.
//   BM_LocalModelRebuild     the local model rebuilt and discretised at a
//       full-model update (12x12 slab).
//   BM_FullLoop/N            the full NxN nonlinear slab stepped at 1 kHz:
//       compute seconds per simulated second (realtime_factor = simulated /
//       compute; < 1: not real time). N = 64: 4225 nodes, 4x the twin's
//       1024-vertex pad.
//   BM_MultirateLoop/N       the multirate loop: full slab updated at 20 Hz
//       (one implicit step of 50 ms), local model rebuilt at each update and
//       run at 1 kHz. The summary prints both factors and their ratio.
//
//   BM_FlexFullLoop/C/V      the twin's MuJoCo flex pad (C trilinear cells per
//       side, V vertices per cell; 8/2: the scene's pad, 867 vertices, 294
//       dofs; 12/3: 4,107 vertices, 4.7x, 726 dofs) stepped by MuJoCo at
//       1 kHz under the sphere: realtime_factor.
//   BM_FlexMultirateLoop/C/V the multirate loop on that pad: the pad with a
//       50 ms timestep stepped at 20 Hz, the local tangent (3 extra steps
//       by finite differences) at each update, f = f_k + K (p - p_k) at 1 kHz.
//
//   Loop factors use this thread's CPU time (the machine is shared).
//
//   build/bench/haptics_bench
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include <time.h>

#include <benchmark/benchmark.h>

#include "rtwin/experiments/flex_tissue.h"
#include "rtwin/haptics/linear_model.h"
#include "rtwin/haptics/local_model.h"
#include "rtwin/haptics/multirate.h"
#include "rtwin/haptics/reduction.h"

namespace rtw::haptics {
namespace {

// CPU time of this thread (s): the machine is shared, wall time is not ours.
double ThreadSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

std::map<std::string, double> g_results;

Slab SlabOf(int n) {
  SlabOptions o;
  o.nx = n;
  o.ny = n;
  o.width_m = 0.1;
  return MakeSlab(o);
}

void BM_ReduceSlab12x12(benchmark::State& state) {
  const Slab s = SlabOf(12);
  const TissueLti g = LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
  const bool modal = state.range(0) != 0;
  double bt = 0, hinf = 0;
  for (auto _ : state) {
    const double t0 = ThreadSeconds();
    const Reduction r = ReduceBalanced(g, 20, 0, modal);
    bt = r.cpu_time_s;
    hinf = ThreadSeconds() - t0 - bt;
    benchmark::DoNotOptimize(r.reduced.A.data());
  }
  state.counters["states"] = g.states();
  state.counters["bt_cpu_s"] = bt;      // balanced truncation alone
  state.counters["hinf_cpu_s"] = hinf;  // the two H-inf norms
  g_results[modal ? "reduce_bt_modal_s" : "reduce_bt_schur_s"] = bt;
  g_results["reduce_hinf_s"] = hinf;
}
BENCHMARK(BM_ReduceSlab12x12)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_LocalModelStep(benchmark::State& state) {
  const Slab s = SlabOf(12);
  const LocalModel l = BuildLocalModel(s.mesh, s.mesh.RestVector(), s.contact, {});
  const DiscreteTissueLti d = Discretize(l.lti, 1e-3);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(l.lti.states()), u(2), up = Eigen::VectorXd::Zero(2);
  int n = 0;
  for (auto _ : state) {
    u << 1e-4 * std::sin(0.01 * n), -1e-3 * std::cos(0.01 * n);
    const Eigen::VectorXd y = StepDiscrete(d, u, up, &z);
    up = u;
    ++n;
    benchmark::DoNotOptimize(y.data());
  }
  state.counters["states"] = l.lti.states();
}
BENCHMARK(BM_LocalModelStep)->Unit(benchmark::kMicrosecond);

void BM_FullStep12x12(benchmark::State& state) {
  const Slab s = SlabOf(12);
  LemState st = RestState(s.mesh);
  Eigen::Vector2d p = s.mesh.rest.col(s.contact);
  int n = 0;
  for (auto _ : state) {
    p.y() = s.mesh.rest(1, s.contact) - 2e-3 * (1 - std::cos(0.01 * n++));
    benchmark::DoNotOptimize(StepLem(s.mesh, s.contact, p, 1e-3, &st).data());
  }
}
BENCHMARK(BM_FullStep12x12)->Unit(benchmark::kMicrosecond);

void BM_LocalModelRebuild(benchmark::State& state) {
  const Slab s = SlabOf(12);
  for (auto _ : state) {
    const LocalModel l = BuildLocalModel(s.mesh, s.mesh.RestVector(), s.contact, {});
    benchmark::DoNotOptimize(Discretize(l.lti, 1e-3).Ad.data());
  }
}
BENCHMARK(BM_LocalModelRebuild)->Unit(benchmark::kMicrosecond);

Eigen::Vector2d Probe(const Slab& s, double t) {
  return s.mesh.rest.col(s.contact) -
         Eigen::Vector2d(0, 1e-3 * (1 - std::cos(2 * M_PI * 2 * t)));
}

// One simulated second per iteration.
void BM_FullLoop(benchmark::State& state) {
  const Slab s = SlabOf(static_cast<int>(state.range(0)));
  double compute = 0, simulated = 0;
  for (auto _ : state) {
    LemState st = RestState(s.mesh);
    const double t0 = ThreadSeconds();
    for (int n = 1; n <= 1000; ++n) benchmark::DoNotOptimize(StepLem(s.mesh, s.contact, Probe(s, n * 1e-3), 1e-3, &st).data());
    compute += ThreadSeconds() - t0;
    simulated += 1.0;
  }
  state.counters["nodes"] = s.mesh.num_nodes();
  state.counters["realtime_factor"] = simulated / compute;
  g_results["full_rt_" + std::to_string(state.range(0))] = simulated / compute;
}
BENCHMARK(BM_FullLoop)->Arg(12)->Arg(64)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_MultirateLoop(benchmark::State& state) {
  const Slab s = SlabOf(static_cast<int>(state.range(0)));
  double compute = 0, simulated = 0, worst_haptic = 0;
  for (auto _ : state) {
    LemState st = RestState(s.mesh);
    DiscreteTissueLti d;
    Eigen::VectorXd z, u0(2), up(2);
    Eigen::Vector2d f_model = Eigen::Vector2d::Zero();
    const double t0 = ThreadSeconds();
    for (int n = 0; n < 1000; ++n) {
      const Eigen::Vector2d p = Probe(s, n * 1e-3);
      if (n % 50 == 0) {  // 20 Hz full update
        f_model = n == 0 ? Eigen::Vector2d::Zero() : Eigen::Vector2d(StepLem(s.mesh, s.contact, p, 0.05, &st));
        d = Discretize(BuildLocalModel(s.mesh, st.x, s.contact, {}).lti, 1e-3);
        z = Eigen::VectorXd::Zero(d.Ad.rows());
        u0 = p - s.mesh.rest.col(s.contact);
        up.setZero();
      }
      const double h0 = ThreadSeconds();
      const Eigen::VectorXd du = p - s.mesh.rest.col(s.contact) - u0;
      const Eigen::Vector2d f = f_model + StepDiscrete(d, du, up, &z);
      up = du;
      benchmark::DoNotOptimize(f.data());
      worst_haptic = std::max(worst_haptic, ThreadSeconds() - h0);
    }
    compute += ThreadSeconds() - t0;
    simulated += 1.0;
  }
  state.counters["nodes"] = s.mesh.num_nodes();
  state.counters["realtime_factor"] = simulated / compute;
  state.counters["worst_haptic_step_us"] = 1e6 * worst_haptic;
  g_results["multirate_rt_" + std::to_string(state.range(0))] = simulated / compute;
}
BENCHMARK(BM_MultirateLoop)->Arg(12)->Arg(64)->Unit(benchmark::kMillisecond)->Iterations(1);

Eigen::Vector3d FlexProbe(const experiments::FlexPadOptions& o, double t) {
  return Eigen::Vector3d(0.5e-3 * std::sin(2 * M_PI * 1.4 * t), 0,
                         o.probe_radius_m - 3e-3 * std::min(1.0, t / 0.25) - 1e-3 * std::sin(2 * M_PI * 2 * t));
}

// One simulated second per iteration.
void BM_FlexFullLoop(benchmark::State& state) {
  experiments::FlexPadOptions o;
  o.cells = static_cast<int>(state.range(0));
  o.vertices_per_cell = static_cast<int>(state.range(1));
  double compute = 0, simulated = 0;
  int vertices = 0;
  for (auto _ : state) {
    experiments::FlexPad pad(o, 1e-3);
    vertices = pad.vertices();
    const double t0 = ThreadSeconds();
    for (int n = 1; n <= 1000; ++n) benchmark::DoNotOptimize(pad.Step(FlexProbe(o, n * 1e-3)).data());
    compute += ThreadSeconds() - t0;
    simulated += 1.0;
  }
  state.counters["vertices"] = vertices;
  state.counters["realtime_factor"] = simulated / compute;
  g_results["flex_full_rt_" + std::to_string(state.range(0))] = simulated / compute;
  g_results["flex_vertices_" + std::to_string(state.range(0))] = vertices;
}
BENCHMARK(BM_FlexFullLoop)->Args({8, 2})->Args({12, 3})->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_FlexMultirateLoop(benchmark::State& state) {
  experiments::FlexPadOptions o;
  o.cells = static_cast<int>(state.range(0));
  o.vertices_per_cell = static_cast<int>(state.range(1));
  double compute = 0, simulated = 0;
  for (auto _ : state) {
    experiments::FlexMultirateModel model(o, 1000, 20, MultirateParadigm::kLocal);
    const double t0 = ThreadSeconds();
    for (int n = 1; n <= 1000; ++n) benchmark::DoNotOptimize(model.Step(FlexProbe(o, n * 1e-3)).data());
    compute += ThreadSeconds() - t0;
    simulated += 1.0;
  }
  state.counters["realtime_factor"] = simulated / compute;
  g_results["flex_multirate_rt_" + std::to_string(state.range(0))] = simulated / compute;
}
BENCHMARK(BM_FlexMultirateLoop)->Args({8, 2})->Args({12, 3})->Unit(benchmark::kMillisecond)->Iterations(1);

// The reduced paradigm, linearised once at the first contact: two simulated
// seconds per iteration; the one-off linearisation and reduction reported
// apart from the loop after it.
void BM_FlexReducedLoop(benchmark::State& state) {
  experiments::FlexPadOptions o;
  o.cells = static_cast<int>(state.range(0));
  o.vertices_per_cell = static_cast<int>(state.range(1));
  experiments::FlexReducedOptions once;
  once.relinearize_every = 0;
  double compute = 0, simulated = 0, linearize = 0;
  int order = 0;
  for (auto _ : state) {
    experiments::FlexMultirateModel model(o, 1000, 20, MultirateParadigm::kReduced, once);
    const double t0 = ThreadSeconds();
    for (int n = 1; n <= 2000; ++n) benchmark::DoNotOptimize(model.Step(FlexProbe(o, n * 1e-3)).data());
    compute += ThreadSeconds() - t0;
    linearize += model.linearize_cpu_s();
    simulated += 2.0;
    order = model.reduced_order();
  }
  state.counters["order"] = order;
  state.counters["linearize_s"] = linearize;
  state.counters["realtime_factor_after"] = simulated / (compute - linearize);
  g_results["flex_reduced_linearize_s_" + std::to_string(state.range(0))] = linearize;
  g_results["flex_reduced_rt_after_" + std::to_string(state.range(0))] = simulated / (compute - linearize);
  g_results["flex_reduced_order_" + std::to_string(state.range(0))] = order;
}
BENCHMARK(BM_FlexReducedLoop)->Args({8, 2})->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace rtw::haptics

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  auto& r = rtw::haptics::g_results;
  std::printf("\nsummary (realtime_factor = simulated s / compute s; >= 1 is real time on one core)\n");
  if (r.count("reduce_bt_modal_s")) {
    std::printf("  balanced truncation 12x12 (524 states) to 20, CPU: modal %.3f s (target < 1 s)", r["reduce_bt_modal_s"]);
    if (r.count("reduce_bt_schur_s")) std::printf(", general real-Schur path %.3f s", r["reduce_bt_schur_s"]);
    std::printf("; the two H-inf norms %.3f s\n", r["reduce_hinf_s"]);
  }
  for (int n : {12, 64}) {
    const std::string k = std::to_string(n);
    if (r.count("full_rt_" + k) && r.count("multirate_rt_" + k)) {
      std::printf("  %dx%d slab: full at 1 kHz %.3fx real time, multirate (20 Hz full + 1 kHz local) %.3fx: ratio %.1f\n",
                  n, n, r["full_rt_" + k], r["multirate_rt_" + k], r["multirate_rt_" + k] / r["full_rt_" + k]);
    }
  }
  for (int c : {8, 12}) {
    const std::string k = std::to_string(c);
    if (r.count("flex_full_rt_" + k) && r.count("flex_multirate_rt_" + k)) {
      std::printf("  flex pad %d cells (%.0f vertices): full at 1 kHz %.3fx real time, multirate (20 Hz pad + 1 kHz local "
                  "tangent) %.3fx: ratio %.1f\n",
                  c, r["flex_vertices_" + k], r["flex_full_rt_" + k], r["flex_multirate_rt_" + k],
                  r["flex_multirate_rt_" + k] / r["flex_full_rt_" + k]);
    }
    if (r.count("flex_full_rt_" + k) && r.count("flex_reduced_rt_after_" + k)) {
      std::printf("  flex pad %d cells: reduced (20 Hz pad + 1 kHz order %.0f, linearised once in %.2f s of CPU) "
                  "%.3fx real time after it: ratio %.1f to the full pad\n",
                  c, r["flex_reduced_order_" + k], r["flex_reduced_linearize_s_" + k], r["flex_reduced_rt_after_" + k],
                  r["flex_reduced_rt_after_" + k] / r["flex_full_rt_" + k]);
    }
  }
  return 0;
}
