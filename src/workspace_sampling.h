// Seeded sampling of the slave's working region, for tests, benchmarks and
// synthetic data. The caller owns the generator (no global random state).
#ifndef RTW_SRC_WORKSPACE_SAMPLING_H_
#define RTW_SRC_WORKSPACE_SAMPLING_H_

#include <array>
#include <random>

#include "rtwin/src/kinematics.h"

namespace rtw {

// A configuration in the working region: gross-stage angles within +-0.25
// rad, legs within stroke, insertion >= 3 cm, yaw in [0.05, 1.5] rad.
struct Configuration {
  std::array<double, 3> l;
  double t6, m5, m6;
  FkSolution<double> fk;  // its forward kinematics
};

// Rejection-samples until FK succeeds within limits with enough insertion.
inline Configuration SampleConfiguration(const SlaveGeometry& g, std::mt19937_64& rng,
                                         LegModel model = LegModel::kApproximate) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  while (true) {
    Configuration c;
    const std::array<double, 3> t123{0.25 * u(rng), 0.25 * u(rng), 0.25 * u(rng)};
    const auto legs = SolveLegs(g, t123, model);
    for (int i = 0; i < 3; ++i) c.l[i] = legs[i].length;
    c.t6 = 3.1 * u(rng);
    c.m5 = 0.05 + 0.725 * (u(rng) + 1.0);
    c.m6 = 2.3 * u(rng);
    FkOptions options;
    options.legs = model;
    c.fk = SolveFk(g, c.l, c.t6, c.m5, c.m6, options);
    if (c.fk.status == Status::kOk && c.fk.q.m4 >= 0.03) return c;
  }
}

}  // namespace rtw

#endif  // RTW_SRC_WORKSPACE_SAMPLING_H_
