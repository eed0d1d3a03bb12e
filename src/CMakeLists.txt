# rtw::core: SE(3) helpers, Paden-Kahan subproblems, slave geometry and the
# closed-form kinematics, CSV and file helpers, the training-box setup.
add_library(rtw_core
  csv.cc
  demand.cc
  demo_trajectory.cc
  geometry.cc
  geometry_io.cc
  gross_stage_workspace.cc
  json_file.cc
  kinematics.cc
  kinematics_jets_a.cc
  kinematics_jets_b.cc
  training_box.cc
  urdf_export.cc)
add_library(rtw::core ALIAS rtw_core)
target_include_directories(rtw_core PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
target_link_libraries(rtw_core
  PUBLIC Eigen3::Eigen Ceres::ceres nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt urdfdom::urdfdom_model rtw_warnings)
target_include_directories(rtw_core SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
find_library(RTW_TINYXML_LIBRARY tinyxml REQUIRED)  # urdfdom's exporter API
target_link_libraries(rtw_core PRIVATE ${RTW_TINYXML_LIBRARY})
