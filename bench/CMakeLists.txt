find_package(benchmark REQUIRED)
find_package(orocos_kdl REQUIRED)
find_library(RTW_KDL_PARSER_LIBRARY kdl_parser REQUIRED)

# rtw_bench(<name> [libs...]): <name>.cc into build/bench/<name>, with KDL
# (the peer of the kinematics benchmarks) and RTW_SOURCE_DIR for the models.
function(rtw_bench name)
  add_executable(${name} ${name}.cc)
  # Ceres for every benchmark: its glog definitions are part of the one
  # precompiled header they share.
  target_link_libraries(${name} PRIVATE ${ARGN} rtw::core Ceres::ceres benchmark::benchmark
                        ${RTW_KDL_PARSER_LIBRARY} ${orocos_kdl_LIBRARIES} fmt::fmt
                        rtw_warnings)
  target_include_directories(${name} SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  target_compile_definitions(${name} PRIVATE RTW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")
  # One precompiled header for all benchmarks (the same definitions: each links
  # fmt and rtw::core).
  if(TARGET kinematics_bench AND NOT name STREQUAL "kinematics_bench")
    rtw_precompile_shared(${name} kinematics_bench)
  else()
    rtw_precompile(${name} <string> <vector> <benchmark/benchmark.h> <Eigen/Dense>
                   <fmt/format.h>)
  endif()
endfunction()

rtw_bench(kinematics_bench rtw::core)
rtw_bench(twin_bench rtw::twin)
rtw_bench(media_bench rtw::media rtw::twin)
rtw_bench(replay_bench rtw::replay rtw::core)
rtw_bench(calibration_bench rtw::calibration)
rtw_bench(control_bench rtw::control rtw::teleop nlohmann_json::nlohmann_json)
rtw_bench(haptics_bench rtw::haptics rtw::experiments)
rtw_bench(palpation_bench rtw::experiments)
