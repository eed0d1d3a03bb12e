#include "rtwin/src/kinematics_batch.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "rtwin/src/workspace_sampling.h"

namespace rtw {
namespace {

// Bit patterns, so that -0 and +0 (and NaN payloads) count as different.
std::uint64_t Bits(double x) { return std::bit_cast<std::uint64_t>(x); }

// Every field of two solutions, bit for bit; `what` names the pose.
void ExpectSame(const IkSolution<double>& a, const IkSolution<double>& b,
                const std::string& what) {
  ASSERT_EQ(a.status, b.status) << what << ": " << StatusWord(a.status) << " vs "
                                << StatusWord(b.status);
  EXPECT_EQ(a.yaw_singular, b.yaw_singular) << what;
  EXPECT_EQ(a.branch.millirobot, b.branch.millirobot) << what;
  EXPECT_EQ(a.branch.t3, b.branch.t3) << what;
  EXPECT_EQ(a.branch.t12, b.branch.t12) << what;
  EXPECT_EQ(a.branch.t45, b.branch.t45) << what;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(Bits(a.q.l[i]), Bits(b.q.l[i])) << what << " l" << i;
  for (int i = 0; i < 6; ++i) EXPECT_EQ(Bits(a.q.t[i]), Bits(b.q.t[i])) << what << " t" << i;
  EXPECT_EQ(Bits(a.q.m4), Bits(b.q.m4)) << what;
  EXPECT_EQ(Bits(a.q.m5), Bits(b.q.m5)) << what;
  EXPECT_EQ(Bits(a.q.m6), Bits(b.q.m6)) << what;
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(Bits(a.q.m123[i]), Bits(b.q.m123[i])) << what;
    const LegSolution<double>& la = a.legs[i];
    const LegSolution<double>& lb = b.legs[i];
    EXPECT_EQ(Bits(la.length), Bits(lb.length)) << what << " leg " << i;
    EXPECT_EQ(Bits(la.distance), Bits(lb.distance)) << what << " leg " << i;
    EXPECT_EQ(Bits(la.th_l1), Bits(lb.th_l1)) << what;
    EXPECT_EQ(Bits(la.th_l2), Bits(lb.th_l2)) << what;
    EXPECT_EQ(Bits(la.th_l4), Bits(lb.th_l4)) << what;
    EXPECT_EQ(Bits(la.th_l5), Bits(lb.th_l5)) << what;
    EXPECT_EQ(la.ok, lb.ok) << what;
  }
}

// Reachable poses (random configurations within the limits), unreachable
// ones (random positions and orientations, most of them outside the
// workspace or out of the mechanical ranges), and the special cases: yaw
// singular, wrist at the port, non-finite, deep and negative insertion.
std::vector<Pose<double>> Poses(const SlaveGeometry& g, int reachable, int random) {
  std::mt19937_64 rng(7);
  std::vector<Pose<double>> out;
  for (int k = 0; k < reachable; ++k) out.push_back(SampleConfiguration(g, rng).fk.X_FE);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < random; ++k) {
    const Eigen::Quaterniond q =
        Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    const Eigen::Vector3d p(0.1 * u(rng), 0.1 * u(rng), -0.2 + 0.25 * u(rng));
    out.push_back(PoseFromQuaternion(p, q));
  }
  for (double yaw : {0.0, 1e-10, -1e-10, kPi, kPi - 1e-10, 0.3, 1.2}) {
    for (double m4 : {0.0, 1e-10, 0.05, 0.15, 0.3, 1.5, -0.08}) {
      Pose<double> X = MillirobotFk<double>({0.1, -0.2, 0.3}, m4, yaw, 0.4);
      out.push_back(X);
      X.p.y() = std::nan("");
      out.push_back(X);
      X.p.y() = INFINITY;
      out.push_back(X);
    }
  }
  out.push_back(Pose<double>::Identity());
  out.push_back(Pose<double>::Make(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.08)));
  return out;
}

// The reference geometry with the port frame turned and the leg anchors
// moved, as a calibration leaves them: no zero in R_BF, so the order of
// every sum in the kernel's matrix products matters.
SlaveGeometry Calibrated() {
  SlaveGeometry g = ReferenceGeometry();
  g.X_BF.R = (Eigen::AngleAxisd(0.03, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()))
                 .toRotationMatrix();
  g.X_BF.p += Eigen::Vector3d(1.3e-3, -0.7e-3, 0.9e-3);
  for (int i = 0; i < 3; ++i) {
    g.p_BoA_B[i] += Eigen::Vector3d(0.4e-3 * i, -0.3e-3, 0.2e-3 * (i - 1));
    g.p_BoU_B[i] += Eigen::Vector3d(-0.2e-3, 0.5e-3 * (i - 1), 0.1e-3 * i);
  }
  return g;
}

class KinematicsBatchTest : public ::testing::TestWithParam<bool> {
 protected:
  SlaveGeometry g_ = GetParam() ? Calibrated() : ReferenceGeometry();
};

// Both paths against SolveIk, pose by pose, for several option sets; the
// pose count (not a multiple of 4) exercises the kernel's tail.
TEST_P(KinematicsBatchTest, BothPathsEqualSolveIkBitForBit) {
  const std::vector<Pose<double>> poses = Poses(g_, 3000, 3001);
  const SlaveJoints<double> previous = SolveIk(g_, poses[0]).q;
  std::vector<IkOptions> option_sets(5);
  option_sets[1].check_limits = false;
  option_sets[2].previous = &previous;
  option_sets[3].legs = LegModel::kExact;
  option_sets[4].port_angles = true;
  for (std::size_t o = 0; o < option_sets.size(); ++o) {
    const IkOptions& options = option_sets[o];
    std::vector<IkBatchPath> paths = {IkBatchPath::kScalar, IkBatchPath::kAuto};
    if (IkBatchAvx2Available()) paths.push_back(IkBatchPath::kAvx2);
    for (IkBatchPath path : paths) {
      const std::vector<IkSolution<double>> batch = SolveIkBatch(g_, poses, options, path);
      ASSERT_EQ(batch.size(), poses.size());
      for (std::size_t k = 0; k < poses.size(); ++k) {
        ExpectSame(batch[k], SolveIk(g_, poses[k], options),
                   "options " + std::to_string(o) + " path " + IkBatchPathWord(path) +
                       " pose " + std::to_string(k));
        if (HasFailure()) return;
      }
    }
  }
}

// The kernel really solves the regular poses (the test above would also
// pass if every pose fell back to SolveIk), and every status of the scalar
// code occurs among the poses compared.
TEST_P(KinematicsBatchTest, KernelSolvesRegularPosesAndStatusesVary) {
  if (!IkBatchAvx2Available()) GTEST_SKIP() << "no AVX2 on this CPU";
  const std::vector<Pose<double>> poses = Poses(g_, 2000, 2000);
  std::vector<IkSolution<double>> out(poses.size());
  const std::size_t kernel =
      SolveIkBatch(g_, poses.data(), 2000, IkOptions(), out.data(), IkBatchPath::kAvx2);
  EXPECT_GE(kernel, 1990u);  // reachable poses: nearly all on the regular path
  std::vector<int> seen(static_cast<int>(Status::kSingular) + 1, 0);
  SolveIkBatch(g_, poses.data(), poses.size(), IkOptions(), out.data(), IkBatchPath::kAvx2);
  for (const IkSolution<double>& s : out) ++seen[static_cast<int>(s.status)];
  for (Status s : {Status::kOk, Status::kInvalidInput, Status::kWristAtPort,
                   Status::kOutOfReach, Status::kBranchOutOfRange, Status::kLegStrokeExceeded,
                   Status::kYawOutOfRange}) {
    EXPECT_GT(seen[static_cast<int>(s)], 0) << StatusWord(s);
  }
}

TEST_P(KinematicsBatchTest, PathResolution) {
  IkOptions exact;
  exact.legs = LegModel::kExact;
  EXPECT_EQ(ResolveIkBatchPath(g_, exact), IkBatchPath::kScalar);
  EXPECT_EQ(ResolveIkBatchPath(g_, IkOptions(), IkBatchPath::kScalar), IkBatchPath::kScalar);
  if (IkBatchAvx2Available()) {
    EXPECT_EQ(ResolveIkBatchPath(g_, IkOptions()), IkBatchPath::kAvx2);
  } else {
    EXPECT_THROW(ResolveIkBatchPath(g_, IkOptions(), IkBatchPath::kAvx2), std::runtime_error);
  }
  EXPECT_EQ(SolveIkBatch(g_, std::vector<Pose<double>>{}).size(), 0u);
}

// Quaternion rows (x, y, z, qw, qx, qy, qz) of the finite poses, the
// quaternion scaled by `scale`.
std::vector<double> Rows(const std::vector<Pose<double>>& poses, double scale) {
  std::vector<double> rows;
  for (const Pose<double>& X : poses) {
    if (!X.p.allFinite()) continue;
    const Eigen::Quaterniond q = QuaternionFromRotation(X.R);
    rows.insert(rows.end(), {X.p.x(), X.p.y(), X.p.z(), scale * q.w(), scale * q.x(),
                             scale * q.y(), scale * q.z()});
  }
  return rows;
}

// SolveIkRows: each row's status and 12 joints are SolveIk's of the row's
// pose, bit for bit, on both paths and with the limits off; NaN joints where
// the status computes none.
TEST_P(KinematicsBatchTest, RowsEqualSolveIkOfTheirPose) {
  const std::vector<double> rows = Rows(Poses(g_, 1500, 1501), 1.0);
  const std::size_t n = rows.size() / 7;
  std::vector<IkRowsOptions> option_sets(3);
  option_sets[1].ik.check_limits = false;
  option_sets[2].path = IkBatchPath::kScalar;
  std::vector<int> seen(static_cast<int>(Status::kSingular) + 1, 0);
  for (std::size_t o = 0; o < option_sets.size(); ++o) {
    std::vector<std::uint8_t> status(n, 255);
    std::vector<double> joints(12 * n, 7.0);
    ASSERT_EQ(SolveIkRows(g_, rows.data(), n, option_sets[o], status.data(), joints.data()), n);
    for (std::size_t k = 0; k < n; ++k) {
      const IkSolution<double> s = SolveIk(g_, PoseFromRow(&rows[7 * k]), option_sets[o].ik);
      ASSERT_EQ(status[k], static_cast<std::uint8_t>(s.status)) << "options " << o << " row " << k;
      ++seen[status[k]];
      const double want[12] = {s.q.l[0], s.q.l[1], s.q.l[2], s.q.t[0], s.q.t[1], s.q.t[2],
                               s.q.t[3], s.q.t[4], s.q.t[5], s.q.m4,   s.q.m5,   s.q.m6};
      for (int c = 0; c < 12; ++c) {
        const double got = joints[12 * k + c];
        if (JointsComputed(s.status)) {
          ASSERT_EQ(Bits(got), Bits(want[c])) << "options " << o << " row " << k << " col " << c;
        } else {
          ASSERT_TRUE(std::isnan(got)) << "row " << k << " col " << c;
        }
      }
    }
  }
  EXPECT_GT(seen[static_cast<int>(Status::kOk)], 1000);
  EXPECT_GT(seen[static_cast<int>(Status::kOutOfReach)], 0);
}

// An invalid row (not finite, a quaternion off unit) stops the solve there:
// its index comes back and the rows before it are solved; with normalize a
// scaled quaternion is accepted and gives the unit one's answer.
TEST_P(KinematicsBatchTest, RowsStopAtTheFirstInvalidRow) {
  const std::vector<Pose<double>> poses = Poses(g_, 200, 0);
  std::vector<double> rows = Rows(poses, 1.0);
  const std::size_t n = rows.size() / 7;
  std::vector<std::uint8_t> status(n, 255);
  std::vector<double> joints(12 * n, 7.0);
  for (IkBatchPath path : {IkBatchPath::kAuto, IkBatchPath::kScalar}) {
    IkRowsOptions options;
    options.path = path;
    for (const auto& [k, c, v] : {std::tuple<std::size_t, int, double>{70, 2, NAN},
                                  {130, 5, INFINITY}, {3, 3, 1.001}, {64, 0, -INFINITY},
                                  {n - 1, 6, NAN}}) {
      std::vector<double> bad = rows;
      bad[7 * k + c] = v;
      std::fill(status.begin(), status.end(), 255);
      EXPECT_EQ(SolveIkRows(g_, bad.data(), n, options, status.data(), joints.data()), k)
          << IkBatchPathWord(path);
      EXPECT_FALSE(ValidPoseRow(&bad[7 * k], false));
      for (std::size_t i = 0; i < k; ++i) EXPECT_NE(status[i], 255) << "row " << i;
      EXPECT_EQ(status[k], 255);
    }
  }
  const std::vector<double> scaled = Rows(poses, 3.0);
  EXPECT_EQ(SolveIkRows(g_, scaled.data(), n, IkRowsOptions(), status.data(), joints.data()), 0u);
  IkRowsOptions normalize;
  normalize.normalize = true;
  std::vector<std::uint8_t> status2(n);
  std::vector<double> joints2(12 * n);
  ASSERT_EQ(SolveIkRows(g_, scaled.data(), n, normalize, status2.data(), joints2.data()), n);
  ASSERT_EQ(SolveIkRows(g_, rows.data(), n, IkRowsOptions(), status.data(), joints.data()), n);
  for (std::size_t k = 0; k < n; ++k) {
    EXPECT_EQ(status2[k], status[k]);
    for (int c = 0; c < 12 && JointsComputed(static_cast<Status>(status[k])); ++c) {
      EXPECT_NEAR(joints2[12 * k + c], joints[12 * k + c], 1e-12) << "row " << k;
    }
  }
  std::vector<double> zero = rows;
  for (int c = 3; c < 7; ++c) zero[7 * 5 + c] = 0.0;
  EXPECT_EQ(SolveIkRows(g_, zero.data(), n, normalize, status2.data(), joints2.data()), 5u);
}

INSTANTIATE_TEST_SUITE_P(Geometries, KinematicsBatchTest, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "Calibrated" : "Reference"; });

}  // namespace
}  // namespace rtw
