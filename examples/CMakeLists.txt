# rtwin's examples as a downstream project: built against an installed rtwin
# with find_package only (tests/install/install_test.sh builds and runs them
# from another prefix). examples/README.md says how to build them yourself.
cmake_minimum_required(VERSION 3.22)
project(rtwin_examples LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(rtwin 0.1 REQUIRED)

# Inverse and forward kinematics of the reference geometry (rtw::core).
add_executable(ik_example ik_example.cc)
target_link_libraries(ik_example PRIVATE rtw::core)

# The MuJoCo twin stepped by the stepping loop with a controller of its own (rtw::twin).
add_executable(twin_controller_example twin_controller_example.cc)
target_link_libraries(twin_controller_example PRIVATE rtw::twin rtw::core)
