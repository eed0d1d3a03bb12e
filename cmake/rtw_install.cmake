# Install and export rules: `cmake --install build --prefix P` gives
#   P/bin/rtwin                         the command-line tool
#   P/lib/librtw_*.a, P/lib/libmujoco.so.*  the libraries (MuJoCo from the wheel)
#   P/include/rtwin/<folder>/*.h        public headers (#include "twin/model.h")
#   P/include/mujoco/*.h                MuJoCo's C headers, matching the library
#   P/lib/cmake/rtwin/                  rtwinConfig.cmake: find_package(rtwin)
#   P/share/rtwin/{mjcf,scripts,data}   the bundled resources rtwin finds next to itself
# Installed binaries carry an rpath relative to themselves and no source path.
include(CMakePackageConfigHelpers)

set(RTW_EXPORTED_LIBRARIES rtw_base rtw_core rtw_twin rtw_replay rtw_calibration rtw_media rtw_control
    rtw_teleop rtw_haptics rtw_experiments)
foreach(lib ${RTW_EXPORTED_LIBRARIES})
  string(REPLACE "rtw_" "" short "${lib}")
  set_target_properties(${lib} PROPERTIES EXPORT_NAME ${short})
endforeach()
set_target_properties(rtwin PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}"
                      INSTALL_RPATH_USE_LINK_PATH OFF)

# rtw_warnings only carries compile flags; static libraries name it at link time.
install(TARGETS ${RTW_EXPORTED_LIBRARIES} rtw_warnings EXPORT rtwinTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS rtwin RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(folder src twin replay calibration media control teleop haptics experiments)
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
