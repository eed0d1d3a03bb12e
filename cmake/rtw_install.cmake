# Install and export rules: `cmake --install build --prefix P` gives
#   P/bin/rtwin                         the command-line tool
#   P/lib/librtw_*.a, P/lib/libmujoco.so.*  the libraries (MuJoCo from the wheel)
#   P/include/rtwin/<folder>/*.h        public headers (#include <rtwin/twin/model.h>)
#   P/include/mujoco/*.h                MuJoCo's C headers, matching the library
#   P/lib/cmake/rtwin/                  rtwinConfig.cmake: find_package(rtwin)
#   P/share/rtwin/{mjcf,scripts,data}   the bundled resources rtwin finds next to itself
# Installed binaries carry an rpath relative to themselves and no source path.
# The package moves: the exported targets name no file of the build machine
# (system libraries are found again when a consumer configures, below), and
# every path in them is relative to the prefix.
include(CMakePackageConfigHelpers)

set(RTW_EXPORTED_LIBRARIES rtw_base rtw_core rtw_twin rtw_replay rtw_calibration rtw_media rtw_control
    rtw_teleop rtw_haptics rtw_experiments)
foreach(lib ${RTW_EXPORTED_LIBRARIES})
  string(REPLACE "rtw_" "" short "${lib}")
  set_target_properties(${lib} PROPERTIES EXPORT_NAME ${short})
endforeach()
set_target_properties(rtwin PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}"
                      INSTALL_RPATH_USE_LINK_PATH OFF)

# Consumers include rtwin's headers under the rtwin/ prefix:
# #include <rtwin/src/kinematics.h>, with P/include on their path (rtw::base
# adds it). P/include/rtwin, the folder above the code folders, is on their
# path too only while an installed header still includes another without the
# prefix ("src/se3.h"; scripts/dev/prefix_includes.py rewrites them).
set(RTW_HEADER_FOLDERS src twin replay calibration media control teleop haptics experiments)
string(JOIN "|" _rtw_folder_alternatives ${RTW_HEADER_FOLDERS})
set(RTW_UNPREFIXED_HEADERS OFF)
foreach(folder ${RTW_HEADER_FOLDERS})
  file(GLOB_RECURSE _rtw_headers "${PROJECT_SOURCE_DIR}/${folder}/*.h")
  foreach(header ${_rtw_headers})
    file(STRINGS "${header}" _rtw_old REGEX "^#include \"(${_rtw_folder_alternatives})/")
    if(_rtw_old)
      set(RTW_UNPREFIXED_HEADERS ON)
      break()
    endif()
  endforeach()
  if(RTW_UNPREFIXED_HEADERS)
    break()
  endif()
endforeach()

# Absolute paths in the libraries' link interfaces (what find_library gave:
# libtinyxml, libOSMesa, LAPACK and BLAS) become, in the installed package,
# imported targets rtw::system_<name> that rtwinConfig.cmake makes with
# find_library on the consumer's machine; the build tree keeps the paths.
set(RTW_SYSTEM_LIBRARIES)
foreach(lib ${RTW_EXPORTED_LIBRARIES})
  get_target_property(_rtw_dirs ${lib} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _rtw_dirs)
    set(_rtw_dirs)
  endif()
  if(NOT RTW_UNPREFIXED_HEADERS)
    list(FILTER _rtw_dirs EXCLUDE REGEX "^\\$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>$")
  endif()
  list(APPEND _rtw_dirs "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
  list(REMOVE_DUPLICATES _rtw_dirs)
  set_target_properties(${lib} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_rtw_dirs}")
  get_target_property(_rtw_links ${lib} INTERFACE_LINK_LIBRARIES)
  if(NOT _rtw_links)
    continue()
  endif()
  set(_rtw_new_links)
  foreach(item IN LISTS _rtw_links)
    if(item MATCHES "^(\\$<LINK_ONLY:)?(/[^>]+)>?$")
      set(_rtw_path "${CMAKE_MATCH_2}")
      set(_rtw_link_only "${CMAKE_MATCH_1}")
      get_filename_component(_rtw_name "${_rtw_path}" NAME_WE)
      string(REGEX REPLACE "^lib" "" _rtw_name "${_rtw_name}")
      list(APPEND RTW_SYSTEM_LIBRARIES "${_rtw_name}")
      if(_rtw_link_only)
        list(APPEND _rtw_new_links "$<LINK_ONLY:$<BUILD_INTERFACE:${_rtw_path}>>"
             "$<LINK_ONLY:$<INSTALL_INTERFACE:rtw::system_${_rtw_name}>>")
      else()
        list(APPEND _rtw_new_links "$<BUILD_INTERFACE:${_rtw_path}>"
             "$<INSTALL_INTERFACE:rtw::system_${_rtw_name}>")
      endif()
    else()
      list(APPEND _rtw_new_links "${item}")
    endif()
  endforeach()
  set_target_properties(${lib} PROPERTIES INTERFACE_LINK_LIBRARIES "${_rtw_new_links}")
endforeach()
list(REMOVE_DUPLICATES RTW_SYSTEM_LIBRARIES)

# rtw_warnings only carries compile flags; static libraries name it at link time.
install(TARGETS ${RTW_EXPORTED_LIBRARIES} rtw_warnings EXPORT rtwinTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS rtwin RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(folder ${RTW_HEADER_FOLDERS})
  install(DIRECTORY "${PROJECT_SOURCE_DIR}/${folder}/"
          DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/rtwin/${folder}"
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(FILES "${MuJoCo_LIBRARY}" DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY "${MuJoCo_INCLUDE_DIR}/mujoco" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY "${PROJECT_SOURCE_DIR}/mjcf/rtw" DESTINATION "${CMAKE_INSTALL_DATADIR}/rtwin/mjcf")
install(DIRECTORY "${PROJECT_SOURCE_DIR}/data" DESTINATION "${CMAKE_INSTALL_DATADIR}/rtwin")
file(GLOB RTW_PLOT_SCRIPTS "${PROJECT_SOURCE_DIR}/scripts/plot_*.py")
install(FILES ${RTW_PLOT_SCRIPTS} DESTINATION "${CMAKE_INSTALL_DATADIR}/rtwin/scripts")
install(FILES "${PROJECT_SOURCE_DIR}/LICENSE" DESTINATION "${CMAKE_INSTALL_DATADIR}/doc/rtwin")

install(EXPORT rtwinTargets NAMESPACE rtw:: DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/rtwin")
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/rtwinConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/rtwinConfig.cmake"
  INSTALL_DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/rtwin")
write_basic_package_version_file("${PROJECT_BINARY_DIR}/rtwinConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/rtwinConfig.cmake"
              "${PROJECT_BINARY_DIR}/rtwinConfigVersion.cmake"
              "${PROJECT_SOURCE_DIR}/cmake/FindMuJoCo.cmake"
        DESTINATION "${CMAKE_INSTALL_LIBDIR}/cmake/rtwin")
