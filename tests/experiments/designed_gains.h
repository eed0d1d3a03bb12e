// The gains of the designs of docs/teleop.md (what DesignedPalpationGains
// returns; the design search itself is tested in tests/teleop/design_test.cc),
// given here to spare the trial tests the search.
#ifndef RTW_TESTS_EXPERIMENTS_DESIGNED_GAINS_H_
#define RTW_TESTS_EXPERIMENTS_DESIGNED_GAINS_H_

#include "rtwin/teleop/bilateral.h"

namespace rtw::testing {

// SI: kp N/m, kd N s/m (0.201269 N/mm, 0.00346049 N s/mm for PERR).
inline const teleop::Gains kPerr{201.269, 3.46049, 0.737354, 0.0};
inline const teleop::Gains kPff{201.339, 3.71247, 0.699795, 0.5};

}  // namespace rtw::testing

#endif  // RTW_TESTS_EXPERIMENTS_DESIGNED_GAINS_H_
