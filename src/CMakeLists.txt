# rtw::core: SE(3) helpers, Paden-Kahan subproblems, slave geometry and the
# closed-form kinematics, the training-box setup; on rtw::base (src/base/).
add_subdirectory(base)
add_library(rtw_core
  demand.cc
  demo_trajectory.cc
  geometry.cc
  geometry_io.cc
  gross_stage_workspace.cc
  kinematics.cc
  kinematics_batch.cc
  kinematics_jets_a.cc
  kinematics_jets_b.cc
  training_box.cc
  urdf_export.cc)
add_library(rtw::core ALIAS rtw_core)
# The Jet instantiations of the kinematics are split in two files so that they
# compile in parallel (18 s each); a unity batch would join them again.
set_source_files_properties(kinematics_jets_a.cc kinematics_jets_b.cc PROPERTIES
                            SKIP_UNITY_BUILD_INCLUSION ON)
# The batched IK's AVX2 kernel: the only file built with -mavx2 (the CPU is
# checked at run time; see src/kinematics_batch_kernel.h).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  target_sources(rtw_core PRIVATE kinematics_batch_avx2.cc)
  set_source_files_properties(kinematics_batch_avx2.cc PROPERTIES
                              COMPILE_OPTIONS "-mavx2" SKIP_UNITY_BUILD_INCLUSION ON)
  target_compile_definitions(rtw_core PRIVATE RTW_IK_AVX2_KERNEL=1)
endif()
# ReferenceGeometry()'s numbers, from the one source the MJCF generator reads.
include(rtw_reference_geometry)
rtw_reference_geometry("${PROJECT_SOURCE_DIR}/mjcf/rtw/reference_geometry.json"
                       "${PROJECT_BINARY_DIR}/generated/rtw_reference_geometry.inc")
target_include_directories(rtw_core PRIVATE "${PROJECT_BINARY_DIR}/generated")
target_include_directories(rtw_core PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
# Ceres is private: the public headers are templates on the scalar with no
# Ceres type in them; the Jet instantiations (kinematics_jets_*.cc) and the
# code that differentiates them (calibration/, which links Ceres itself)
# include src/kinematics_impl.h.
target_link_libraries(rtw_core
  PUBLIC rtw::base Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE Ceres::ceres fmt::fmt urdfdom::urdfdom_model rtw_warnings)
target_include_directories(rtw_core SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
find_library(RTW_TINYXML_LIBRARY tinyxml REQUIRED)  # urdfdom's exporter API
target_link_libraries(rtw_core PRIVATE ${RTW_TINYXML_LIBRARY})
