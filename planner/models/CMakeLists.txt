# Library stamo_models: what the planner learns and evaluates in latent space, and the plan values.
# Action heads (ridge, MLP), (latent, action) tuples, the forward model, latent dynamics (the ViT
# predictor both the Planner's "cem" search and the DINO-WM baseline use), dataset features, and
# (with stamo_plan_types) plan.h's PlanOptions / PlanResult (every layer above reports a PlanResult).
# Library stamo_plan_types: the plan values' names and checks (plan.cc: PlanStatus / PathMode
# names, validate_plan_options), torch- and OMPL-free: the service and its client validate
# requests with it without linking the planner.
add_library(stamo_plan_types STATIC plan.cc plan_warnings.cc)
target_link_libraries(stamo_plan_types PUBLIC stamo_headers stamo_latent_state nlohmann_json::nlohmann_json)
stamo_warnings(stamo_plan_types)

add_library(stamo_models STATIC
  ridge.cc
  tuples.cc
  action_head.cc
  mlp_head.cc
  forward_model.cc
  features.cc
  head_training.cc
  predictor_training.cc
  latent_dynamics.cc
)
target_link_libraries(stamo_models
  PUBLIC stamo_headers stamo_plan_types stamo_latent nlohmann_json::nlohmann_json
  PRIVATE stamo_torch spdlog::spdlog)
if(TARGET stamo_data)
  target_link_libraries(stamo_models PUBLIC stamo_data)
endif()
stamo_warnings(stamo_models)
