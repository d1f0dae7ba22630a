# A robot application's CMake project using the installed stamo package
# (docs/install.md); built by tests/install/install_test.sh.
cmake_minimum_required(VERSION 3.22)
project(stamo_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(stamo 0.1 REQUIRED CONFIG)
add_executable(plan_bundle plan_bundle.cc)
target_link_libraries(plan_bundle PRIVATE stamo::planner)
