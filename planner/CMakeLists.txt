# The StaMo planner in layers, each a folder and a library, each linking only the ones before it
# (docs/architecture.md has the picture): models -> path -> optimize -> stamo_planner (the facade).
# stamo_planner links nothing of the DINO-WM baseline (baselines/dinowm); the test
# Layers.PlannerLinksNothingOfTheDinoWmBaseline checks the built archives.
add_subdirectory(models)
add_subdirectory(path)
add_subdirectory(optimize)

# Library stamo_planner: the facade. Planner::load(bundle) and plan(start, goal).
add_library(stamo_planner STATIC
  planner.cc
)
target_link_libraries(stamo_planner PUBLIC stamo_optimize PRIVATE spdlog::spdlog)
stamo_warnings(stamo_planner)
