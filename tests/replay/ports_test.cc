// Port placement search: finds a port from which a motion designed for it is
// fully reachable, where the training-box port is not.
#include "rtwin/replay/ports.h"

#include <cmath>

#include <gtest/gtest.h>

namespace rtw::replay {
namespace {

using testing::Exactly;

TEST(PortsTest, DefaultSpecIsTheTrainingBoxPort) {
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    EXPECT_LT(
        (PortFrame(DefaultPortSpec(arm), arm).matrix() - PortFrameInTarget(arm).matrix()).norm(),
        1e-15);
  }
  // A tilt turns the tool axis off the line to the target by that angle.
  PortSpec s = DefaultPortSpec(Arm::kRight);
  s.tilt = 10 * kDeg;
  s.tilt_direction = 90 * kDeg;
  const Pose<double> X = PortFrame(s, Arm::kRight);
  EXPECT_NEAR(std::acos(X.R.col(2).dot(X.p.normalized())), 10 * kDeg, 1e-12);
  EXPECT_LT((X.p - PortFrameInTarget(Arm::kRight).p).norm(), 1e-15);
  EXPECT_LT((X.R.transpose() * X.R - Eigen::Matrix3d::Identity()).norm(), 1e-15);
}

// A right-arm motion within every limit when seen from the port `spec`.
Trial DesignedFor(const PortSpec& spec, const SlaveGeometry& g) {
  const Pose<double> X_SF = PortFrame(spec, Arm::kRight);
  const Pose<double> X_ET = Pose<double>::Translation(Eigen::Vector3d(0, 0, -g.wrist_to_tip));
  Stream s;
  s.name = "right";
  for (int i = 0; i <= 400; ++i) {
    const double t = i / 100.0;
    const std::array<double, 3> t123{0.12 * std::sin(t), 0.1 * std::cos(0.7 * t) - 0.05,
                                     0.1 * std::sin(0.5 * t)};
    const auto legs = SolveLegs(g, t123, LegModel::kApproximate);
    const FkSolution<double> fk =
        SolveFk(g, {legs[0].length, legs[1].length, legs[2].length}, 1.5 * std::sin(t),
                0.8 + 0.5 * std::sin(1.3 * t), 1.2 * std::cos(0.9 * t));
    EXPECT_EQ(fk.status, Status::kOk);
    s.t.push_back(t);
    s.X.push_back(X_SF * fk.X_FE * X_ET);  // tracked tip in S
  }
  Trial trial;
  trial.name = "designed";
  trial.format = "rtwin";
  trial.streams = {s};
  return trial;
}

TEST(PortsTest, FindsThePortAMotionWasMadeFor) {
  const SlaveGeometry g = ReferenceGeometry();
  PortSpec target;
  target.elevation = 50 * kDeg;
  target.azimuth = -30 * kDeg;  // a port the training-box one cannot stand in for
  target.distance = 0.2;
  const Trial trial = DesignedFor(target, g);
  PortSearchOptions o;
  o.elevations = {30 * kDeg, 50 * kDeg};
  o.azimuth_offsets = {0.0, 30 * kDeg, -30 * kDeg};
  o.distances = {0.18, 0.2};
  o.tilts = {0.0, 10 * kDeg};
  o.tilt_directions = 2;
  o.stride = 2;
  o.jobs = 2;
  EXPECT_EQ(PortCandidateCount(o), 2 * 3 * 2 * 3 + 1);
  std::atomic<std::int64_t> progress{0};
  const PortSearchResult r = SearchPorts(g, DefaultPlacement(), {trial}, ReplayOptions{}, o,
                                         &progress);
  EXPECT_FALSE(r.searched[0]);  // no left stream
  ASSERT_TRUE(r.searched[1]);
  EXPECT_EQ(progress.load(), 2 * PortCandidateCount(o));
  const std::vector<PortScore>& scores = r.scores[1];
  ASSERT_EQ(static_cast<std::int64_t>(scores.size()), PortCandidateCount(o));
  const PortScore& best = scores.front();
  EXPECT_DOUBLE_EQ(best.reachable_fraction, 1.0);
  EXPECT_NEAR(best.spec.elevation, target.elevation, 1e-12);
  EXPECT_NEAR(best.spec.azimuth, target.azimuth, 1e-12);
  EXPECT_NEAR(best.spec.distance, target.distance, 1e-12);
  EXPECT_EQ(best.spec.tilt, 0.0);
  EXPECT_EQ(best.samples, 201);  // every second sample
  EXPECT_GT(best.min_normalized_margin, 0.0);
  // Sorted: fraction, then margin.
  for (std::size_t k = 1; k < scores.size(); ++k) {
    EXPECT_TRUE(scores[k - 1].reachable_fraction > scores[k].reachable_fraction ||
                (scores[k - 1].reachable_fraction == scores[k].reachable_fraction &&
                 scores[k - 1].min_normalized_margin >= scores[k].min_normalized_margin));
  }
  int defaults = 0;
  for (const PortScore& s : scores) {
    if (!s.is_default) continue;
    ++defaults;
    EXPECT_LT(s.reachable_fraction, 1.0);  // the training-box port does not fit
  }
  EXPECT_EQ(defaults, 1);

  // The best placement as a placement file reads back.
  Placement p = DefaultPlacement();
  p.arms[1].X_SF = best.X_SF;
  const Placement back = PlacementFromJson(PlacementToJson(p), "best.json");
  EXPECT_LT((back.arms[1].X_SF.matrix() - best.X_SF.matrix()).norm(), 1e-15);
  EXPECT_FALSE(back.arms[1].X_tool_E.has_value());
  EXPECT_DOUBLE_EQ(ToJson(best)["elevation_deg"].get<double>(), 50.0);
}

TEST(PortsTest, ValidateNamesTheFieldOutOfRange) {
  EXPECT_NO_THROW(ValidatePortSearchOptions(DefaultPortSearchOptions()));
  const auto expect = [](void (*edit)(PortSearchOptions*), const std::string& message) {
    PortSearchOptions o = DefaultPortSearchOptions();
    edit(&o);
    RTW_EXPECT_THROWS_MESSAGE(ValidatePortSearchOptions(o), std::invalid_argument,
                              Exactly(message));
  };
  expect([](PortSearchOptions* o) { o->distances = {2.5}; }, "distance: use 0.02..2 m");
  expect([](PortSearchOptions* o) { o->elevations = {std::nan("")}; },
         "elevation_deg: use 0..85 deg");
  expect([](PortSearchOptions* o) { o->tilts = {-0.1}; }, "tilt_deg: use 0..60 deg");
  expect([](PortSearchOptions* o) { o->tilt_directions = 0; }, "tilt_directions: use 1..72");
  expect([](PortSearchOptions* o) { o->top = 0; }, "top: use >= 1");
}

}  // namespace
}  // namespace rtw::replay
