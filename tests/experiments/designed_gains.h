// The gains of the designs of docs/teleop.md (what DesignedPalpationGains
// returns; the design search itself is tested in tests/teleop/design_test.cc),
// given here to spare the trial tests the search.
#ifndef RTW_TESTS_EXPERIMENTS_DESIGNED_GAINS_H_
#define RTW_TESTS_EXPERIMENTS_DESIGNED_GAINS_H_

#include "teleop/bilateral.h"

namespace rtw::testing {

inline const teleop::Gains kPerr{0.201269, 0.00346049, 0.737354, 0.0};
inline const teleop::Gains kPff{0.201339, 0.00371247, 0.699795, 0.5};

}  // namespace rtw::testing

#endif  // RTW_TESTS_EXPERIMENTS_DESIGNED_GAINS_H_
