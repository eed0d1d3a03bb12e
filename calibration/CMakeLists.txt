# rtw::calibration: Ceres calibration of the twin against recorded data.
add_library(rtw_calibration
  calibration_commands.cc)
add_library(rtw::calibration ALIAS rtw_calibration)
target_include_directories(rtw_calibration PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(rtw_calibration PUBLIC rtw::core rtw::twin CLI11::CLI11
                      PRIVATE fmt::fmt rtw_warnings)
