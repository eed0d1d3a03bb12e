# rtw::twin: the MuJoCo twin runtime (model ownership, geometry binding,
# full configurations, servo and heartbeat, trajectory simulation).
add_library(rtw_twin
  arm_binding.cc
  indentation.cc
  model.cc
  servo.cc
  simulation.cc
  twin_commands.cc)
add_library(rtw::twin ALIAS rtw_twin)
target_include_directories(rtw_twin PUBLIC "${PROJECT_SOURCE_DIR}")
target_compile_definitions(rtw_twin PUBLIC RTW_MJCF_DIR="${PROJECT_SOURCE_DIR}/mjcf/rtw")
target_link_libraries(rtw_twin PUBLIC rtw::core mujoco::mujoco CLI11::CLI11
                      PRIVATE fmt::fmt rtw_warnings)
# Binaries linking the twin find libmujoco without LD_LIBRARY_PATH.
set_target_properties(rtw_twin PROPERTIES INTERFACE_LINK_OPTIONS
                      "-Wl,-rpath,${MuJoCo_LIBRARY_DIR}")
