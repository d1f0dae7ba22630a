# RESTORED by the encoder engineer at 20:27 UTC: an accidental overwrite blanked this file
# (sorry). Reconstructed from the test files present; please re-check.
stamo_test(manifold_test
  SOURCES manifold_test.cc
  LIBS stamo_planner
  LABELS unit planner)

stamo_test(latent_path_test
  SOURCES latent_path_test.cc
  LIBS stamo_planner stamo_ompl
  LABELS unit planner)

stamo_test(latent_dynamics_test
  SOURCES latent_dynamics_test.cc
  LIBS stamo_models
  LABELS unit planner dinowm)

stamo_test(dinowm_planner_test
  SOURCES dinowm_planner_test.cc
  LIBS stamo_dinowm
  LABELS unit dinowm)

stamo_test(planner_test
  SOURCES planner_test.cc
  LIBS stamo_planner
  LABELS unit planner)

stamo_test(planner_search_test
  SOURCES planner_search_test.cc
  LIBS stamo_planner
  LABELS unit planner)

stamo_test(runner_test
  SOURCES runner_test.cc
  LIBS stamo_eval
  LABELS unit planner)

# Heads, probing, forward model, refiner (issue 4 sections 1-3, 5).
stamo_test(ridge_test
  SOURCES ridge_test.cc
  LIBS stamo_planner
  LABELS unit planner)
stamo_test(action_head_test
  SOURCES action_head_test.cc
  LIBS stamo_planner
  LABELS unit planner)
stamo_test(forward_model_test
  SOURCES forward_model_test.cc
  LIBS stamo_planner
  LABELS unit planner)
stamo_test(refiner_test
  SOURCES refiner_test.cc
  LIBS stamo_planner
  LABELS unit planner)
stamo_test(options_validate_test
  SOURCES options_validate_test.cc
  LIBS stamo_planner
  LABELS unit planner)
stamo_test(probe_test
  SOURCES probe_test.cc
  LIBS stamo_eval
  LABELS unit planner)
# On shipped bundles (skips when models/<env>/ has no head yet).
stamo_test(bundle_probe_test
  SOURCES bundle_probe_test.cc
  LIBS stamo_eval
  LABELS unit planner bundle
  TIMEOUT 300)

stamo_test(roadmap_test
  SOURCES roadmap_test.cc
  LIBS stamo_planner stamo_ompl
  LABELS unit planner)

# Deadlines that hold (issue 19): wall-clock checks, so its tests run alone (SERIAL).
stamo_test(deadline_test
  SOURCES deadline_test.cc
  LIBS stamo_eval stamo_sim opencv_imgcodecs
  SERIAL
  LABELS unit planner bundle
  TIMEOUT 300)

stamo_test(transition_graph_test
  SOURCES transition_graph_test.cc
  LIBS stamo_path
  LABELS unit planner)

stamo_test(plan_warnings_test
  SOURCES plan_warnings_test.cc
  LIBS stamo_plan_types
  LABELS unit planner)
