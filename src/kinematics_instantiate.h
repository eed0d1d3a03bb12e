// Explicit instantiation of the templated kinematics for one scalar type; used
// by kinematics.cc (double) and kinematics_jets_*.cc (ceres::Jet), split over
// several translation units so that a parallel build compiles them at once.
#ifndef RTW_SRC_KINEMATICS_INSTANTIATE_H_
#define RTW_SRC_KINEMATICS_INSTANTIATE_H_

#include "rtwin/src/kinematics_impl.h"

#define RTW_INSTANTIATE_KINEMATICS(T)                                        \
  template MillirobotSolution<T> SolveMillirobotIk<T>(const Pose<T>&, int, bool); \
  template Pose<T> MillirobotFk<T>(const std::array<T, 3>&, const T&,        \
                                   const T&, const T&);                      \
  template std::array<LegSolution<T>, 3> SolveLegs<T>(                       \
      const SlaveGeometryT<T>&, const std::array<T, 3>&, LegModel);          \
  template IkSolution<T> SolveIk<T>(const SlaveGeometryT<T>&, const Pose<T>&, \
                                    const IkOptions&);                       \
  template std::vector<IkSolution<T>> EnumerateIk<T>(                        \
      const SlaveGeometryT<T>&, const Pose<T>&, IkOptions);                  \
  template Pose<T> ChainFk<T>(const SlaveGeometryT<T>&,                      \
                              const std::array<T, 6>&, const T&, const T&);  \
  template FkSolution<T> SolveFk<T>(const SlaveGeometryT<T>&,                \
                                    const std::array<T, 3>&, const T&,       \
                                    const T&, const T&, const FkOptions&);

#endif  // RTW_SRC_KINEMATICS_INSTANTIATE_H_
