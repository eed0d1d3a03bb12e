# rtw::calibration: Ceres calibration of the twin against recorded data
# (docs/calibration.md): recordings, synthetic recordings, kinematic
# calibration with identifiability and covariance, MJCF/URDF write-back,
# tissue and dynamic identification with MuJoCo in the loop; the jobs of
# synth-recording and calibrate * (typed options and results) for the CLI and
# Python.
add_library(rtw_calibration
  jobs.cc
  dynamics.cc
  fit_status.cc
  identifiability.cc
  kinematic_calibration.cc
  kinematic_report.cc
  kinematic_model.cc
  mjcf_writer.cc
  recording.cc
  solver_logging.cc
  statistics.cc
  synthetic_recording.cc
  tissue.cc
  tissue_curves.cc
  tissue_rig.cc)
add_library(rtw::calibration ALIAS rtw_calibration)
target_include_directories(rtw_calibration PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
target_link_libraries(rtw_calibration PUBLIC rtw::core rtw::twin Ceres::ceres
                      PRIVATE fmt::fmt rtw_warnings)
