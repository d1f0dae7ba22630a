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

# DDS planning service clients.
add_executable(dds_client dds_client.cc)
target_link_libraries(dds_client PRIVATE stamo_service)
target_link_options(dds_client PRIVATE LINKER:--as-needed)  # no libtorch at run time
stamo_warnings(dds_client)

add_executable(dds_client_c dds_client_c/plan_client.c)
target_link_libraries(dds_client_c PRIVATE stamo_idl CycloneDDS::ddsc)
