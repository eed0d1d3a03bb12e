// Kinematic replay throughput: IK at every sample, multi-turn unwrapping, the
// turn choice, limit checks, segments and statistics (replay::ReplayPoses),
// on one thread and on all cores, beside the closed-form IK alone and KDL's
// numerical IK on the serial equivalent of the millirobot, measured in the
// same run. The motion is synthetic open suturing (replay/synthetic_trial.h)
// in the training box. Not a test: read the summary.
//
//   build/bench/replay_bench [--benchmark_min_time=...]
#include <cstdio>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "rtwin/src/base/parallel.h"
#include "rtwin/replay/placement.h"
#include "rtwin/replay/replay.h"
#include "rtwin/replay/synthetic_trial.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/src/kinematics_batch.h"
#include "rtwin/src/urdf_export.h"

namespace rtw::replay {
namespace {

// One arm's wrist poses over `minutes` of tracking at 100 Hz: synthetic
// 60 s trials of all six targets, seeds 1, 2, ..., placed in the box.
struct ArmStream {
  std::vector<double> t;
  std::vector<Pose<double>> X_FE;
};

std::array<ArmStream, 2> Tracking(int minutes) {
  const SlaveGeometry g = ReferenceGeometry();
  std::array<ArmStream, 2> out;
  for (int k = 0; k < minutes; ++k) {
    SynthOptions o;
    o.seed = 1 + k / 6;
    o.target = 1 + k % 6;
    const SynthResult r = SynthesizeTrial(o);
    const auto arms = ResolvePlacement(DefaultPlacement(), r.trial, g);
    for (int a = 0; a < 2; ++a) {
      const Stream& s = *r.trial.Find(arms[a].stream);
      const std::vector<Pose<double>> X = WristPoses(arms[a], s);
      const double t0 = out[a].t.empty() ? 0.0 : out[a].t.back() + 0.01;
      for (std::size_t i = 0; i + 1 < s.t.size(); ++i) {  // 6000 samples a minute
        out[a].t.push_back(t0 + s.t[i]);
        out[a].X_FE.push_back(X[i]);
      }
    }
  }
  return out;
}

const std::array<ArmStream, 2>& TenMinutes() {
  static const std::array<ArmStream, 2> data = Tracking(10);
  return data;
}

const std::array<ArmStream, 2>& OneHour() {
  static const std::array<ArmStream, 2> data = Tracking(60);
  return data;
}

// Replay of the right arm's ten minutes with state.range(0) threads.
void BM_Replay(benchmark::State& state) {
  const SlaveGeometry g = ReferenceGeometry();
  const ArmStream& s = TenMinutes()[1];
  const int jobs = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const ArmReplay r = ReplayPoses(g, s.t, s.X_FE, ReplayOptions{}, jobs);
    benchmark::DoNotOptimize(r.stats.within_limits);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.t.size()));
  state.counters["threads"] = jobs;
}
BENCHMARK(BM_Replay)->Arg(1)->Arg(HardwareJobs())->Unit(benchmark::kMillisecond)->UseRealTime();

// The closed-form IK alone on the same poses (limits unchecked, as replay).
void BM_IkOnly(benchmark::State& state) {
  const SlaveGeometry g = ReferenceGeometry();
  const ArmStream& s = TenMinutes()[1];
  IkOptions o;
  o.check_limits = false;
  for (auto _ : state) {
    for (const Pose<double>& X : s.X_FE) benchmark::DoNotOptimize(SolveIk(g, X, o).q);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.t.size()));
}
BENCHMARK(BM_IkOnly)->Unit(benchmark::kMillisecond);

// The batched IK on the same poses (what ReplayPoses calls): the AVX2 kernel
// where the CPU has it.
void BM_IkBatch(benchmark::State& state) {
  const SlaveGeometry g = ReferenceGeometry();
  const ArmStream& s = TenMinutes()[1];
  IkOptions o;
  o.check_limits = false;
  std::vector<IkSolution<double>> out(s.X_FE.size());
  for (auto _ : state) {
    SolveIkBatch(g, s.X_FE.data(), s.X_FE.size(), o, out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(s.t.size()));
}
BENCHMARK(BM_IkBatch)->Unit(benchmark::kMillisecond);

KDL::Frame ToKdl(const Pose<double>& X) {
  return KDL::Frame(KDL::Rotation(X.R(0, 0), X.R(0, 1), X.R(0, 2), X.R(1, 0), X.R(1, 1),
                                  X.R(1, 2), X.R(2, 0), X.R(2, 1), X.R(2, 2)),
                    KDL::Vector(X.p.x(), X.p.y(), X.p.z()));
}

// KDL's LMA position IK on the 6-DOF serial equivalent of the millirobot
// (m1..m6; KDL has no model of the parallel gross stage), warm-started from
// the previous sample as a trajectory replay would, on every 50th pose.
void BM_KdlIkSerial(benchmark::State& state) {
  KDL::Tree tree;
  KDL::Chain chain;
  if (!kdl_parser::treeFromString(MillirobotUrdf(ReferenceGeometry()), tree) ||
      !tree.getChain("fulcrum", "wrist_center", chain)) {
    state.SkipWithError("cannot build the KDL chain");
    return;
  }
  KDL::ChainIkSolverPos_LMA solver(chain, 1e-10, 500);
  KDL::ChainFkSolverPos_recursive fk(chain);
  const ArmStream& s = TenMinutes()[1];
  std::vector<KDL::Frame> targets;
  for (std::size_t i = 0; i < s.X_FE.size(); i += 50) targets.push_back(ToKdl(s.X_FE[i]));
  KDL::JntArray q(chain.getNrOfJoints()), seed(chain.getNrOfJoints());
  std::size_t k = 0, calls = 0, failures = 0;
  for (auto _ : state) {
    const int rc = solver.CartToJnt(seed, targets[k], q);
    state.PauseTiming();
    KDL::Frame f;
    fk.JntToCart(q, f);
    const KDL::Twist d = KDL::diff(f, targets[k]);
    const bool ok = rc >= 0 && d.vel.Norm() < 1e-6 && d.rot.Norm() < 1e-6;
    failures += !ok;
    ++calls;
    if (ok) seed = q;
    k = (k + 1) % targets.size();
    state.ResumeTiming();
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["success_rate"] = 1.0 - static_cast<double>(failures) / calls;
}
BENCHMARK(BM_KdlIkSerial);

// One hour of two-arm tracking at 100 Hz (720,000 poses): both arms on all
// cores, as `rtwin replay` schedules them (arms in parallel, then threads
// inside an arm when cores are left).
void BM_HourTwoArms(benchmark::State& state) {
  const SlaveGeometry g = ReferenceGeometry();
  const auto& hour = OneHour();
  const int jobs = HardwareJobs();
  for (auto _ : state) {
    std::array<std::int64_t, 2> ok{};
    ParallelFor(2, std::min(jobs, 2), 1, [&](std::int64_t begin, std::int64_t end) {
      for (std::int64_t a = begin; a < end; ++a) {
        const ArmReplay r = ReplayPoses(g, hour[a].t, hour[a].X_FE, ReplayOptions{},
                                        std::max(1, jobs / 2));
        ok[a] = r.stats.within_limits;
      }
    });
    benchmark::DoNotOptimize(ok);
  }
  state.SetItemsProcessed(state.iterations() *
                          static_cast<std::int64_t>(hour[0].t.size() + hour[1].t.size()));
  state.counters["cores"] = jobs;
}
BENCHMARK(BM_HourTwoArms)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.iterations == 0 || run.error_occurred) continue;
      seconds_[run.benchmark_name()] =
          run.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(run.time_unit);
      cpu_seconds_[run.benchmark_name()] =
          run.GetAdjustedCPUTime() / benchmark::GetTimeUnitMultiplier(run.time_unit);
      const auto it = run.counters.find("items_per_second");
      if (it != run.counters.end()) rate_[run.benchmark_name()] = it->second.value;
      const auto s = run.counters.find("success_rate");
      if (s != run.counters.end()) success_[run.benchmark_name()] = s->second.value;
    }
  }
  std::map<std::string, double> seconds_, cpu_seconds_, rate_, success_;
};

}  // namespace
}  // namespace rtw::replay

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  rtw::replay::RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  const auto& r = reporter.rate_;
  const auto& sec = reporter.seconds_;
  const int cores = rtw::HardwareJobs();
  const std::string one = "BM_Replay/1/real_time";
  const std::string all = fmt::format("BM_Replay/{}/real_time", cores);
  std::printf("\nSummary (synthetic open suturing in the training box, %d core(s)):\n", cores);
  if (r.count(one)) {
    // One thread: its CPU time is the replay's (the wall clock also counts
    // other processes on a shared machine).
    const double cpu_rate = r.at(one) * sec.at(one) / reporter.cpu_seconds_.at(one);
    std::printf("  replay, 1 thread:        %10.0f poses/s  (%.3f us/pose of CPU time; goal >= "
                "6,000,000 poses/s per core; wall clock %.0f poses/s)\n",
                cpu_rate, 1e6 / cpu_rate, r.at(one));
  }
  if (r.count(all) && r.count(one) && cores > 1) {
    std::printf("  replay, %d threads:       %10.0f poses/s  (wall clock; %.0f%% of linear "
                "scaling of the 1-thread wall clock)\n",
                cores, r.at(all), 100.0 * r.at(all) / (cores * r.at(one)));
  }
  if (r.count("BM_IkOnly") && r.count(one)) {
    // BM_IkOnly's rate is per CPU second already.
    const double cpu_rate = r.at(one) * sec.at(one) / reporter.cpu_seconds_.at(one);
    std::printf("  IK alone, 1 thread:      %10.0f poses/s  (CPU time; replay overhead over IK: "
                "%.0f%%)\n",
                r.at("BM_IkOnly"), 100.0 * (r.at("BM_IkOnly") / cpu_rate - 1.0));
  }
  if (r.count("BM_IkBatch") && r.count(one)) {
    const double cpu_rate = r.at(one) * sec.at(one) / reporter.cpu_seconds_.at(one);
    std::printf("  IK batch, 1 thread:      %10.0f poses/s  (CPU time; %s; %.1fx the IK alone; "
                "replay overhead over it: %.0f%%)\n",
                r.at("BM_IkBatch"), rtw::IkBatchAvx2Available() ? "AVX2" : "scalar",
                r.count("BM_IkOnly") ? r.at("BM_IkBatch") / r.at("BM_IkOnly") : 0.0,
                100.0 * (r.at("BM_IkBatch") / cpu_rate - 1.0));
  }
  if (r.count("BM_KdlIkSerial")) {
    std::printf("  KDL LMA serial IK:       %10.0f poses/s  (success %.1f%%)",
                r.at("BM_KdlIkSerial"),
                100.0 * (reporter.success_.count("BM_KdlIkSerial")
                             ? reporter.success_.at("BM_KdlIkSerial")
                             : 0.0));
    if (r.count(one)) {
      // KDL's rate is per CPU second (no UseRealTime), as is cpu_rate.
      const double cpu_rate = r.at(one) * sec.at(one) / reporter.cpu_seconds_.at(one);
      std::printf("; full replay is %.0fx faster (CPU time)", cpu_rate / r.at("BM_KdlIkSerial"));
    }
    std::printf("\n");
  }
  for (const auto& [name, s] : sec) {
    if (name.rfind("BM_HourTwoArms", 0) == 0) {
      std::printf("  one hour, two arms, 100 Hz (720,000 poses) on %d core(s): %.3f s "
                  "(goal < 1 s on two cores)\n",
                  cores, s);
    }
  }
  return 0;
}
