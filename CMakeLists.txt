cmake_minimum_required(VERSION 3.22)
project(stamo_planner VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(STAMO_WERROR "Treat warnings in project code as errors" OFF)
option(STAMO_BUILD_TESTS "Build tests" ON)
option(STAMO_BUILD_BENCHMARKS "Build benchmarks" ON)
option(STAMO_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; docs/proof.md)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

include(cmake/Sanitizers.cmake)
include(cmake/Dependencies.cmake)
include(cmake/StamoTarget.cmake)

add_subdirectory(common)
add_subdirectory(idl)
add_subdirectory(src/sim)
add_subdirectory(src/data)
add_subdirectory(latent)
add_subdirectory(planner)          # stamo_models -> stamo_path -> stamo_optimize -> stamo_planner
add_subdirectory(baselines/dinowm) # stamo_dinowm, beside stamo_planner
add_subdirectory(eval)             # stamo_eval, above both
add_subdirectory(src/service)
add_subdirectory(src/cli)
add_subdirectory(examples)
add_subdirectory(python)
if(STAMO_FUZZ)
  add_subdirectory(fuzz)
endif()

if(STAMO_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
  add_subdirectory(tests)
endif()

include(cmake/Install.cmake)  # install() rules and the CMake package (docs/install.md)
