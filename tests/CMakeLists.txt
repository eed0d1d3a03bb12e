find_package(GTest REQUIRED)
include(GoogleTest)

# What every test is compiled with. The same options and definitions for all
# of them, so they share one precompiled header (cmake/rtw_pch.cmake): rtw::core
# and fmt bring the Ceres/glog and fmt definitions, and MuJoCo's headers are on
# every test's include path.
add_library(rtw_test_common INTERFACE)
target_link_libraries(rtw_test_common INTERFACE GTest::gtest GTest::gtest_main rtw::core
                      fmt::fmt nlohmann_json::nlohmann_json rtw_warnings)
target_include_directories(rtw_test_common SYSTEM INTERFACE
                           $<TARGET_PROPERTY:mujoco::mujoco,INTERFACE_INCLUDE_DIRECTORIES>)
target_include_directories(rtw_test_common INTERFACE "${PROJECT_SOURCE_DIR}")
target_compile_definitions(rtw_test_common INTERFACE
  RTW_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RTW_BINARY_DIR="${PROJECT_BINARY_DIR}")
# GCC 12 warns falsely about library code inlined into test bodies: std::string
# concatenation at -O3 with the precompiled header (GCC bug 105329, "forming
# offset [32, N] is out of the bounds [0, 32]"), an Eigen comma initializer at
# -O1 ("may be used uninitialized"); -Werror would fail the build on them. The
# libraries keep these warnings.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(rtw_test_common INTERFACE -Wno-array-bounds -Wno-stringop-overflow
                         -Wno-stringop-overread -Wno-maybe-uninitialized)
endif()
# The test files' own code (set-up and checks) at -O1 in Release builds: the
# code under test is in the libraries and keeps -O3. Without -ffast-math and
# with -ffp-contract off (ISO C++), the optimisation level does not change a
# floating-point result. docs/benchmarks.md, "Build", has the times.
set(RTW_TEST_OPTIMIZE "-O1" CACHE STRING
    "Optimisation flag of the test files in Release builds (empty: the build type's)")
if(CMAKE_BUILD_TYPE STREQUAL "Release" AND RTW_TEST_OPTIMIZE)
  target_compile_options(rtw_test_common INTERFACE ${RTW_TEST_OPTIMIZE})
endif()

# The executable <folder>_<name>_test from tests/<folder>/<name>_test.cc. The
# first one precompiles the tests' header; the others reuse it.
function(rtw_test_executable folder name)
  set(target ${folder}_${name}_test)
  add_executable(${target} ${folder}/${name}_test.cc)
  target_link_libraries(${target} PRIVATE rtw_test_common ${ARGN})
  get_property(owner GLOBAL PROPERTY RTW_TEST_PCH_OWNER)
  if(owner)
    rtw_precompile_shared(${target} ${owner})
  else()
    set_property(GLOBAL PROPERTY RTW_TEST_PCH_OWNER ${target})
    rtw_precompile(${target} <string> <vector> <filesystem> <gtest/gtest.h> <Eigen/Dense>
                   <mujoco/mujoco.h> <nlohmann/json.hpp> <fmt/format.h>)
  endif()
endfunction()

# rtw_test(<folder> <name> [libs...]): one executable per source file, every
# TEST registered with CTest (label <folder>).
function(rtw_test folder name)
  rtw_test_executable(${folder} ${name} ${ARGN})
  gtest_discover_tests(${folder}_${name}_test DISCOVERY_MODE PRE_TEST
                       PROPERTIES LABELS "${folder}")
endfunction()

# rtw_long_test(<folder> <name> [libs...]): the same executable registered as
# one CTest test labelled `long` (not in the default suite; ctest -L long).
function(rtw_long_test folder name)
  rtw_test_executable(${folder} ${name} ${ARGN})
  add_test(NAME ${folder}.${name} COMMAND ${folder}_${name}_test)
  set_tests_properties(${folder}.${name} PROPERTIES LABELS "long;${folder}" TIMEOUT 900)
endfunction()

rtw_test(src se3 rtw::core)
rtw_test(src subproblems rtw::core)
rtw_test(src geometry rtw::core)
rtw_test(src kinematics rtw::core)
rtw_test(src gross_stage_workspace rtw::core)
rtw_test(src continuity rtw::core)
rtw_test(src csv rtw::core)
rtw_test(src json_file rtw::core)
rtw_test(src output rtw::core fmt::fmt)
rtw_test(src text rtw::core)
rtw_test(src demand rtw::core)
rtw_test(src training_box rtw::core)
rtw_test(src demo_trajectory rtw::core)

find_package(orocos_kdl REQUIRED)
find_library(RTW_KDL_PARSER_LIBRARY kdl_parser REQUIRED)
rtw_test(src urdf_export rtw::core ${RTW_KDL_PARSER_LIBRARY} ${orocos_kdl_LIBRARIES}
         urdfdom::urdfdom_model)
target_include_directories(src_urdf_export_test SYSTEM PRIVATE
                           ${orocos_kdl_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})

# cli/: every subcommand end to end through the built rtwin.
rtw_test(cli rtwin rtw::core fmt::fmt)
rtw_test(cli twin_commands rtw::core fmt::fmt)
rtw_test(cli media_commands fmt::fmt)
rtw_test(cli replay_commands fmt::fmt nlohmann_json::nlohmann_json)
rtw_test(cli calibration_commands fmt::fmt nlohmann_json::nlohmann_json)
foreach(t rtwin twin_commands media_commands replay_commands calibration_commands)
  add_dependencies(cli_${t}_test rtwin)
endforeach()

rtw_test(twin arm_binding rtw::twin)
rtw_test(twin servo rtw::twin)
rtw_test(twin simulation rtw::twin)
rtw_test(twin stepping_loop rtw::twin)
rtw_test(twin model rtw::twin)
rtw_test(twin tissue rtw::twin)
rtw_test(twin indentation rtw::twin)
rtw_test(twin palpation rtw::twin)
rtw_test(media renderer rtw::media)
rtw_test(media video rtw::media)
rtw_test(media workspace rtw::media)

# rtw::replay (replay/): readers, placement, replay core, statistics, synthetic
# trials, reports and merge, port search.
rtw_test(replay trial rtw::replay fmt::fmt)
rtw_test(replay replay rtw::replay)
rtw_test(replay statistics rtw::replay)
rtw_test(replay placement rtw::replay fmt::fmt)
rtw_test(replay synthetic_trial rtw::replay)
rtw_test(replay report rtw::replay fmt::fmt)
rtw_test(replay ports rtw::replay)
rtw_test(replay setup rtw::replay fmt::fmt)

# calibration/ (docs/calibration.md)
rtw_test(calibration kinematic_calibration rtw::calibration)
# Monte Carlo recovery over 100 seeds: label `long` (ctest -L long).
rtw_long_test(calibration kinematic_monte_carlo rtw::calibration)
rtw_test(calibration recording rtw::calibration)
rtw_test(calibration identifiability rtw::calibration)
rtw_test(calibration mjcf_writer rtw::calibration)
rtw_test(calibration tissue rtw::calibration)
rtw_test(calibration dynamics rtw::calibration)
rtw_test(calibration commands rtw::calibration)

# rtw::control (control/): LTI numerics against analytic values and against
# python-control + slycot (scripts/control_oracle.py in .venv).
foreach(t state_space transfer_function norms lyapunov balanced_truncation discrete)
  rtw_test(control ${t} rtw::control nlohmann_json::nlohmann_json)
endforeach()

# rtw::teleop (teleop/): two-port, measures, model files, design, Kalman.
foreach(t two_port model kalman_compare design bilateral)
  rtw_test(teleop ${t} rtw::teleop)
endforeach()
# Short palpation trials on the MuJoCo scene (issue 11).
rtw_test(teleop palpation_trial rtw::teleop rtw::twin)
rtw_test(teleop palpation_run rtw::teleop rtw::twin)
rtw_test(cli teleop_commands fmt::fmt nlohmann_json::nlohmann_json)
rtw_test(cli teleop_video rtw::cli rtw::media rtw::teleop rtw::twin mujoco::mujoco)
add_dependencies(cli_teleop_commands_test rtwin)
# haptics/ (docs/haptics.md)
rtw_test(haptics paradigms rtw::haptics)
rtw_test(haptics lem rtw::haptics)
rtw_test(haptics fem rtw::haptics)
rtw_test(haptics lem_from_fem rtw::haptics)
rtw_test(haptics linear_model rtw::haptics)
rtw_test(haptics local_model rtw::haptics)
rtw_test(haptics multirate rtw::haptics)
rtw_test(haptics reduction rtw::haptics)
rtw_test(haptics flex_tissue rtw::haptics rtw::twin)
rtw_test(haptics teleop_multirate rtw::haptics rtw::teleop rtw::twin)
rtw_test(cli haptics_commands nlohmann_json::nlohmann_json)
add_dependencies(cli_haptics_commands_test rtwin)

# The installed package: find_package(rtwin) from a small consumer project,
# the installed rtwin on its bundled resources, no source paths in binaries.
# Not in the sanitizer build: its libraries need clang's sanitizer runtimes at
# link time, which the consumer (built with the default compiler, as a user's
# would be) does not have, and its line tables name the build folder. An
# instrumented build is for the tests, not for installing.
if(NOT RTW_SANITIZE)
  add_test(NAME install.consumer
           COMMAND bash "${PROJECT_SOURCE_DIR}/tests/install/install_test.sh"
                   "${PROJECT_SOURCE_DIR}" "${PROJECT_BINARY_DIR}")
  set_tests_properties(install.consumer PROPERTIES LABELS "install" TIMEOUT 600)
endif()

# The checked-in MJCF is the generator's output (mjcf/rtw/tools/generate.py
# --check regenerates every file into a temporary folder and diffs).
add_test(NAME mjcf.generated
         COMMAND "${PROJECT_SOURCE_DIR}/.venv/bin/python"
                 "${PROJECT_SOURCE_DIR}/mjcf/rtw/tools/generate.py" --check)
set_tests_properties(mjcf.generated PROPERTIES LABELS mjcf TIMEOUT 300
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")

# The Python package (python/, tests/python/): one CTest test per pytest file,
# run with the project's .venv against this build (label `python`).
if(RTW_BUILD_PYTHON)
  foreach(_name kinematics replay twin batch teleop_haptics teleop_haptics_runs calibration)
    add_test(NAME python.${_name}
             COMMAND "${RTW_PYTHON_EXECUTABLE}" -m pytest -q -p no:cacheprovider
                     "${CMAKE_CURRENT_SOURCE_DIR}/python/test_${_name}.py")
    set_tests_properties(python.${_name} PROPERTIES
      LABELS python
      TIMEOUT 900
      WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/python"
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;RTWIN_BINARY_DIR=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()
