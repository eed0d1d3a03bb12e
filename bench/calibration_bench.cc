// Speed of calibration, single thread unless stated:
//   BM_KinematicCalibration/1000   the whole kinematic calibration (all
//       stages, identifiability, covariance) on 1,000 synthetic poses (800 fit,
//       200 held out, 2% outliers); target < 0.5 s. Counters: Ceres
//       iterations over all stages, position rms after.
//   BM_KinematicCalibration/300    the same on 300 poses.
//   BM_TissueFitCompression        rtwin calibrate tissue's fit of one real
//       phantom curve (data/phantom/EF30_0T_A1), MuJoCo rig in the loop.
//   BM_TissueFitIndentation        the thigh-skin law with the indentation rig.
//   BM_TissueRig*                  one simulated test.
//   BM_DynamicsIdentification      dynamic identification on a 1 s recording
//       (2 threads of rollouts).
//
//   build/bench/calibration_bench
#include <cstdio>
#include <string>

#include <benchmark/benchmark.h>

#include "rtwin/calibration/dynamics.h"
#include "rtwin/calibration/kinematic_calibration.h"
#include "rtwin/calibration/synthetic_recording.h"
#include "rtwin/calibration/tissue.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"

namespace rtw::calibration {
namespace {

const std::string kRoot = RTW_SOURCE_DIR;

struct Twin {
  SlaveGeometry geometry;
  Eigen::Matrix3d coupling;
};
Twin LoadTwin() {
  const twin::ModelPtr m = twin::LoadModel(kRoot + "/mjcf/rtw/rtw_arm.xml");
  const twin::ArmBinding arm = twin::BindArm(m.get(), "");
  return {twin::GeometryFromModel(m.get(), arm), arm.coupling};
}

void BM_KinematicCalibration(benchmark::State& state) {
  const Twin t = LoadTwin();
  SynthOptions so;
  so.seed = 42;
  so.samples = static_cast<int>(state.range(0));
  so.nominal = NominalParameters(t.geometry, t.coupling);
  so.coupling = t.coupling;
  const SynthResult synth = SynthesizeRecording(so);
  KinematicCalibrationOptions o;
  o.nominal = so.nominal;
  o.num_threads = 1;
  int iterations = 0;
  double rms = 0;
  for (auto _ : state) {
    const KinematicCalibrationResult r = CalibrateKinematics(synth.recording, o);
    iterations = r.iterations;
    rms = r.fit_after.rms_position;
    benchmark::DoNotOptimize(r.calibrated.geometry.d1);
  }
  state.counters["ceres_iterations"] = iterations;
  state.counters["rms_after_mm"] = 1e3 * rms;
  state.counters["poses"] = static_cast<double>(so.samples);
}
BENCHMARK(BM_KinematicCalibration)->Arg(300)->Arg(1000)->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

void BM_TissueFitCompression(benchmark::State& state) {
  const ForceCurve c = ReadForceCurve(kRoot + "/data/phantom/EF30_0T/EF30_0T_A1.csv");
  int sims = 0;
  for (auto _ : state) {
    const TissueFitResult r = FitTissue({c}, TissueRig(), TissueFitOptions());
    sims = r.simulations;
    benchmark::DoNotOptimize(r.material.young);
  }
  state.counters["simulations"] = sims;
}
BENCHMARK(BM_TissueFitCompression)->Unit(benchmark::kMillisecond);

void BM_TissueFitIndentation(benchmark::State& state) {
  const ForceCurve law = ThighSkinLaw(0.010, 200);
  TissueRig rig;
  rig.test = TissueTest::kIndentation;
  rig.ramp_time = 0.3;
  int sims = 0;
  for (auto _ : state) {
    const TissueFitResult r = FitTissue({law}, rig, TissueFitOptions());
    sims = r.simulations;
    benchmark::DoNotOptimize(r.material.young);
  }
  state.counters["simulations"] = sims;
}
BENCHMARK(BM_TissueFitIndentation)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_TissueRigCompression(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(SimulateRig(TissueRig(), {}, 0.0035).steps);
}
BENCHMARK(BM_TissueRigCompression)->Unit(benchmark::kMillisecond);

void BM_TissueRigIndentation(benchmark::State& state) {
  TissueRig rig;
  rig.test = TissueTest::kIndentation;
  rig.ramp_time = 0.3;
  for (auto _ : state) benchmark::DoNotOptimize(SimulateRig(rig, {}, 0.0023).steps);
}
BENCHMARK(BM_TissueRigIndentation)->Unit(benchmark::kMillisecond);

void BM_DynamicsIdentification(benchmark::State& state) {
  const twin::ModelPtr m = twin::LoadModel(kRoot + "/mjcf/rtw/rtw_arm.xml");
  const twin::ArmBinding arm = twin::BindArm(m.get(), "");
  const DynamicParameters truth = PerturbDynamics(ReadDynamics(m.get(), arm), 5);
  const Recording rec = SynthesizeDynamicsRecording(m.get(), "", truth, 5, 1.0);
  DynamicsOptions o;
  o.threads = 2;
  int rollouts = 0;
  for (auto _ : state) {
    const DynamicsResult r = IdentifyDynamics(m.get(), "", rec, o);
    rollouts = r.rollouts;
    benchmark::DoNotOptimize(r.calibrated.leg_damping);
  }
  state.counters["rollouts"] = rollouts;
}
BENCHMARK(BM_DynamicsIdentification)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace
}  // namespace rtw::calibration

BENCHMARK_MAIN();
