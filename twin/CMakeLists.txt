# rtw::twin: the MuJoCo twin runtime (model ownership, geometry binding,
# full configurations, servo and heartbeat, trajectory simulation).
add_library(rtw_twin
  arm_binding.cc
  fault_report.cc
  flex_grid.cc
  palpation.cc
  model.cc
  servo.cc
  simulation.cc
  stepping_loop.cc)
add_library(rtw::twin ALIAS rtw_twin)
target_include_directories(rtw_twin PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
target_link_libraries(rtw_twin PUBLIC rtw::core mujoco::mujoco PRIVATE fmt::fmt rtw_warnings)
# Binaries of the build tree find libmujoco through CMake's build rpath (the
# folder of the imported mujoco::mujoco); installed ones through
# $ORIGIN/../lib (cmake/rtw_install.cmake).
