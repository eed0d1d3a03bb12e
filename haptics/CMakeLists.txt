# rtw::haptics: thesis ch. 5-6. The four haptic paradigms with SNR and lag,
# lumped element and linear FEM meshes, LEM constants from the FEM element,
# linearised mesh models, balanced reduction (rtw::control), local models and
# the multirate haptic loop (docs/haptics.md).
add_library(rtw_haptics
  fem.cc
  lem.cc
  lem_from_fem.cc
  linear_model.cc
  local_model.cc
  multirate.cc
  contact_mechanics.cc
  paradigms.cc
  reduction.cc)
add_library(rtw::haptics ALIAS rtw_haptics)
# Measured slower as a unity build (92 core-s against 80 file by file): its
# Eigen-heavy files gain nothing from sharing and the batch is optimised as one.
set_target_properties(rtw_haptics PROPERTIES UNITY_BUILD OFF)
target_include_directories(rtw_haptics PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
# Pure numerics on rtw::control (and rtw::base's CPU clock): no MuJoCo (the flex pad and the pad in the
# teleoperation loop are rtw::experiments).
target_link_libraries(rtw_haptics PUBLIC Eigen3::Eigen rtw::control rtw::base PRIVATE fmt::fmt rtw_warnings)
