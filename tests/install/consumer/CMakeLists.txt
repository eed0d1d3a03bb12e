# A downstream project of rtwin: built by tests/install/install_test.sh
# against an installed rtwin, with find_package only.
cmake_minimum_required(VERSION 3.22)
project(rtwin_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(rtwin 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE rtw::twin rtw::core)
