# Library stamo_planner: action heads, probing, forward model, refiner (NLopt),
# latent path (OMPL), planner facade, DINO-WM baseline, closed-loop runner.
# One source per line; each part adds its own lines.

# Library stamo_plan_types: the names and checks of PlanOptions / PlanStatus / PathMode (plan.cc),
# torch- and OMPL-free: the service and its client validate requests with it.
add_library(stamo_plan_types STATIC plan.cc)
target_link_libraries(stamo_plan_types PUBLIC stamo_headers stamo_latent_state)
stamo_warnings(stamo_plan_types)

add_library(stamo_planner STATIC
  ridge.cc
  tuples.cc
  action_head.cc
  mlp_head.cc
  forward_model.cc
  refiner.cc
  features.cc
  probe.cc
  manifold.cc
  latent_path.cc
  roadmap.cc
  dinowm_predictor.cc
  dinowm_planner.cc
  planner.cc
  runner.cc
)
target_link_libraries(stamo_planner
  PUBLIC stamo_headers stamo_plan_types stamo_latent NLopt::nlopt nlohmann_json::nlohmann_json
  PRIVATE stamo_torch stamo_ompl spdlog::spdlog)
foreach(dep stamo_data stamo_sim)
  if(TARGET ${dep})
    target_link_libraries(stamo_planner PUBLIC ${dep})
  endif()
endforeach()
stamo_warnings(stamo_planner)
