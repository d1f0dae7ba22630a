# The `stamo` program. Each part adds its cmd_*.cc to STAMO_CLI_SOURCES.
set(STAMO_CLI_SOURCES
  main.cc
  cli_util.cc
  cmd_collect.cc
  cmd_dataset.cc
  cmd_bench.cc
  cmd_encode.cc
  cmd_bundle.cc
  cmd_train_encoder.cc
  cmd_reconstruct.cc
  cmd_encoder_report.cc
  cmd_train_head.cc
  cmd_probe.cc
  cmd_serve.cc
  cmd_request.cc
  cmd_status.cc
  cmd_train_predictor.cc
  cmd_compare.cc
  cmd_plan.cc
  plan_flags.cc
  plan_viz.cc
  cmd_eval.cc
  cmd_build_manifold.cc
  cmd_build_transitions.cc
  cmd_init_bundle.cc
  cmd_render.cc
  cmd_report.cc
)
add_executable(stamo ${STAMO_CLI_SOURCES})
target_include_directories(stamo PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(stamo PRIVATE
  stamo_headers stamo_idl
  CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
target_link_libraries(stamo PRIVATE stamo_sim stamo_data Threads::Threads)  # collect, dataset
target_link_libraries(stamo PRIVATE stamo_latent)  # encode, bundle
target_link_libraries(stamo PRIVATE stamo_eval stamo_dinowm)  # eval, compare, probe, train-head, train-predictor
target_link_libraries(stamo PRIVATE stamo_service stamo_service_bundles)  # serve, request, status
stamo_warnings(stamo)
