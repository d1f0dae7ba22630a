# Library stamo_path: the latent path. The data manifold (k-NN validity), the roadmap over it, and
# LatentPathPlanner (straight line, roadmap query, OMPL detours).
add_library(stamo_path STATIC
  manifold.cc
  roadmap.cc
  latent_path.cc
  transition_graph.cc
  manifold_build.cc
  transition_build.cc
  bundle_part.cc
)
target_link_libraries(stamo_path PUBLIC stamo_models PRIVATE stamo_ompl)
stamo_warnings(stamo_path)
