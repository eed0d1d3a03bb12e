# rtw::replay: tracked-trial readers, placement, IK replay and statistics,
# dynamic replay in the MuJoCo twin.
add_library(rtw_replay
  dynamic_replay.cc
  placement.cc
  ports.cc
  replay.cc
  report.cc
  run.cc
  setup.cc
  statistics.cc
  synthetic_trial.cc
  trial.cc)
add_library(rtw::replay ALIAS rtw_replay)
# The suturing targets (TargetSurfaceFrame), from the file the MJCF generator reads.
include(rtw_reference_geometry)
rtw_suturing_targets("${PROJECT_SOURCE_DIR}/mjcf/rtw/suturing_targets.json"
                     "${PROJECT_BINARY_DIR}/generated/rtw_suturing_targets.inc")
target_include_directories(rtw_replay PRIVATE "${PROJECT_BINARY_DIR}/generated")
target_include_directories(rtw_replay PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
target_link_libraries(rtw_replay PUBLIC rtw::core rtw::twin PRIVATE fmt::fmt rtw_warnings)
find_package(Threads REQUIRED)
target_link_libraries(rtw_replay PUBLIC Threads::Threads)

