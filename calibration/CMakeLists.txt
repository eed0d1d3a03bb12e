# rtw::calibration: Ceres calibration of the twin against recorded data
# (docs/calibration.md): recordings, synthetic recordings, kinematic
# calibration with identifiability and covariance, MJCF/URDF write-back,
# tissue and dynamic identification with MuJoCo in the loop.
add_library(rtw_calibration
  calibration_commands.cc
  dynamics.cc
  identifiability.cc
  kinematic_calibration.cc
  kinematic_model.cc
  mjcf_writer.cc
  recording.cc
  statistics.cc
  synthetic_recording.cc
  tissue.cc)
add_library(rtw::calibration ALIAS rtw_calibration)
target_include_directories(rtw_calibration PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(rtw_calibration PUBLIC rtw::core rtw::twin CLI11::CLI11
                      PRIVATE fmt::fmt rtw_warnings)
# The plot of rtwin calibrate tissue: the project's Python (scripts/install_deps.sh
# puts matplotlib in .venv); RTWIN_PYTHON / RTWIN_SCRIPTS_DIR override at run time.
target_compile_definitions(rtw_calibration PRIVATE
  RTW_PYTHON="${PROJECT_SOURCE_DIR}/.venv/bin/python"
  RTW_SCRIPTS_DIR="${PROJECT_SOURCE_DIR}/scripts")
