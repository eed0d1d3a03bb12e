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
