# The installed package (docs/install.md): `cmake --install build --prefix P` puts the
# headers, the libraries below, the `stamo` program, idl/plan.idl, a CMake package
# config (find_package(stamo CONFIG) -> stamo::client, stamo::planner) and a
# pkg-config file for the C client (stamo-c.pc). Included last by the top-level
# CMakeLists.txt, after every target exists.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(STAMO_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/stamo)

# stamo::client: the C++ DDS client (PlanClient, the message values, the codec and the
# generated IDL types) without libtorch: a shared library over the few existing
# sources the client needs, linked against neither stamo_latent nor stamo_planner.
add_library(stamo_client SHARED
  ${PROJECT_SOURCE_DIR}/src/service/dds.cc
  ${PROJECT_SOURCE_DIR}/src/service/codec.cc
  ${PROJECT_SOURCE_DIR}/src/service/plan_client.cc
  ${PROJECT_SOURCE_DIR}/src/service/request_limits.cc
  ${PROJECT_SOURCE_DIR}/src/service/image_header.cc
  ${PROJECT_SOURCE_DIR}/src/service/security.cc
  ${PROJECT_SOURCE_DIR}/latent/latent_state.cc
  ${PROJECT_SOURCE_DIR}/planner/models/plan.cc
  ${PROJECT_SOURCE_DIR}/common/hash.cc
)
target_include_directories(stamo_client
  PRIVATE ${PROJECT_SOURCE_DIR}/src/service
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(stamo_client
  PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json CycloneDDS::ddsc Threads::Threads
  PRIVATE stamo_idl)
target_link_options(stamo_client PRIVATE LINKER:--as-needed LINKER:--no-undefined)
set_target_properties(stamo_client PROPERTIES EXPORT_NAME client
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
stamo_warnings(stamo_client)

# stamo::planner: the in-process planner (Planner::load(bundle).plan(...)) as one shared
# library holding all of stamo_planner, the facade, and what it uses of the layers below it
# (stamo_optimize, stamo_path, stamo_models) and of the other static libraries; nothing of the
# DINO-WM baseline or of stamo_eval. libtorch, OMPL, MuJoCo and HDF5 stay private.
file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/stamo_planner_shared.cc
  CONTENT "// stamo::planner: its code is the whole stamo_planner archive.\n")
add_library(stamo_planner_shared SHARED ${PROJECT_BINARY_DIR}/stamo_planner_shared.cc)
target_link_libraries(stamo_planner_shared
  PRIVATE $<LINK_LIBRARY:WHOLE_ARCHIVE,stamo_planner>
  PUBLIC Eigen3::Eigen opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(stamo_planner_shared
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Both libraries are built with their (empty) install RPATH: they need no project directory
# at run time, and installing copies them unchanged.
set_target_properties(stamo_client stamo_planner_shared PROPERTIES BUILD_WITH_INSTALL_RPATH ON)
set_target_properties(stamo_planner_shared PROPERTIES EXPORT_NAME planner OUTPUT_NAME stamo_planner
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})

install(TARGETS stamo_client stamo_planner_shared EXPORT stamoTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT stamoTargets NAMESPACE stamo:: DESTINATION ${STAMO_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/stamoConfig.cmake.in
  ${PROJECT_BINARY_DIR}/stamoConfig.cmake INSTALL_DESTINATION ${STAMO_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/stamoConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/stamoConfig.cmake ${PROJECT_BINARY_DIR}/stamoConfigVersion.cmake
  DESTINATION ${STAMO_INSTALL_CMAKEDIR})

# Headers, the program, the IDL.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/stamo DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Copied as built (its RUNPATH names only system directories: every project library it
# uses is static), so that installing does not change how the in-tree `stamo` is linked.
install(PROGRAMS $<TARGET_FILE:stamo> DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/idl/plan.idl DESTINATION ${CMAKE_INSTALL_DATADIR}/stamo/idl)

# The C client (pkg-config stamo-c): the types idlc generates from plan.idl, as a
# static library, and their header; Cyclone DDS's own CycloneDDS.pc gives ddsc.
install(TARGETS stamo_idl ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES ${PROJECT_BINARY_DIR}/idl/plan.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/stamo/idl)
# Relocatable: the prefix is found from the .pc file's own place (pkg-config's pcfiledir).
file(RELATIVE_PATH STAMO_PC_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
string(REGEX REPLACE "/$" "" STAMO_PC_PREFIX "${STAMO_PC_PREFIX}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/stamo-c.pc.in ${PROJECT_BINARY_DIR}/stamo-c.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/stamo-c.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

if(STAMO_BUILD_TESTS)
  # Installs into a temporary prefix and builds examples/ and a consumer project against it.
  add_test(NAME Install.OutOfTreeConsumersBuildAgainstTheInstalledPackage
    COMMAND bash ${PROJECT_SOURCE_DIR}/tests/install/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(Install.OutOfTreeConsumersBuildAgainstTheInstalledPackage PROPERTIES
    LABELS integration TIMEOUT 600 RUN_SERIAL TRUE)
endif()
