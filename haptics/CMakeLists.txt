# rtw::haptics: thesis ch. 5-6. The four haptic paradigms with SNR and lag,
# lumped element and linear FEM meshes, LEM constants from the FEM element,
# linearised mesh models, balanced reduction (rtw::control), local models and
# the multirate haptic loop (docs/haptics.md).
add_library(rtw_haptics
  commands.cc
  fem.cc
  flex_tissue.cc
  lem.cc
  lem_from_fem.cc
  linear_model.cc
  local_model.cc
  multirate.cc
  paradigms.cc
  reduction.cc
  teleop_multirate.cc)
add_library(rtw::haptics ALIAS rtw_haptics)
# Measured slower as a unity build (92 core-s against 80 file by file): its
# Eigen-heavy files gain nothing from sharing and the batch is optimised as one.
set_target_properties(rtw_haptics PROPERTIES UNITY_BUILD OFF)
target_include_directories(rtw_haptics PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
# flex_tissue.cc: the twin's MuJoCo flex pad (rtw::twin, MuJoCo).
# teleop_multirate.cc: the pad in the bilateral loop of rtw::teleop.
target_link_libraries(rtw_haptics PUBLIC Eigen3::Eigen rtw::control rtw::twin rtw::teleop mujoco::mujoco PRIVATE fmt::fmt rtw_warnings)
