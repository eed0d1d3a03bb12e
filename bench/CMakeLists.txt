find_package(benchmark REQUIRED)
find_package(orocos_kdl REQUIRED)
find_library(RTW_KDL_PARSER_LIBRARY kdl_parser REQUIRED)

# Benchmarks land in build/bench/.
add_executable(kinematics_bench kinematics_bench.cc)
target_link_libraries(kinematics_bench PRIVATE rtw::core benchmark::benchmark
                      ${RTW_KDL_PARSER_LIBRARY} ${orocos_kdl_LIBRARIES} fmt::fmt
                      rtw_warnings)
target_include_directories(kinematics_bench SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
set_target_properties(kinematics_bench PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")

add_executable(twin_bench twin_bench.cc)
target_link_libraries(twin_bench PRIVATE rtw::twin benchmark::benchmark rtw_warnings)
target_compile_definitions(twin_bench PRIVATE RTW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(twin_bench PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")

add_executable(media_bench media_bench.cc)
target_link_libraries(media_bench PRIVATE rtw::media benchmark::benchmark rtw_warnings)
target_compile_definitions(media_bench PRIVATE RTW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(media_bench PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")

add_executable(replay_bench replay_bench.cc)
target_link_libraries(replay_bench PRIVATE rtw::replay rtw::core benchmark::benchmark
                      ${RTW_KDL_PARSER_LIBRARY} ${orocos_kdl_LIBRARIES} fmt::fmt
                      rtw_warnings)
target_include_directories(replay_bench SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
set_target_properties(replay_bench PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")

add_executable(calibration_bench calibration_bench.cc)
target_link_libraries(calibration_bench PRIVATE rtw::calibration benchmark::benchmark rtw_warnings)
target_compile_definitions(calibration_bench PRIVATE RTW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(calibration_bench PROPERTIES
  RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")
