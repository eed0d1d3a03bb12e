# Install rules of the Python wheel (pyproject.toml, scikit-build-core): in
# place of cmake/rtw_install.cmake when the build runs inside pip. The wheel's
# package folder rtwin/ (site-packages/rtwin/ once installed) gets
#   _rtwin*.so, _rtwin.pyi          the extension and its stubs (the pure-Python
#                                   modules and py.typed come from python/rtwin/)
#   bin/rtwin                       the executable; the console script `rtwin`
#                                   (rtwin/_cli.py) runs it
#   share/rtwin/{mjcf/rtw,data,scripts}  the resources both find next to
#                                   themselves (rtwin.MJCF_DIR, cli/common.h)
# Neither binary names the build machine: libmujoco comes from the `mujoco`
# wheel the package depends on (site-packages/mujoco/), found through an rpath
# relative to each binary; the other libraries are the system's.
if(NOT TARGET _rtwin)
  message(FATAL_ERROR "the wheel needs the Python module: configure with -DRTW_BUILD_PYTHON=ON")
endif()

set_target_properties(_rtwin PROPERTIES INSTALL_RPATH "$ORIGIN/../mujoco"
                      INSTALL_RPATH_USE_LINK_PATH OFF)
set_target_properties(rtwin PROPERTIES INSTALL_RPATH "$ORIGIN/../../mujoco"
                      INSTALL_RPATH_USE_LINK_PATH OFF)

install(TARGETS _rtwin LIBRARY DESTINATION rtwin)
install(FILES "${RTW_PYTHON_PACKAGE_DIR}/_rtwin.pyi" DESTINATION rtwin)
install(TARGETS rtwin RUNTIME DESTINATION rtwin/bin)
install(DIRECTORY "${PROJECT_SOURCE_DIR}/mjcf/rtw" DESTINATION rtwin/share/rtwin/mjcf)
install(DIRECTORY "${PROJECT_SOURCE_DIR}/data" DESTINATION rtwin/share/rtwin)
file(GLOB RTW_PLOT_SCRIPTS "${PROJECT_SOURCE_DIR}/scripts/plot_*.py")
install(FILES ${RTW_PLOT_SCRIPTS} DESTINATION rtwin/share/rtwin/scripts)
