# rtw::teleop: the 1-DOF two-port of thesis chapter 4 (docs/teleop.md):
# PERR/KFF/P+FF measures, design search, alpha-curve, Kalman sensor comparison,
# the master side of a trial. Pure numerics: no MuJoCo (the twin-bound trials
# are rtw::experiments).
add_library(rtw_teleop
  bilateral.cc
  design.cc
  kalman_compare.cc
  model.cc
  remote.cc
  teleoperator.cc
  two_port.cc)
add_library(rtw::teleop ALIAS rtw_teleop)
target_include_directories(rtw_teleop PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
find_package(Threads REQUIRED)
target_link_libraries(rtw_teleop PUBLIC rtw::control rtw::base nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE fmt::fmt rtw_warnings)
