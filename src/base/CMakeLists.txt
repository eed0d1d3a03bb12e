# rtw::base: what every library of rtwin stands on, apart from the kinematics:
# errors with file, line and field; text and number parsing; input files with
# their size caps; one JSON reader with field paths; CSV; atomic output folders
# and files; one parallel loop; one CPU clock. Eigen for the JSON reader's vectors; no Ceres or MuJoCo.
# The version and the checkout's `git describe`, captured at configure time
# into one generated source (src/base/build_info.cc.in): nothing else is
# rebuilt when they change. Not a checkout (a source archive): empty.
set(RTW_GIT_DESCRIBE "")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${PROJECT_SOURCE_DIR}/.git")
  execute_process(COMMAND "${GIT_EXECUTABLE}" describe --always --dirty --tags
                  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}" OUTPUT_VARIABLE RTW_GIT_DESCRIBE
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE _rtw_git_rc)
  if(NOT _rtw_git_rc EQUAL 0)
    set(RTW_GIT_DESCRIBE "")
  endif()
endif()
configure_file(build_info.cc.in "${PROJECT_BINARY_DIR}/generated/build_info.cc" @ONLY)
# libcrypto for the SHA-256 of the inputs in every report's provenance.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
add_library(rtw_base
  csv.cc
  errors.cc
  input_file.cc
  json_file.cc
  output.cc
  provenance.cc
  "${PROJECT_BINARY_DIR}/generated/build_info.cc"
  stop_signal.cc
  text.cc
  udp.cc)
add_library(rtw::base ALIAS rtw_base)
target_include_directories(rtw_base PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
# Code outside rtwin includes its headers under the rtwin/ prefix
# (`#include "rtwin/src/kinematics.h"`), in the build tree (build/include/rtwin/
# holds a link to each code folder) and installed (include/rtwin/...), and so
# do rtwin's own sources (scripts/dev/prefix_includes.py). The top
# CMakeLists.txt puts build/include on every target's path; installed, every
# library gives include/.
file(MAKE_DIRECTORY "${PROJECT_BINARY_DIR}/include/rtwin")
foreach(_folder src twin replay calibration media control teleop haptics experiments)
  file(CREATE_LINK "${PROJECT_SOURCE_DIR}/${_folder}" "${PROJECT_BINARY_DIR}/include/rtwin/${_folder}"
       SYMBOLIC)
endforeach()
target_include_directories(rtw_base PUBLIC "$<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
find_package(Threads REQUIRED)
target_link_libraries(rtw_base PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
                      PRIVATE fmt::fmt OpenSSL::Crypto rtw_warnings)
