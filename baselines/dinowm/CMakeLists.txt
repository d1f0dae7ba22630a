# Library stamo_dinowm: the DINO-WM baseline beside the planner. Dense patch features, the dense
# LatentDynamics ("predictor" part) and the neutral dynamics search of stamo_optimize; it does not
# link stamo_planner, and stamo_planner does not link it.
add_library(stamo_dinowm STATIC
  dinowm_planner.cc
  dinowm_defaults.cc
)
target_link_libraries(stamo_dinowm PUBLIC stamo_optimize)
stamo_warnings(stamo_dinowm)
