# Library stamo_eval: measuring planners, above the planner and the baseline. The closed-loop
# episode runner (on the simulated environments) and the action probes.
add_library(stamo_eval STATIC
  runner.cc
  probe.cc
)
target_link_libraries(stamo_eval PUBLIC stamo_planner stamo_dinowm PRIVATE spdlog::spdlog)
if(TARGET stamo_sim)
  target_link_libraries(stamo_eval PUBLIC stamo_sim)
endif()
stamo_warnings(stamo_eval)
