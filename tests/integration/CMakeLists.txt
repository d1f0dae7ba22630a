# Integration tests: processes, the `stamo` CLI, DDS. Each part adds its own block.

# Service part: server and client processes talking over DDS.
# (Block reconstructed from the generated build files after an accidental overwrite;
#  the service owner should check labels/timeout; the guard keeps a checkout without these
#  sources configuring.)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/service_process_test.cc)
add_executable(service_test_server service_test_server.cc)
target_link_libraries(service_test_server PRIVATE stamo_service spdlog::spdlog)
stamo_warnings(service_test_server)
add_executable(service_test_client service_test_client.cc)
target_link_libraries(service_test_client PRIVATE stamo_service)
stamo_warnings(service_test_client)
find_package(ZLIB REQUIRED)  # the PNG bomb of service_process_test
stamo_test(service_process_test SOURCES service_process_test.cc SERIAL
  LIBS stamo_service ZLIB::ZLIB opencv_imgcodecs LABELS integration service TIMEOUT 120)
target_include_directories(service_process_test PRIVATE ${PROJECT_SOURCE_DIR}/src/service)
target_compile_definitions(service_process_test PRIVATE
  STAMO_TEST_CLIENT="$<TARGET_FILE:service_test_client>"
  STAMO_TEST_SERVER="$<TARGET_FILE:service_test_server>")
add_dependencies(service_process_test service_test_client service_test_server)

# Replicas in one domain: each request planned once, by a replica serving its model; failover.
stamo_test(service_replica_test SOURCES service_replica_test.cc SERIAL
  LIBS stamo_service nlohmann_json::nlohmann_json LABELS integration service TIMEOUT 180)
target_compile_definitions(service_replica_test PRIVATE
  STAMO_TEST_CLIENT="$<TARGET_FILE:service_test_client>"
  STAMO_TEST_SERVER="$<TARGET_FILE:service_test_server>")
add_dependencies(service_replica_test service_test_client service_test_server)

# The same server with the bundle backends of `stamo serve --models DIR`.
add_executable(service_bundle_server service_test_server.cc)
target_compile_definitions(service_bundle_server PRIVATE STAMO_WITH_BUNDLES)
target_link_libraries(service_bundle_server PRIVATE stamo_service stamo_service_bundles spdlog::spdlog)
stamo_warnings(service_bundle_server)
stamo_test(service_bundle_test SOURCES service_bundle_test.cc SERIAL
  LIBS stamo_service stamo_service_bundles stamo_planner opencv_imgcodecs LABELS integration service TIMEOUT 300)
target_compile_definitions(service_bundle_test PRIVATE
  STAMO_TEST_SERVER="$<TARGET_FILE:service_bundle_server>")
add_dependencies(service_bundle_test service_bundle_server)

# `stamo serve` / `stamo request` / `stamo status` as a user runs them.
stamo_test(service_cli_test SOURCES service_cli_test.cc SERIAL
  LIBS stamo_service nlohmann_json::nlohmann_json opencv_imgcodecs LABELS integration service cli TIMEOUT 300)
target_compile_definitions(service_cli_test PRIVATE STAMO_CLI="$<TARGET_FILE:stamo>")
add_dependencies(service_cli_test stamo)
endif()

# Security part: DDS Security across processes (credentials from scripts/make-security.sh).
if(TARGET service_test_server)
add_executable(service_security_probe service_security_probe.cc)
target_link_libraries(service_security_probe PRIVATE stamo_service)
stamo_warnings(service_security_probe)
stamo_test(service_security_test SOURCES service_security_test.cc SERIAL
  LIBS stamo_service LABELS integration security TIMEOUT 180)
target_compile_definitions(service_security_test PRIVATE
  STAMO_TEST_CLIENT="$<TARGET_FILE:service_test_client>"
  STAMO_TEST_SERVER="$<TARGET_FILE:service_test_server>"
  STAMO_TEST_PROBE="$<TARGET_FILE:service_security_probe>")
add_dependencies(service_security_test service_test_client service_test_server service_security_probe)
stamo_test(service_security_cli_test SOURCES service_security_cli_test.cc SERIAL
  LIBS stamo_service nlohmann_json::nlohmann_json opencv_imgcodecs LABELS integration security cli TIMEOUT 180)
target_compile_definitions(service_security_cli_test PRIVATE STAMO_CLI="$<TARGET_FILE:stamo>")
add_dependencies(service_security_cli_test stamo)
endif()

# Data part: `stamo collect` and `stamo dataset` end to end through the built binary.
stamo_test(cli_data_test SOURCES cli_data_test.cc
  LIBS stamo_data nlohmann_json::nlohmann_json opencv_imgcodecs
  LABELS integration cli data TIMEOUT 300)
target_compile_definitions(cli_data_test PRIVATE STAMO_BIN="$<TARGET_FILE:stamo>")
add_dependencies(cli_data_test stamo)

# Planner part: planning and closed loop on the shipped bundles (skipped until they exist).
stamo_test(plan_bundle_test SOURCES plan_bundle_test.cc
  LIBS stamo_eval stamo_sim opencv_imgcodecs LABELS integration planner bundle TIMEOUT 600)

# Model part: `stamo encode/bundle info/plan/interpolate/eval` on the shipped models/reach bundle.
stamo_test(cli_model_test SOURCES cli_model_test.cc
  LIBS stamo_data nlohmann_json::nlohmann_json opencv_imgcodecs
  LABELS integration cli bundle TIMEOUT 600)
target_compile_definitions(cli_model_test PRIVATE STAMO_BIN="$<TARGET_FILE:stamo>")
add_dependencies(cli_model_test stamo)

# Files part: all-or-nothing bundle changes (fault injection), --force, manifest confinement.
stamo_test(cli_bundle_test SOURCES cli_bundle_test.cc
  LIBS stamo_planner nlohmann_json::nlohmann_json
  LABELS integration cli bundle TIMEOUT 900)
target_compile_definitions(cli_bundle_test PRIVATE STAMO_BIN="$<TARGET_FILE:stamo>")
add_dependencies(cli_bundle_test stamo)

# Any DDS vendor: a Fast DDS client generated by fastddsgen (examples/fastdds) gets the same plan
# from `stamo serve` as the Cyclone client. Skipped (exit 77), naming what is missing, when the
# client could not be built; scripts/install-deps.sh installs fastddsgen and libfastrtps-dev.
if(TARGET fastdds_plan_client)
  set(_fastdds_client $<TARGET_FILE:fastdds_plan_client>)
else()
  set(_fastdds_client "")
endif()
add_test(NAME FastDds.GeneratedClientGetsTheSamePlanAsTheCycloneClient
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fastdds_interop_test.sh $<TARGET_FILE:stamo> "${_fastdds_client}"
                 ${PROJECT_SOURCE_DIR}/examples/fastdds/profile.xml ${PROJECT_SOURCE_DIR}/models
                 ${PROJECT_SOURCE_DIR}/examples/data ${PROJECT_BINARY_DIR}/test-scratch/fastdds_interop
                 "${STAMO_FASTDDS_MISSING}")
set_tests_properties(FastDds.GeneratedClientGetsTheSamePlanAsTheCycloneClient PROPERTIES
  LABELS "integration;service" TIMEOUT 180 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)

# Bring your own encoder: a PyTorch-traced encoder of a real StaMo export's shapes (224 x 224 ->
# 2 x 1024, dense 256 x 384) through init-bundle,
# build-manifold, train-head, probe, plan, a closed-loop eval, and served over DDS (domain 203).
add_test(NAME ByoEncoder.TracedEncoderGoesFromInitBundleToClosedLoopAndServe
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/byo_encoder_test.sh $<TARGET_FILE:stamo> ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR}/test-scratch/byo_encoder)
set_tests_properties(ByoEncoder.TracedEncoderGoesFromInitBundleToClosedLoopAndServe PROPERTIES
  LABELS "integration;service" TIMEOUT 600 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)

# The README's C++ quickstart as a program (examples/plan_images.cc): plans the shipped reach pair.
add_test(NAME Examples.PlanImagesPlansTheShippedReachPair COMMAND $<TARGET_FILE:plan_images>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(Examples.PlanImagesPlansTheShippedReachPair PROPERTIES
  LABELS "integration;examples" TIMEOUT 120 PASS_REGULAR_EXPRESSION "path, [0-9]+ waypoints, confidence [0-9.]+")
