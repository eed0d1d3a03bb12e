# rtw::replay: tracked-trial readers, placement, IK replay and statistics.
add_library(rtw_replay
  replay_commands.cc)
add_library(rtw::replay ALIAS rtw_replay)
target_include_directories(rtw_replay PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(rtw_replay PUBLIC rtw::core CLI11::CLI11 PRIVATE fmt::fmt rtw_warnings)
