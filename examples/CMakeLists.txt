# Small programs a user copies from (see examples/README.md).

# On its own (cmake -S examples -B build-ex -DCMAKE_PREFIX_PATH=<stamo prefix>), this folder
# builds against an installed stamo package (docs/install.md) and stops here.
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  cmake_minimum_required(VERSION 3.22)
  project(stamo_examples LANGUAGES C CXX)
  set(CMAKE_CXX_STANDARD 20)
  find_package(stamo 0.1 REQUIRED CONFIG)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(STAMO_C REQUIRED IMPORTED_TARGET stamo-c)
  add_executable(dds_client dds_client.cc)
  target_link_libraries(dds_client PRIVATE stamo::client)
  add_executable(dds_client_c dds_client_c/plan_client.c)
  target_link_libraries(dds_client_c PRIVATE PkgConfig::STAMO_C)
  return()
endif()

# In-process planning with the Planner facade (the README's C++ quickstart); in this project only,
# with a test that runs it on the reach bundle (tests/integration).
add_executable(plan_images plan_images.cc)
target_link_libraries(plan_images PRIVATE stamo_planner)
stamo_warnings(plan_images)

# DDS planning service clients.
add_executable(dds_client dds_client.cc)
target_link_libraries(dds_client PRIVATE stamo_service)
target_link_options(dds_client PRIVATE LINKER:--as-needed)  # no libtorch at run time
stamo_warnings(dds_client)

add_executable(dds_client_c dds_client_c/plan_client.c)
target_link_libraries(dds_client_c PRIVATE stamo_idl CycloneDDS::ddsc)

# A Fast DDS 2.x client (examples/fastdds): its types are generated from idl/plan.idl by
# eProsima's fastddsgen at build time. Built when fastddsgen and Fast DDS are installed
# (Debian: fastddsgen, libfastrtps-dev); the interoperability test
# (tests/integration/fastdds_interop_test.sh) is skipped, naming what is missing, otherwise.
find_program(STAMO_FASTDDSGEN fastddsgen)
find_package(fastrtps 2 CONFIG QUIET)
find_package(fastcdr CONFIG QUIET)
if(STAMO_FASTDDSGEN AND fastrtps_FOUND AND fastcdr_FOUND)
  set(_fdgen ${CMAKE_CURRENT_BINARY_DIR}/fastdds_gen)
  set(_fdsrc ${_fdgen}/plan.cxx ${_fdgen}/planPubSubTypes.cxx)
  add_custom_command(
    OUTPUT ${_fdsrc} ${_fdgen}/plan.h ${_fdgen}/planPubSubTypes.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_fdgen}
    COMMAND ${STAMO_FASTDDSGEN} -replace -d ${_fdgen} ${PROJECT_SOURCE_DIR}/idl/plan.idl
    DEPENDS ${PROJECT_SOURCE_DIR}/idl/plan.idl
    COMMENT "fastddsgen idl/plan.idl"
    VERBATIM)
  add_executable(fastdds_plan_client fastdds/plan_client.cc ${_fdsrc})
  target_include_directories(fastdds_plan_client PRIVATE ${_fdgen})
  target_link_libraries(fastdds_plan_client PRIVATE fastrtps fastcdr)
else()
  set(STAMO_FASTDDS_MISSING "")
  if(NOT STAMO_FASTDDSGEN)
    string(APPEND STAMO_FASTDDS_MISSING "fastddsgen ")
  endif()
  if(NOT fastrtps_FOUND OR NOT fastcdr_FOUND)
    string(APPEND STAMO_FASTDDS_MISSING "Fast DDS (libfastrtps-dev) ")
  endif()
  set(STAMO_FASTDDS_MISSING "${STAMO_FASTDDS_MISSING}" PARENT_SCOPE)
  message(STATUS "Fast DDS client example not built: missing ${STAMO_FASTDDS_MISSING}")
endif()
