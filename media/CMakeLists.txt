# rtw::media: headless OSMesa rendering of the twin, overlays, H.264/PNG
# output through ffmpeg, workspace visualisation.
find_library(RTW_OSMESA_LIBRARY OSMesa REQUIRED)
add_library(rtw_media
  media_commands.cc
  renderer.cc
  video.cc
  workspace.cc)
add_library(rtw::media ALIAS rtw_media)
target_include_directories(rtw_media PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(rtw_media PUBLIC rtw::core rtw::twin mujoco::mujoco CLI11::CLI11
                      PRIVATE ${RTW_OSMESA_LIBRARY} fmt::fmt rtw_warnings)
