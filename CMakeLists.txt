cmake_minimum_required(VERSION 3.22)
project(rtwin VERSION 0.1.0 LANGUAGES CXX)

# Digital twin of the UC Berkeley/UCSF RTW slave robot. See README.md.

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
# Inside pip (pyproject.toml): ccache when present, so that a rebuild of the
# wheel recompiles only what changed.
if(SKBUILD AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(RTW_CCACHE ccache)
  if(RTW_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER "${RTW_CCACHE}")
  endif()
endif()

option(RTW_BUILD_TESTS "Build the GoogleTest suite" ON)
option(RTW_BUILD_BENCHMARKS "Build the Google Benchmark programs (build/bench/)" ON)
option(RTW_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (scripts/test.sh --sanitize)" OFF)
option(RTW_FUZZ "Build the libFuzzer targets of tests/fuzz/ (clang; implies RTW_SANITIZE)" OFF)

if(RTW_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RTW_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  set(RTW_SANITIZE ON)
  # Coverage instrumentation for everything the fuzz targets reach.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(RTW_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Eigen turns its "malloc is already aligned" detection off under ASan;
  # Debian's static Ceres was built with it on. Both sides must agree, or
  # memory Ceres allocates is freed with the wrong function.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
option(RTW_WERROR "Treat warnings in rtwin's own code as errors (on in CI)" OFF)
option(RTW_BUILD_PYTHON "Build the Python package rtwin (nanobind; build/python/)" ON)

# Binaries run from the build tree and the install tree without LD_LIBRARY_PATH.
set(CMAKE_BUILD_RPATH_USE_ORIGIN ON)
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(MuJoCo REQUIRED)
find_package(urdfdom REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)

# Warnings for our own code only (third-party headers come in as SYSTEM).
add_library(rtw_warnings INTERFACE)
target_compile_options(rtw_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${RTW_WERROR}>:-Werror>)
# No source path in the binaries (__FILE__ in assertions and messages).
add_compile_options("-ffile-prefix-map=${PROJECT_SOURCE_DIR}/=")
include(GNUInstallDirs)
include(rtw_pch)

# Unity builds of the libraries, the CLI and the Python module: each library's
# sources compiled a few at a time as one translation unit, so the Eigen, Ceres,
# json and fmt code they all instantiate is compiled once per batch rather than
# once per file (docs/benchmarks.md, "Build from scratch"). The tests are unity
# builds too, one executable per folder (tests/CMakeLists.txt); the benchmarks,
# one file each, share a precompiled header instead. -DRTW_UNITY=OFF compiles
# each file on its own (include hygiene, and what a file-by-file tool such as
# clang-tidy sees).
option(RTW_UNITY "Unity builds of rtwin's libraries (faster build from scratch)" ON)
set(CMAKE_UNITY_BUILD ${RTW_UNITY})

# rtwin's headers under the rtwin/ prefix in the build tree: build/include/rtwin/
# links to the code folders (src/base/CMakeLists.txt), for every target here,
# whether or not it links rtw::base; the same prefix as installed. A header
# read through the links is named rtwin/<folder>/... in the binaries.
include_directories("${PROJECT_BINARY_DIR}/include")
add_compile_options("-ffile-prefix-map=${PROJECT_BINARY_DIR}/include/=")

add_subdirectory(src)
add_subdirectory(twin)
add_subdirectory(replay)
add_subdirectory(calibration)
add_subdirectory(media)
add_subdirectory(control)
add_subdirectory(teleop)
add_subdirectory(haptics)
# The twin-bound experiments on teleop and haptics (rtw::experiments).
add_subdirectory(experiments)

# The command layer (rtw_cli) and the thin build/rtwin executable.
add_subdirectory(cli)
if(RTW_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# install and export: find_package(rtwin) gives rtw::core, rtw::twin, ...
# (inside pip the wheel's rules instead: python/CMakeLists.txt, cmake/rtw_wheel.cmake)
if(NOT SKBUILD)
  include(rtw_install)
endif()

# Targets made from here on choose for themselves (tests/CMakeLists.txt).
set(CMAKE_UNITY_BUILD OFF)

# Release builds: the code the speed goals measure (rtw_core's IK, rtw_replay's
# loop) at the build type's -O3, the rest at -O2, which compiles about 13 %
# faster (docs/benchmarks.md, "Build from scratch"). Empty: every library at the build
# type's flags.
set(RTW_LIBRARY_OPTIMIZE "-O2" CACHE STRING
    "Optimisation flag of the libraries other than rtw_core and rtw_replay in Release builds")
if(CMAKE_BUILD_TYPE STREQUAL "Release" AND RTW_LIBRARY_OPTIMIZE)
  foreach(_target rtw_base rtw_twin rtw_calibration rtw_media rtw_control rtw_teleop rtw_haptics
                  rtw_experiments rtw_cli
                  rtwin)
    target_compile_options(${_target} PRIVATE ${RTW_LIBRARY_OPTIMIZE})
  endforeach()
  if(TARGET _rtwin)
    target_compile_options(_rtwin PRIVATE ${RTW_LIBRARY_OPTIMIZE})
  endif()
endif()

if(RTW_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(RTW_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(RTW_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
