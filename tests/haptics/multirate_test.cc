#include "rtwin/haptics/multirate.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw::haptics {
namespace {

Slab SmallSlab() {
  SlabOptions o;
  o.nx = 6;
  o.ny = 6;
  o.width_m = 0.05;
  return MakeSlab(o);
}

// A held small indentation settles to the static force of the linearisation.
TEST(StepLem, SettlesToTheLinearStaticForce) {
  const Slab s = SmallSlab();
  LemState st = RestState(s.mesh);
  const Eigen::Vector2d u(2e-6, -5e-6);
  const Eigen::Vector2d p = s.mesh.rest.col(s.contact) + u;
  Eigen::VectorXd f;
  for (int i = 0; i < 3000; ++i) f = StepLem(s.mesh, s.contact, p, 1e-3, &st);
  const TissueLti g = LinearizeLem(s.mesh, s.mesh.RestVector(), {s.contact});
  const Eigen::Vector2d expect = DcGain(g) * u;
  EXPECT_LT((f - expect).norm(), 1e-3 * expect.norm());
  EXPECT_LT(st.v.norm(), 1e-9);
}

TEST(StepLem, RestStaysAtRest) {
  const Slab s = SmallSlab();
  LemState st = RestState(s.mesh);
  const Eigen::Vector2d p = s.mesh.rest.col(s.contact);
  for (int i = 0; i < 10; ++i) EXPECT_LT(StepLem(s.mesh, s.contact, p, 0.05, &st).norm(), 1e-12);
}

TEST(Multirate, LocalModelBeatsHoldAndFilter) {
  const Slab s = SmallSlab();
  MultirateOptions o;
  o.model_rate_hz = 20;
  o.duration_s = 1.0;
  MultirateRun r[3];
  const MultirateParadigm ps[3] = {MultirateParadigm::kZoh, MultirateParadigm::kLpf, MultirateParadigm::kLocal};
  for (int i = 0; i < 3; ++i) {
    o.paradigm = ps[i];
    r[i] = RunMultirate(s.mesh, s.contact, o);
    std::printf("%s: snr %.2f dB lag %.2f ms (tangential %.2f dB %.2f ms), states %d\n",
                ToString(ps[i]).c_str(), r[i].snr_normal_db, r[i].lag_normal_ms,
                r[i].snr_tangential_db, r[i].lag_tangential_ms, r[i].local_states);
  }
  EXPECT_EQ(r[0].full_updates, 20);
  EXPECT_EQ(r[0].time_s.size(), 1000u);
  EXPECT_GT(r[2].snr_normal_db, r[0].snr_normal_db + 3);
  EXPECT_GT(r[2].snr_normal_db, r[1].snr_normal_db + 3);
  EXPECT_LT(r[2].lag_normal_ms, r[0].lag_normal_ms);
  EXPECT_GT(r[1].lag_normal_ms, r[0].lag_normal_ms);
  EXPECT_EQ(r[2].local_states, 20);
  // The tissue only pushes.
  for (const auto& f : r[2].multirate_n) EXPECT_GE(f.y(), 0.0);
}

TEST(Multirate, RejectsBadOptions) {
  const Slab s = SmallSlab();
  MultirateOptions o;
  o.paradigm = MultirateParadigm::kReduced;
  RTW_EXPECT_THROWS_MESSAGE(RunMultirate(s.mesh, s.contact, o), std::invalid_argument,
      "reduced: no reduced model given");
  o = {};
  o.model_rate_hz = 0;
  RTW_EXPECT_THROWS_MESSAGE(RunMultirate(s.mesh, s.contact, o), std::invalid_argument,
      "model_rate_hz: must be in \\(0, haptic rate\\]");
  RTW_EXPECT_THROWS_MESSAGE(ParseMultirateParadigm("fast"), std::invalid_argument,
      "^paradigm: 'fast' is not one of zoh, lpf, local, reduced$");
}

}  // namespace
}  // namespace rtw::haptics
