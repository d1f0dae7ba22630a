# Library stamo_models: what the planner learns and evaluates in latent space, and the plan values.
# Action heads (ridge, MLP), (latent, action) tuples, the forward model, latent dynamics (the ViT
# predictor both the Planner's "cem" search and the DINO-WM baseline use), dataset features, and
# plan.h's PlanOptions / PlanResult (every layer above reports a PlanResult).
add_library(stamo_models STATIC
  plan.cc
  ridge.cc
  tuples.cc
  action_head.cc
  mlp_head.cc
  forward_model.cc
  features.cc
  latent_dynamics.cc
)
target_link_libraries(stamo_models
  PUBLIC stamo_headers stamo_latent nlohmann_json::nlohmann_json
  PRIVATE stamo_torch spdlog::spdlog)
if(TARGET stamo_data)
  target_link_libraries(stamo_models PUBLIC stamo_data)
endif()
stamo_warnings(stamo_models)
