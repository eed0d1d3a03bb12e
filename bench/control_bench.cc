// rtw::control and rtw::teleop timings: H-inf, H2, balanced truncation to
// order 10 and the DARE on a 500-state 2-D mass-spring mesh, with slycot
// (AB13DD, AB13BD, AB09AD, SB02MD through scripts/control_oracle.py in .venv)
// timed on the same matrices in the same run and printed as ratios; one
// architecture's design on one core and an 11-point alpha-curve on 2 threads.
#include <cstdio>
#include <fstream>
#include <map>
#include <string>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "rtwin/control/balanced_truncation.h"
#include "rtwin/control/discrete.h"
#include "rtwin/control/norms.h"
#include "rtwin/teleop/design.h"

namespace {

using rtw::control::StateSpace;

// nx x ny nodes moving out of plane, springs to the 4 neighbours and to the
// ground, Rayleigh damping; input: force on a corner node, output: the
// displacement of the node in the opposite corner. 2 nx ny states.
StateSpace Mesh(int nx, int ny) {
  const int n = nx * ny;
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(n, n);
  auto id = [&](int i, int j) { return i * ny + j; };
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < ny; ++j) {
      k(id(i, j), id(i, j)) += 0.1;  // ground spring
      const int nb[2][2] = {{i + 1, j}, {i, j + 1}};
      for (const auto& q : nb) {
        if (q[0] >= nx || q[1] >= ny) continue;
        const int a = id(i, j), b = id(q[0], q[1]);
        k(a, a) += 1.0;
        k(b, b) += 1.0;
        k(a, b) -= 1.0;
        k(b, a) -= 1.0;
      }
    }
  }
  const Eigen::MatrixXd c = 0.02 * Eigen::MatrixXd::Identity(n, n) + 0.02 * k;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  a.topRightCorner(n, n).setIdentity();
  a.bottomLeftCorner(n, n) = -k;
  a.bottomRightCorner(n, n) = -c;
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(2 * n, 1), cc = Eigen::MatrixXd::Zero(1, 2 * n);
  b(n + id(0, 0), 0) = 1.0;
  cc(0, id(nx - 1, ny - 1)) = 1.0;
  return StateSpace(a, b, cc, Eigen::MatrixXd::Zero(1, 1));
}

const StateSpace& TheMesh() {
  static const StateSpace g = Mesh(10, 25);
  return g;
}

struct DareData {
  Eigen::MatrixXd ad, bd, q, r;
};
const DareData& TheDare() {
  static const DareData d = [] {
    const StateSpace s = rtw::control::DiscretizeZoh(TheMesh(), 0.05);
    const int n = s.states();
    return DareData{s.A, s.B, s.C.transpose() * s.C + 1e-3 * Eigen::MatrixXd::Identity(n, n),
                    Eigen::MatrixXd::Identity(1, 1)};
  }();
  return d;
}

void BM_HinfNorm500(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(rtw::control::HinfNorm(TheMesh()).norm);
}
void BM_H2Norm500(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(rtw::control::H2Norm(TheMesh()));
}
void BM_BalancedTruncation500to10(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(rtw::control::BalancedTruncation(TheMesh(), 10).error_bound);
}
void BM_Dare500(benchmark::State& st) {
  const DareData& d = TheDare();
  for (auto _ : st) benchmark::DoNotOptimize(rtw::control::SolveDare(d.ad, d.bd, d.q, d.r).trace());
}
void BM_DesignPerrOneCore(benchmark::State& st) {
  const rtw::teleop::Model m = rtw::teleop::PhantomModel();
  for (auto _ : st) {
    benchmark::DoNotOptimize(rtw::teleop::Design(m, rtw::teleop::Architecture::kPerr, 0.0).measures.fidelity_worst);
  }
}
void BM_AlphaCurve11TwoThreads(benchmark::State& st) {
  const rtw::teleop::Model m = rtw::teleop::PhantomModel();
  for (auto _ : st) benchmark::DoNotOptimize(rtw::teleop::ComputeAlphaCurve(m, 11, 2).max_fidelity);
}

BENCHMARK(BM_HinfNorm500)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_H2Norm500)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_BalancedTruncation500to10)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Dare500)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_DesignPerrOneCore)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_AlphaCurve11TwoThreads)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();

// Keeps the mean real time of every run for the ratio table.
class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      seconds[r.benchmark_name()] = r.GetAdjustedRealTime() / 1e3;  // ms -> s
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, double> seconds;
};

nlohmann::json Json(const Eigen::MatrixXd& m) {
  nlohmann::json j = nlohmann::json::array();
  for (int i = 0; i < m.rows(); ++i) {
    std::vector<double> row(m.cols());
    for (int k = 0; k < m.cols(); ++k) row[k] = m(i, k);
    j.push_back(row);
  }
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  // The peer on the same matrices, in the same run.
  const StateSpace& g = TheMesh();
  const DareData& d = TheDare();
  const std::string req = "/tmp/control_bench_" + std::to_string(getpid()) + ".json";
  std::ofstream(req) << nlohmann::json{{"op", "bench"}, {"A", Json(g.A)}, {"B", Json(g.B)}, {"C", Json(g.C)},
                                       {"D", Json(g.D)}, {"order", 10}, {"repeats", 1}, {"Ad", Json(d.ad)},
                                       {"Bd", Json(d.bd)}, {"Q", Json(d.q)}, {"R", Json(d.r)}}
                            .dump();
  // One BLAS thread for the peer, as rtwin's LAPACK/BLAS runs on one: like
  // for like, and a threaded OpenBLAS spins badly on a loaded 2-core machine.
  const std::string cmd = std::string("OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 ") + RTW_SOURCE_DIR +
                          "/.venv/bin/python " + RTW_SOURCE_DIR +
                          "/scripts/control_oracle.py " + req;
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) out += buf;
  const int rc = p ? pclose(p) : -1;
  std::remove(req.c_str());
  if (rc != 0 || out.empty()) {
    std::printf("slycot peer unavailable (scripts/install_deps.sh installs it): no ratios\n");
    return 0;
  }
  const nlohmann::json s = nlohmann::json::parse(out);
  std::printf("\n%-28s %12s %12s %10s\n", "500-state mesh", "rtwin [s]", "slycot [s]", "ratio");
  const std::pair<const char*, const char*> rows[] = {{"BM_HinfNorm500/iterations:1/real_time", "hinf_s"},
                                                      {"BM_H2Norm500/iterations:1/real_time", "h2_s"},
                                                      {"BM_BalancedTruncation500to10/iterations:1/real_time", "bt_s"},
                                                      {"BM_Dare500/iterations:1/real_time", "dare_s"}};
  for (const auto& [name, key] : rows) {
    if (!reporter.seconds.count(name) || !s.contains(key)) continue;
    const double ours = reporter.seconds[name], theirs = s[key].get<double>();
    std::printf("%-28s %12.4f %12.4f %10.3f  (rtwin / slycot; < 1: rtwin faster)\n",
                std::string(name).substr(3, std::string(name).find('/') - 3).c_str(), ours, theirs, ours / theirs);
  }
  std::printf("(slycot on one OpenBLAS thread, rtwin on one core)\n");
  std::printf("slycot values: H-inf %.10g, H2 %.10g\n", s["hinf"].get<double>(), s["h2"].get<double>());
  std::printf("goals: design < 2 s on one core, 11-point alpha-curve < 30 s on 2 threads (see above)\n");
  return 0;
}
