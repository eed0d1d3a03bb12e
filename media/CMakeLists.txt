# rtw::media: headless OSMesa rendering of the twin, overlays, H.264/PNG
# output through ffmpeg, workspace visualisation, the render of `rtwin render`
# (it reads the joints files of rtw::replay).
find_library(RTW_OSMESA_LIBRARY OSMesa REQUIRED)
find_package(Threads REQUIRED)
add_library(rtw_media
  frame_queue.cc
  render.cc
  renderer.cc
  video.cc
  workspace.cc)
add_library(rtw::media ALIAS rtw_media)
target_include_directories(rtw_media PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
target_link_libraries(rtw_media PUBLIC rtw::core rtw::twin mujoco::mujoco
                      PRIVATE rtw::replay ${RTW_OSMESA_LIBRARY} Threads::Threads fmt::fmt rtw_warnings)
