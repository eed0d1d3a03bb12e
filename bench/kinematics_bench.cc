// Kinematics throughput: rtwin's closed-form IK against KDL's numerical
// position IK on the 6-DOF serial equivalent of the millirobot (the peer a
// user would otherwise pick), measured in the same run. Prints per-pose times,
// the speed ratios and KDL's success rate. Not a test: read the ratios.
//
//   build/bench/kinematics_bench [--benchmark_min_time=...]
#include <cstdint>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "rtwin/src/kinematics.h"
#include "rtwin/src/kinematics_batch.h"
#include "rtwin/src/urdf_export.h"
#include "rtwin/src/workspace_sampling.h"

namespace rtw {
namespace {

constexpr int kPoses = 1024;
constexpr std::uint64_t kSeed = 42;

// A fixed set of random reachable poses X_FE (within limits, insertion >= 3 cm).
const std::vector<Pose<double>>& Poses() {
  static const std::vector<Pose<double>> poses = [] {
    const SlaveGeometry g = ReferenceGeometry();
    std::mt19937_64 rng(kSeed);
    std::vector<Pose<double>> out;
    for (int k = 0; k < kPoses; ++k) out.push_back(SampleConfiguration(g, rng).fk.X_FE);
    return out;
  }();
  return poses;
}

KDL::Frame ToKdl(const Pose<double>& X) {
  return KDL::Frame(KDL::Rotation(X.R(0, 0), X.R(0, 1), X.R(0, 2), X.R(1, 0), X.R(1, 1),
                                  X.R(1, 2), X.R(2, 0), X.R(2, 1), X.R(2, 2)),
                    KDL::Vector(X.p.x(), X.p.y(), X.p.z()));
}

KDL::Chain SerialChain() {
  KDL::Tree tree;
  KDL::Chain chain;
  if (!kdl_parser::treeFromString(MillirobotUrdf(ReferenceGeometry()), tree) ||
      !tree.getChain("fulcrum", "wrist_center", chain)) {
    std::fprintf(stderr, "kinematics_bench: cannot build the KDL chain\n");
    std::exit(1);
  }
  return chain;
}

// Success: the solver's result reproduces the pose to 1e-6 m / 1e-6 rad.
bool Reaches(const KDL::Chain& chain, const KDL::JntArray& q, const KDL::Frame& target) {
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::Frame f;
  fk.JntToCart(q, f);
  const KDL::Twist d = KDL::diff(f, target);
  return d.vel.Norm() < 1e-6 && d.rot.Norm() < 1e-6;
}

void BM_RtwIk(benchmark::State& state) {
  const SlaveGeometry g = ReferenceGeometry();
  const auto& poses = Poses();
  std::size_t k = 0, failures = 0;
  for (auto _ : state) {
    const IkSolution<double> s = SolveIk(g, poses[k]);
    failures += s.status != Status::kOk;
    benchmark::DoNotOptimize(s.q);
    k = (k + 1) % poses.size();
  }
  state.counters["success_rate"] =
      1.0 - static_cast<double>(failures) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RtwIk);

// SolveIkBatch over the fixed poses, one call per iteration; the summary
// divides by the pose count (counter poses_per_iteration).
void RunBatch(benchmark::State& state, IkBatchPath path) {
  const SlaveGeometry g = ReferenceGeometry();
  const auto& poses = Poses();
  if (path == IkBatchPath::kAvx2 && !IkBatchAvx2Available()) {
    state.SkipWithError("no AVX2 on this CPU");
    return;
  }
  std::vector<IkSolution<double>> out(poses.size());
  std::size_t failures = 0;
  for (auto _ : state) {
    SolveIkBatch(g, poses.data(), poses.size(), IkOptions(), out.data(), path);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  for (const IkSolution<double>& s : out) failures += s.status != Status::kOk;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(poses.size()));
  state.counters["poses_per_iteration"] = static_cast<double>(poses.size());
  state.counters["success_rate"] =
      1.0 - static_cast<double>(failures) / static_cast<double>(poses.size());
}
void BM_RtwIkBatchAvx2(benchmark::State& state) { RunBatch(state, IkBatchPath::kAvx2); }
BENCHMARK(BM_RtwIkBatchAvx2);
void BM_RtwIkBatchScalar(benchmark::State& state) { RunBatch(state, IkBatchPath::kScalar); }
BENCHMARK(BM_RtwIkBatchScalar);

// SolveIkRows (what Python's rtwin.ik and its out= arrays run) over the same
// poses as quaternion rows, into status bytes and 12-joint rows.
void BM_RtwIkRows(benchmark::State& state) {
  const SlaveGeometry g = ReferenceGeometry();
  const auto& poses = Poses();
  std::vector<double> rows;
  for (const Pose<double>& X : poses) {
    const Eigen::Quaterniond q = QuaternionFromRotation(X.R);
    rows.insert(rows.end(), {X.p.x(), X.p.y(), X.p.z(), q.w(), q.x(), q.y(), q.z()});
  }
  std::vector<std::uint8_t> status(poses.size());
  std::vector<double> joints(12 * poses.size());
  for (auto _ : state) {
    SolveIkRows(g, rows.data(), poses.size(), IkRowsOptions(), status.data(), joints.data());
    benchmark::DoNotOptimize(joints.data());
    benchmark::ClobberMemory();
  }
  std::size_t failures = 0;
  for (const std::uint8_t c : status) failures += c != 0;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(poses.size()));
  state.counters["poses_per_iteration"] = static_cast<double>(poses.size());
  state.counters["success_rate"] =
      1.0 - static_cast<double>(failures) / static_cast<double>(poses.size());
}
BENCHMARK(BM_RtwIkRows);

void BM_RtwIkExactLegs(benchmark::State& state) {
  const SlaveGeometry g = ReferenceGeometry();
  const auto& poses = Poses();
  IkOptions options;
  options.legs = LegModel::kExact;
  std::size_t k = 0, failures = 0;
  for (auto _ : state) {
    const IkSolution<double> s = SolveIk(g, poses[k], options);
    failures += s.status != Status::kOk;
    benchmark::DoNotOptimize(s.q);
    k = (k + 1) % poses.size();
  }
  state.counters["success_rate"] =
      1.0 - static_cast<double>(failures) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RtwIkExactLegs);

void BM_RtwIkSerial(benchmark::State& state) {
  const auto& poses = Poses();
  std::size_t k = 0, failures = 0;
  for (auto _ : state) {
    const MillirobotSolution<double> s = SolveMillirobotIk(poses[k]);
    failures += s.status != Status::kOk;
    benchmark::DoNotOptimize(s.m123);
    k = (k + 1) % poses.size();
  }
  state.counters["success_rate"] =
      1.0 - static_cast<double>(failures) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RtwIkSerial);

void BM_RtwFk(benchmark::State& state) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(kSeed);
  std::vector<Configuration> configs;
  for (int k = 0; k < 256; ++k) configs.push_back(SampleConfiguration(g, rng));
  std::size_t k = 0;
  for (auto _ : state) {
    const Configuration& c = configs[k];
    benchmark::DoNotOptimize(SolveFk(g, c.l, c.t6, c.m5, c.m6));
    k = (k + 1) % configs.size();
  }
}
BENCHMARK(BM_RtwFk);

// Times solver.CartToJnt from the zero configuration over the fixed poses
// and records the share that reproduces the pose (outside the timing).
void RunKdlSolver(benchmark::State& state, const KDL::Chain& chain,
                  KDL::ChainIkSolverPos& solver) {
  std::vector<KDL::Frame> targets;
  for (const auto& X : Poses()) targets.push_back(ToKdl(X));
  const KDL::JntArray zero(chain.getNrOfJoints());
  KDL::JntArray q(chain.getNrOfJoints());
  std::size_t k = 0, calls = 0, failures = 0;
  for (auto _ : state) {
    const int rc = solver.CartToJnt(zero, targets[k], q);
    state.PauseTiming();
    failures += rc < 0 || !Reaches(chain, q, targets[k]);
    ++calls;
    state.ResumeTiming();
    k = (k + 1) % targets.size();
  }
  state.counters["success_rate"] = 1.0 - static_cast<double>(failures) / calls;
}

void BM_KdlIkSerial(benchmark::State& state) {
  const KDL::Chain chain = SerialChain();
  KDL::ChainIkSolverPos_LMA solver(chain, 1e-10, 500);
  RunKdlSolver(state, chain, solver);
}
BENCHMARK(BM_KdlIkSerial);

void BM_KdlIkSerialNrJl(benchmark::State& state) {
  const KDL::Chain chain = SerialChain();
  const SlaveGeometry g = ReferenceGeometry();
  KDL::JntArray lo(6), hi(6);
  const Range r[6] = {{-kPi / 2, kPi / 2}, {-kPi / 2, kPi / 2}, g.t6_limits,
                      {0.0, g.d4},         g.m5_limits,         g.m6_limits};
  for (int j = 0; j < 6; ++j) {
    lo(j) = r[j].lo;
    hi(j) = r[j].hi;
  }
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainIkSolverVel_pinv vel(chain);
  KDL::ChainIkSolverPos_NR_JL solver(chain, lo, hi, fk, vel, 500, 1e-10);
  RunKdlSolver(state, chain, solver);
}
BENCHMARK(BM_KdlIkSerialNrJl);

// Console output plus a record of each benchmark's time per iteration.
class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.iterations == 0) continue;
      const std::string name = run.benchmark_name();
      if (run.error_occurred) continue;
      // Per pose: a batch benchmark solves poses_per_iteration per iteration.
      double per = static_cast<double>(run.iterations);
      if (const auto b = run.counters.find("poses_per_iteration"); b != run.counters.end()) {
        per *= b->second.value;
      }
      seconds_[name] = run.real_accumulated_time / per;
      cpu_seconds_[name] = run.cpu_accumulated_time / per;
      const auto it = run.counters.find("success_rate");
      if (it != run.counters.end()) success_[name] = it->second.value;
    }
  }
  std::map<std::string, double> seconds_;
  std::map<std::string, double> cpu_seconds_;  // the thread's CPU time
  std::map<std::string, double> success_;
};

}  // namespace
}  // namespace rtw

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  rtw::RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  // CPU time of the benchmark thread: on a shared, loaded machine the wall
  // clock also counts the time other processes held the core.
  const auto& t = reporter.cpu_seconds_;
  const auto& wall = reporter.seconds_;
  const auto& s = reporter.success_;
  std::printf("\nSummary (%d fixed random reachable poses, seed %llu, single thread):\n",
              rtw::kPoses, static_cast<unsigned long long>(rtw::kSeed));
  std::printf("  %-22s %10s %10s\n", "", "CPU us", "wall us");
  for (const auto& [name, sec] : t) {
    std::printf("  %-22s %10.3f %10.3f  success %.1f%%\n", name.c_str(), sec * 1e6,
                wall.at(name) * 1e6, s.count(name) ? 100.0 * s.at(name) : 100.0);
  }
  const auto ratio = [&](const char* a, const char* b) {
    if (t.count(a) && t.count(b)) {
      std::printf("  speed ratio %s / %s = %.0fx (CPU time; wall clock %.0fx)\n", a, b,
                  t.at(a) / t.at(b), wall.at(a) / wall.at(b));
    }
  };
  ratio("BM_KdlIkSerial", "BM_RtwIkSerial");
  ratio("BM_KdlIkSerialNrJl", "BM_RtwIkSerial");
  ratio("BM_KdlIkSerial", "BM_RtwIk");
  ratio("BM_KdlIkSerial", "BM_RtwIkBatchAvx2");
  ratio("BM_RtwIk", "BM_RtwIkBatchAvx2");
  ratio("BM_RtwIkBatchScalar", "BM_RtwIkBatchAvx2");
  if (t.count("BM_RtwIkRows") && t.count("BM_RtwIkBatchAvx2")) {
    std::printf("  BM_RtwIkRows / BM_RtwIkBatchAvx2 = %.2f (CPU time; wall clock %.2f)\n",
                t.at("BM_RtwIkRows") / t.at("BM_RtwIkBatchAvx2"),
                wall.at("BM_RtwIkRows") / wall.at("BM_RtwIkBatchAvx2"));
  }
  std::printf("  AVX2 kernel on this CPU: %s\n", rtw::IkBatchAvx2Available() ? "yes" : "no");
  std::printf("  goals: BM_RtwIk <= 0.5 us/pose; KDL serial / BM_RtwIk >= 120x; "
              "BM_RtwIkBatchAvx2 <= 0.1 us/pose; KDL serial / BM_RtwIkBatchAvx2 >= 500x; "
              "100%% success on reachable poses\n");
  return 0;
}
