// Jet instantiations of the kinematics (see kinematics_instantiate.h).
#include <ceres/jet.h>

#include "rtwin/src/kinematics_instantiate.h"

namespace rtw {

using Jet7 = ceres::Jet<double, 7>;
RTW_INSTANTIATE_KINEMATICS(Jet7)
using Jet12 = ceres::Jet<double, 12>;
RTW_INSTANTIATE_KINEMATICS(Jet12)

}  // namespace rtw
