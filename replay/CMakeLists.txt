# rtw::replay: tracked-trial readers, placement, IK replay and statistics,
# dynamic replay in the MuJoCo twin.
add_library(rtw_replay
  dynamic_replay.cc
  placement.cc
  ports.cc
  replay.cc
  replay_commands.cc
  report.cc
  run_support.cc
  statistics.cc
  synthetic_trial.cc
  trial.cc)
add_library(rtw::replay ALIAS rtw_replay)
target_include_directories(rtw_replay PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(rtw_replay PUBLIC rtw::core rtw::twin CLI11::CLI11 PRIVATE fmt::fmt rtw_warnings)
find_package(Threads REQUIRED)
target_link_libraries(rtw_replay PUBLIC Threads::Threads)
# Where scripts/plot_replay.py and the project's .venv are found by default.
target_compile_definitions(rtw_replay PRIVATE RTW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

