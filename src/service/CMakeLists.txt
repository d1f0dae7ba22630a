# Library stamo_service: the DDS planning service (server, client, discovery)
# over the Cyclone DDS C API, and the PlanBackend interface with a
# deterministic test backend.
add_library(stamo_service STATIC
  dds.cc
  security.cc
  codec.cc
  image_header.cc
  request_limits.cc
  reply_router.cc
  plan_backend.cc
  test_backend.cc
  plan_server.cc
  plan_client.cc
  service_status.cc
)
target_include_directories(stamo_service PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stamo_service
  PUBLIC stamo_headers stamo_idl stamo_plan_types CycloneDDS::ddsc Threads::Threads
  PRIVATE stamo_common spdlog::spdlog)
stamo_warnings(stamo_service)

# The real backend (a model bundle planned with the Planner facade); a
# separate library so that stamo_service and its tests do not need the planner.
add_library(stamo_service_bundles STATIC bundle_backend.cc)
target_link_libraries(stamo_service_bundles
  PUBLIC stamo_service
  PRIVATE stamo_planner stamo_latent spdlog::spdlog)
stamo_warnings(stamo_service_bundles)
