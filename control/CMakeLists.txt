# rtw::control: rtwin's own LTI numerics (docs/teleop.md): transfer functions,
# state space, norms, Lyapunov, DARE, discretisation, Kalman, balanced
# truncation. Eigen + LAPACK only (no GPL code; python-control/slycot are a
# test-time oracle in .venv, never linked).
find_package(LAPACK REQUIRED)
add_library(rtw_control
  balanced_truncation.cc
  discrete.cc
  lyapunov.cc
  norms.cc
  state_space.cc
  transfer_function.cc)
add_library(rtw::control ALIAS rtw_control)
target_include_directories(rtw_control PUBLIC "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>"
                           "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/rtwin>")
target_link_libraries(rtw_control PUBLIC Eigen3::Eigen PRIVATE ${LAPACK_LIBRARIES} rtw_warnings)
# SolveDare's doubling iteration also built for AVX2 + FMA, chosen at run
# time (dare_avx2.cc; its own translation unit, never in a unity batch).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_sources(rtw_control PRIVATE dare_avx2.cc)
  set_source_files_properties(dare_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma"
                              SKIP_UNITY_BUILD_INCLUSION ON)
  target_compile_definitions(rtw_control PRIVATE RTW_CONTROL_AVX2)
endif()
