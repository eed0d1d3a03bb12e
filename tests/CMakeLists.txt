find_package(GTest REQUIRED)
include(GoogleTest)

# What every test is compiled with. The same options and definitions for all
# of them, so they share one precompiled header (cmake/rtw_pch.cmake): Ceres
# and fmt bring the Ceres/glog and fmt definitions, and MuJoCo's headers are on
# every test's include path.
add_library(rtw_test_common INTERFACE)
target_link_libraries(rtw_test_common INTERFACE GTest::gtest GTest::gtest_main rtw::core
                      Ceres::ceres fmt::fmt nlohmann_json::nlohmann_json rtw_warnings)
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

# rtw_test_executable(<target> <source>... LIBS <lib>...): a test executable.
# The first one precompiles the tests' header; the others reuse it.
function(rtw_test_executable target)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "" "LIBS")
  add_executable(${target} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${target} PRIVATE rtw_test_common ${ARG_LIBS})
  get_property(owner GLOBAL PROPERTY RTW_TEST_PCH_OWNER)
  if(owner)
    rtw_precompile_shared(${target} ${owner})
  else()
    set_property(GLOBAL PROPERTY RTW_TEST_PCH_OWNER ${target})
    rtw_precompile(${target} <string> <vector> <filesystem> <gtest/gtest.h> <Eigen/Dense>
                   <mujoco/mujoco.h> <nlohmann/json.hpp> <fmt/format.h>)
  endif()
endfunction()

# rtw_tests(<folder> <name>... [MUJOCO_WARNINGS_FAIL] LIBS <lib>...): one executable, <folder>_tests,
# from tests/<folder>/<name>_test.cc..., every TEST registered with CTest
# (label <folder>; `ctest -R` selects by test name as before). A unity build
# with RTW_UNITY (a few files per translation unit, as the libraries): the
# files of a folder share the precompiled header's load and the GoogleTest and
# Eigen code they instantiate. Names at file scope must therefore be unique
# within a folder (RTW_UNITY=OFF finds a file that relies on another's).
function(rtw_tests folder)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "MUJOCO_WARNINGS_FAIL" "" "LIBS")
  set(sources)
  foreach(name IN LISTS ARG_UNPARSED_ARGUMENTS)
    list(APPEND sources ${folder}/${name}_test.cc)
  endforeach()
  # src/base: executable src_base_tests, label base.
  string(REPLACE "/" "_" target "${folder}_tests")
  get_filename_component(label "${folder}" NAME)
  rtw_test_executable(${target} ${sources} LIBS ${ARG_LIBS})
  if(ARG_MUJOCO_WARNINGS_FAIL)
    # Any MuJoCo warning fails the test that raised it (tests/mujoco_warnings.h).
    target_sources(${target} PRIVATE mujoco_warnings.cc)
    set_source_files_properties(mujoco_warnings.cc PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
    target_link_libraries(${target} PRIVATE rtw::twin)
  endif()
  set_target_properties(${target} PROPERTIES UNITY_BUILD ${RTW_UNITY})
  gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST TEST_LIST ${target}_TESTS
                       PROPERTIES LABELS "${label}")
  # Suites named *RealtimeTest hold sessions that must keep a wall-clock rate
  # (UDP loops at 1 kHz): they get the label `realtime` as well, which the
  # sanitizer job leaves out (an instrumented loop cannot keep the rate). The
  # test names are known only once discovered, so a script included after the
  # discovery's (in that order) sets the labels.
  set(relabel "${CMAKE_CURRENT_BINARY_DIR}/${target}_realtime_labels.cmake")
  file(WRITE "${relabel}"
       "foreach(t IN LISTS ${target}_TESTS)\n"
       "  if(t MATCHES \"RealtimeTest\\\\.\")\n"
       "    set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${label};realtime\")\n"
       "  endif()\n"
       "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${relabel}")
endfunction()

# rtw_long_test(<folder> <name> [libs...]): the executable
# <folder>_<name>_test registered as one CTest test labelled `long` (not in
# the default suite; ctest -L long).
function(rtw_long_test folder name)
  set(target ${folder}_${name}_test)
  rtw_test_executable(${target} ${folder}/${name}_test.cc LIBS ${ARGN})
  add_test(NAME ${folder}.${name} COMMAND ${target})
  set_tests_properties(${folder}.${name} PROPERTIES LABELS "long;${folder}" TIMEOUT 900)
endfunction()

# src/ (rtw::core). urdf_export checks the exported URDF with KDL's parser.
find_package(orocos_kdl REQUIRED)
find_library(RTW_KDL_PARSER_LIBRARY kdl_parser REQUIRED)
rtw_tests(src se3 subproblems geometry kinematics kinematics_batch gross_stage_workspace continuity demand
          training_box demo_trajectory urdf_export
          LIBS rtw::core fmt::fmt ${RTW_KDL_PARSER_LIBRARY} ${orocos_kdl_LIBRARIES}
               urdfdom::urdfdom_model)
target_include_directories(src_tests SYSTEM PRIVATE
                           ${orocos_kdl_INCLUDE_DIRS} ${urdfdom_INCLUDE_DIRS})

# src/base/ (rtw::base): CSV, JSON, output folders, text, the parallel loop.
rtw_tests(src/base csv json_file output provenance text parallel LIBS rtw::base fmt::fmt)

# cli/: every subcommand end to end through the built rtwin.
rtw_tests(cli rtwin twin_commands media_commands replay_commands calibration_commands
          teleop_commands teleop_video haptics_commands output_policy bounds help_ranges MUJOCO_WARNINGS_FAIL
          LIBS rtw::cli rtw::calibration rtw::media rtw::experiments rtw::twin mujoco::mujoco fmt::fmt
               nlohmann_json::nlohmann_json)
add_dependencies(cli_tests rtwin)

# palpation_test checks the gel against haptics' contact mechanics.
rtw_tests(twin arm_binding servo simulation stepping_loop model tissue palpation flex_grid
          MUJOCO_WARNINGS_FAIL LIBS rtw::twin rtw::haptics)
rtw_tests(media renderer video workspace render frame_queue MUJOCO_WARNINGS_FAIL LIBS rtw::media)

# rtw::replay (replay/): readers, placement, replay core, statistics, synthetic
# trials, reports and merge, port search.
rtw_tests(replay trial replay statistics placement synthetic_trial report ports setup run
          MUJOCO_WARNINGS_FAIL LIBS rtw::replay fmt::fmt)

# calibration/ (docs/calibration.md)
rtw_tests(calibration kinematic_calibration recording identifiability fit_status mjcf_writer tissue
          dynamics jobs MUJOCO_WARNINGS_FAIL LIBS rtw::calibration)
# Monte Carlo recovery over 100 seeds: label `long` (ctest -L long).
rtw_long_test(calibration kinematic_monte_carlo rtw::calibration)
rtw_long_test(experiments palpation_study rtw::experiments)

# rtw::control (control/): LTI numerics against analytic values and against
# python-control + slycot (scripts/control_oracle.py in .venv).
rtw_tests(control state_space transfer_function norms lyapunov balanced_truncation discrete
          LIBS rtw::control nlohmann_json::nlohmann_json)

# rtw::teleop (teleop/): two-port, measures, model files, design, Kalman.
rtw_tests(teleop two_port model kalman_compare design bilateral remote LIBS rtw::teleop)

# haptics/ (docs/haptics.md)
rtw_tests(haptics contact_mechanics paradigms lem fem lem_from_fem linear_model local_model multirate reduction
          LIBS rtw::haptics)

# rtw::experiments (experiments/): short palpation trials on the MuJoCo scene,
# the teleop run/compare studies, the flex pad, the pad in the teleoperation
# loop, the indentation.
rtw_tests(experiments palpation_observers palpation_trial palpation_run flex_tissue teleop_multirate indentation haptics_jobs teleop_serve
          MUJOCO_WARNINGS_FAIL LIBS rtw::experiments)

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
# The pip package (tests/install/package_test.sh): the wheel built by pip,
# installed into a fresh venv, the docs' Python walk-through, the examples and
# the installed rtwin run from outside the repository. A second build of the
# module and the executable (in <build>-pip, ccache-served when warm), so it
# is labelled `package` and `long`: not in the default suite; CI runs it
# (scripts/test.sh), `ctest -L package` by hand.
if(RTW_BUILD_PYTHON AND NOT RTW_SANITIZE)
  add_test(NAME install.package
           COMMAND bash "${PROJECT_SOURCE_DIR}/tests/install/package_test.sh"
                   "${PROJECT_SOURCE_DIR}" "${PROJECT_BINARY_DIR}" "${RTW_PYTHON_EXECUTABLE}"
                   "${CMAKE_CXX_COMPILER}" "$<IF:$<BOOL:${RTW_WERROR}>,ON,OFF>")
  set_tests_properties(install.package PROPERTIES LABELS "package;long" TIMEOUT 2400
                       RUN_SERIAL TRUE)
endif()

# The adversarial sweep (tests/adversarial/sweep.py, issue 28): hostile
# options, input files and --out targets for every rtwin command; each must
# end in exit 2 (3 for a fit) with a message naming the flag or file and
# leave no output. About 2 minutes on 2 cores in the Release build; in the
# sanitizer build (-O0, instrumented) it is labelled `long` as well, so the
# sanitizer job's default suite leaves it out (ctest -L adversarial runs it).
if(TARGET rtwin)
  add_test(NAME adversarial.sweep
           COMMAND "${PROJECT_SOURCE_DIR}/.venv/bin/python"
                   "${CMAKE_CURRENT_SOURCE_DIR}/adversarial/sweep.py" --rtwin "$<TARGET_FILE:rtwin>" -j 2)
  if(RTW_SANITIZE)
    set(_adversarial_labels "adversarial;long")
  else()
    set(_adversarial_labels adversarial)
  endif()
  set_tests_properties(adversarial.sweep PROPERTIES LABELS "${_adversarial_labels}" TIMEOUT 900
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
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
  foreach(_name kinematics replay twin batch batch_outputs batch_cache batch_cluster batch_teleop_compare teleop_haptics
                teleop_haptics_runs calibration media indentation teleop_serve api_errors teleop_study
                report_schemas)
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

# The docs that run (tests/docs/run_doc_blocks.py; rules and markers:
# docs/architecture.md, "Docs that run"): the shell and Python blocks of
# README.md and of each docs/*.md page, in order in a temporary folder, one
# test per page, docs.<page> (label `docs`). A page with blocks marked `long`
# also has docs.<page>.long (labels docs and long), which runs those too.
# docs.runner tests the runner on fixture pages.
if(RTW_BUILD_PYTHON AND TARGET rtwin)
  file(GLOB _rtw_doc_pages CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/docs/*.md")
  foreach(_page "${PROJECT_SOURCE_DIR}/README.md" ${_rtw_doc_pages})
    get_filename_component(_name "${_page}" NAME_WE)
    set(_cmd "${RTW_PYTHON_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/docs/run_doc_blocks.py"
             --source "${PROJECT_SOURCE_DIR}" --build "${PROJECT_BINARY_DIR}"
             --python "${RTW_PYTHON_EXECUTABLE}" "${_page}")
    add_test(NAME docs.${_name} COMMAND ${_cmd})
    set_tests_properties(docs.${_name} PROPERTIES LABELS docs TIMEOUT 1800)
    # Whether a page has long blocks is read here, by the runner's own parser
    # (a marker shown inside a block is no marker): editing a page reconfigures.
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_page}")
    execute_process(COMMAND "${RTW_PYTHON_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/docs/run_doc_blocks.py"
                            --list --source "${PROJECT_SOURCE_DIR}" "${_page}"
                    OUTPUT_VARIABLE _rtw_doc_blocks ERROR_QUIET)
    if(_rtw_doc_blocks MATCHES ": long \\(")
      add_test(NAME docs.${_name}.long COMMAND ${_cmd} --long)
      set_tests_properties(docs.${_name}.long PROPERTIES LABELS "docs;long" TIMEOUT 3600)
    endif()
  endforeach()
  add_test(NAME docs.runner
           COMMAND "${RTW_PYTHON_EXECUTABLE}" -m pytest -q -p no:cacheprovider
                   "${CMAKE_CURRENT_SOURCE_DIR}/docs/test_run_doc_blocks.py")
  set_tests_properties(docs.runner PROPERTIES LABELS docs TIMEOUT 300
    ENVIRONMENT "RTWIN_BINARY_DIR=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()

# The palpation gel's finite-element reference (data/palpation/gel_fe_reference.json,
# docs/palpation.md): its coarsest level recomputed for the 8 mm sample.
add_test(NAME gel.fe_reference_coarse
         COMMAND "${PROJECT_SOURCE_DIR}/.venv/bin/python"
                 "${PROJECT_SOURCE_DIR}/scripts/gel_fe_reference.py" --mjcf "${PROJECT_SOURCE_DIR}/mjcf/rtw"
                 --samples 8 --check "${PROJECT_SOURCE_DIR}/data/palpation/gel_fe_reference.json")
set_tests_properties(gel.fe_reference_coarse PROPERTIES LABELS mjcf TIMEOUT 300
                     ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
