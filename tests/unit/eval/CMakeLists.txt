# stamo_eval: the report schema (reading old and new reports, merging, the results table), the
# training-seed check, the one episode loop over a stand-in planner.
stamo_test(report_test
  SOURCES report_test.cc
  LIBS stamo_eval
  LABELS unit eval)
stamo_test(training_seeds_test
  SOURCES training_seeds_test.cc
  LIBS stamo_eval stamo_data stamo_latent
  LABELS unit eval)
target_compile_definitions(training_seeds_test PRIVATE STAMO_BIN="$<TARGET_FILE:stamo>")
add_dependencies(training_seeds_test stamo)
stamo_test(report_docs_test
  SOURCES report_docs_test.cc
  LIBS stamo_eval
  LABELS unit eval)
stamo_test(dinowm_options_test
  SOURCES dinowm_options_test.cc
  LIBS stamo_eval stamo_latent
  LABELS unit eval dinowm)
stamo_test(episode_picture_test
  SOURCES episode_picture_test.cc
  LIBS stamo_eval
  LABELS unit eval)
