# rtw::experiments: the twin-bound experiments (MuJoCo in the loop) on the
# pure numerics of rtw::teleop and rtw::haptics: the palpation trials of
# thesis 4.6 (simulated operator, PERR/KFF/P+FF against the gel or a virtual
# tissue), the teleop run/compare studies, the MuJoCo flex pad and its
# reduced paradigm, the flex pad in the teleoperation loop, the indentation
# experiment, and the haptics jobs that drive them (docs/teleop.md,
# docs/haptics.md, docs/palpation.md).
add_library(rtw_experiments
  flex_tissue.cc
  haptics_jobs.cc
  indentation.cc
  palpation_observers.cc
  palpation_run.cc
  palpation_trial.cc
  teleop_multirate.cc
  teleop_serve.cc
  virtual_tissue_trial.cc)
add_library(rtw::experiments ALIAS rtw_experiments)
target_include_directories(rtw_experiments PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
find_package(Threads REQUIRED)
target_link_libraries(rtw_experiments
  PUBLIC rtw::twin rtw::teleop rtw::haptics rtw::control rtw::core mujoco::mujoco
         nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE fmt::fmt rtw_warnings)
