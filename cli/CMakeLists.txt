# rtw::cli: the command layer of rtwin (CLI11 subcommands over the libraries)
# and the thin `rtwin` executable. The libraries never depend on this folder.
add_library(rtw_cli
  calibration_commands.cc
  common.cc
  csv_commands.cc
  demo_command.cc
  geometry_command.cc
  haptics_commands.cc
  media_commands.cc
  progress.cc
  provenance.cc
  replay_commands.cc
  teleop_commands.cc
  teleop_run_commands.cc
  teleop_serve_commands.cc
  teleop_video.cc
  twin_commands.cc)
add_library(rtw::cli ALIAS rtw_cli)
target_include_directories(rtw_cli PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
target_link_libraries(rtw_cli
  PUBLIC rtw::core CLI11::CLI11
  PRIVATE rtw::twin rtw::replay rtw::calibration rtw::media rtw::teleop rtw::haptics rtw::experiments mujoco::mujoco fmt::fmt rtw_warnings)

add_executable(rtwin main.cc)
target_link_libraries(rtwin PRIVATE rtw::cli rtw::calibration rtw::twin mujoco::mujoco CLI11::CLI11 fmt::fmt
                      rtw_warnings)
set_target_properties(rtwin PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}"
  BUILD_RPATH "${MuJoCo_LIBRARY_DIR}")

# The build tree's resources, found by rtwin next to itself (cli/common.h):
# links into the source tree, so nothing compiled in names a source path.
set(RTW_BUILD_SHARE "${PROJECT_BINARY_DIR}/share/rtwin")
file(MAKE_DIRECTORY "${RTW_BUILD_SHARE}/mjcf")
file(CREATE_LINK "${PROJECT_SOURCE_DIR}/mjcf/rtw" "${RTW_BUILD_SHARE}/mjcf/rtw" SYMBOLIC)
file(CREATE_LINK "${PROJECT_SOURCE_DIR}/scripts" "${RTW_BUILD_SHARE}/scripts" SYMBOLIC)
file(CREATE_LINK "${PROJECT_SOURCE_DIR}/data" "${RTW_BUILD_SHARE}/data" SYMBOLIC)
file(CREATE_LINK "${PROJECT_SOURCE_DIR}/.venv" "${RTW_BUILD_SHARE}/venv" SYMBOLIC)
