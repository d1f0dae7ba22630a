# Library stamo_optimize: improving actions. The NLopt refiner and the neutral dynamics search
# (CEM or gradient descent through a LatentDynamics), which the StaMo planner and the DINO-WM
# baseline both use.
add_library(stamo_optimize STATIC
  refiner.cc
  dynamics_search.cc
)
target_link_libraries(stamo_optimize PUBLIC stamo_path NLopt::nlopt)
stamo_warnings(stamo_optimize)
