#include "rtwin/src/geometry.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/se3.h"

namespace rtw {
namespace {

// The reference geometry, generated from mjcf/rtw/reference_geometry.json
// (cmake/rtw_reference_geometry.cmake): kRef_d1 ... kRef_limits_deg.
#include "rtw_reference_geometry.inc"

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
  g.d1 = kRef_d1;
  g.d2 = kRef_d2;
  g.d3 = kRef_d3;
  g.d4 = kRef_d4;
  g.h = kRef_screw_lead / (2.0 * kPi);
  g.X_BF = Pose<double>::Translation(Eigen::Vector3d(kRef_p_BF[0], kRef_p_BF[1], kRef_p_BF[2]));
  for (int i = 0; i < 3; ++i) {
    g.p_BoA_B[i] = Eigen::Vector3d(kRef_p_BoA_B[i][0], kRef_p_BoA_B[i][1], kRef_p_BoA_B[i][2]);
    g.p_BoU_B[i] = Eigen::Vector3d(kRef_p_BoU_B[i][0], kRef_p_BoU_B[i][1], kRef_p_BoU_B[i][2]);
  }
  for (Range& s : g.stroke) s = {kRef_stroke[0], kRef_stroke[1]};
  g.wrist_to_tip = kRef_wrist_to_tip;
  ApplyLimitSet(LimitSet::kAsBuilt, &g);
  return g;
}

void ApplyLimitSet(LimitSet set, SlaveGeometry* g) {
  const auto apply = [g](int k) {
    const auto range = [](const double (&deg)[2]) { return Range{deg[0] * kDeg, deg[1] * kDeg}; };
    g->m5_limits = range(kRef_limits_deg[k][0]);
    g->m6_limits = range(kRef_limits_deg[k][1]);
    g->t6_limits = range(kRef_limits_deg[k][2]);
  };
  switch (set) {
    case LimitSet::kAsBuilt:
      apply(0);
      return;
    case LimitSet::kNextGeneration:
      apply(1);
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
