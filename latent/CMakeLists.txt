# Library stamo_latent_state: LatentState alone (torch-free: the service and its client use it).
add_library(stamo_latent_state STATIC latent_state.cc)
target_link_libraries(stamo_latent_state PUBLIC stamo_headers)
stamo_warnings(stamo_latent_state)

# Library stamo_latent: Encoder interface, encoders, model bundle.
add_library(stamo_latent STATIC
  encoder.cc
  bundle.cc
  bundle_update.cc
  bundle_init.cc
  torchscript_encoder.cc
  torchscript_sidecar.cc
  stamo_encoder.cc
  encoder_training.cc
  image_metrics.cc
  encoder_report.cc
)
target_link_libraries(stamo_latent PUBLIC stamo_latent_state stamo_common stamo_headers Threads::Threads
  PRIVATE stamo_torch spdlog::spdlog nlohmann_json::nlohmann_json)
if(TARGET stamo_data)
  target_link_libraries(stamo_latent PUBLIC stamo_data)
endif()
stamo_warnings(stamo_latent)
