# Library stamo_eval: measuring planners, above the planner and the baseline. The one closed-loop
# episode loop (on the simulated environments) with an EpisodePlanner adapter per planner, the
# report schema of eval and compare (reading, merging, tables) and the action probes.
add_library(stamo_eval STATIC
  runner.cc
  episode_planner.cc
  dinowm_options.cc
  episode_trace.cc
  episode_picture.cc
  report.cc
  report_table.cc
  report_docs.cc
  training_seeds.cc
  probe.cc
)
target_link_libraries(stamo_eval PUBLIC stamo_planner stamo_dinowm nlohmann_json::nlohmann_json PRIVATE stamo_data spdlog::spdlog)
if(TARGET stamo_sim)
  target_link_libraries(stamo_eval PUBLIC stamo_sim)
endif()
stamo_warnings(stamo_eval)
