#include "src/geometry.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace rtw {
namespace {

constexpr double kDeg = kPi / 180.0;

void Require(bool ok, const std::string& source, const std::string& field,
             const std::string& what) {
  if (!ok) {
    throw std::invalid_argument(
        fmt::format("{}: field '{}': {}", source, field, what));
  }
}

void CheckRange(const Range& r, const std::string& source,
                const std::string& field) {
  Require(std::isfinite(r.lo) && std::isfinite(r.hi), source, field,
          "limits must be finite numbers");
  Require(r.lo < r.hi, source, field,
          fmt::format("empty range [{}, {}]: min must be below max", r.lo, r.hi));
}

}  // namespace

SlaveGeometry ReferenceGeometry() {
  SlaveGeometry g;
  g.d1 = 0.30;
  g.d2 = 0.25;
  g.d3 = 0.15;
  g.d4 = 0.30;
  g.h = 0.002 / (2.0 * kPi);  // 2 mm lead
  g.X_BF = Pose<double>::Translation(Eigen::Vector3d(0.25, 0.0, 0.15));
  g.p_BoA_B = {Eigen::Vector3d(0.2100, 0.0000, 0.1500),
               Eigen::Vector3d(0.1200, 0.0520, 0.1500),
               Eigen::Vector3d(0.1200, -0.0520, 0.1500)};
  g.p_BoU_B = {Eigen::Vector3d(0.4394, 0.0000, -0.1777),
               Eigen::Vector3d(0.0053, 0.2507, -0.1777),
               Eigen::Vector3d(0.0053, -0.2507, -0.1777)};
  for (Range& s : g.stroke) s = {0.33, 0.47};
  g.wrist_to_tip = 0.05;
  ApplyLimitSet(LimitSet::kAsBuilt, &g);
  return g;
}

void ApplyLimitSet(LimitSet set, SlaveGeometry* g) {
  switch (set) {
    case LimitSet::kAsBuilt:
      g->m5_limits = {0.0, 90.0 * kDeg};
      g->m6_limits = {-135.0 * kDeg, 135.0 * kDeg};
      g->t6_limits = {-360.0 * kDeg, 360.0 * kDeg};
      return;
    case LimitSet::kNextGeneration:
      g->m5_limits = {0.0, 135.0 * kDeg};
      g->m6_limits = {-360.0 * kDeg, 360.0 * kDeg};
      g->t6_limits = {-500.0 * kDeg, 500.0 * kDeg};
      return;
  }
}

void ValidateGeometry(const SlaveGeometry& g, const std::string& source) {
  const auto positive = [&](double x, const char* name) {
    Require(std::isfinite(x) && x > 0, source, name,
            fmt::format("must be a positive length in metres, got {}", x));
  };
  positive(g.d1, "d1");
  positive(g.d2, "d2");
  positive(g.d3, "d3");
  positive(g.d4, "d4");
  Require(std::isfinite(g.h) && g.h >= 0, source, "h",
          fmt::format("screw pitch must be >= 0 m/rad, got {}", g.h));
  Require(std::isfinite(g.wrist_to_tip) && g.wrist_to_tip >= 0, source,
          "wrist_to_tip",
          fmt::format("must be >= 0 m, got {}", g.wrist_to_tip));
  Require(g.X_BF.p.allFinite(), source, "p_BF", "must be finite");
  Require(g.X_BF.R.allFinite(), source, "R_BF", "must be finite");
  const double ortho =
      (g.X_BF.R.transpose() * g.X_BF.R - Eigen::Matrix3d::Identity()).norm();
  Require(ortho < 1e-9 && g.X_BF.R.determinant() > 0, source, "R_BF",
          fmt::format("not a rotation matrix (|R^T R - I| = {:.3g}, det = {:.6g})",
                      ortho, g.X_BF.R.determinant()));
  for (int i = 0; i < 3; ++i) {
    const std::string leg = fmt::format("legs[{}]", i);
    Require(g.p_BoA_B[i].allFinite(), source, leg + ".A", "must be finite");
    Require(g.p_BoU_B[i].allFinite(), source, leg + ".U", "must be finite");
    Require((g.p_BoA_B[i] - g.p_BoU_B[i]).norm() > 1e-6, source, leg,
            "A and B coincide");
    CheckRange(g.stroke[i], source, leg + ".stroke");
    Require(g.stroke[i].lo > 0, source, leg + ".stroke",
            "minimum stroke must be positive");
  }
  CheckRange(g.m5_limits, source, "limits.m5");
  Require(g.m5_limits.lo >= -1e-12 && g.m5_limits.hi <= kPi + 1e-12, source,
          "limits.m5", "yaw limits must lie in the mechanical range [0, pi]");
  CheckRange(g.m6_limits, source, "limits.m6");
  CheckRange(g.t6_limits, source, "limits.t6");
}

}  // namespace rtw
