// Jet instantiations of the kinematics (see kinematics_instantiate.h).
#include <ceres/jet.h>

#include "rtwin/src/kinematics_instantiate.h"

namespace rtw {

using Jet1 = ceres::Jet<double, 1>;
RTW_INSTANTIATE_KINEMATICS(Jet1)
using Jet3 = ceres::Jet<double, 3>;
RTW_INSTANTIATE_KINEMATICS(Jet3)
using Jet6 = ceres::Jet<double, 6>;
RTW_INSTANTIATE_KINEMATICS(Jet6)

}  // namespace rtw
