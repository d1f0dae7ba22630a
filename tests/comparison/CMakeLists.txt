# Planner comparison (issue 6): StaMo vs the DINO-WM baseline on shipped bundles, and bad input.
stamo_test(dinowm_bad_input_test SOURCES dinowm_bad_input_test.cc
  LIBS stamo_dinowm stamo_latent nlohmann_json::nlohmann_json
  LABELS comparison dinowm TIMEOUT 300)
target_compile_definitions(dinowm_bad_input_test PRIVATE STAMO_BIN="$<TARGET_FILE:stamo>")
add_dependencies(dinowm_bad_input_test stamo)

# Skipped (with a message) until models/<env>/ holds encoder, heads and predictor.
stamo_test(compare_bundles_test SOURCES compare_bundles_test.cc
  LIBS nlohmann_json::nlohmann_json
  LABELS comparison dinowm TIMEOUT 1200)
target_compile_definitions(compare_bundles_test PRIVATE STAMO_BIN="$<TARGET_FILE:stamo>")
add_dependencies(compare_bundles_test stamo)

# DINO-WM's options in compare: the bundle's defaults, flags, sources in the report, the auto horizon.
stamo_test(compare_dinowm_options_test SOURCES compare_dinowm_options_test.cc
  LIBS stamo_latent nlohmann_json::nlohmann_json
  LABELS comparison dinowm TIMEOUT 600)
target_compile_definitions(compare_dinowm_options_test PRIVATE STAMO_BIN="$<TARGET_FILE:stamo>")
add_dependencies(compare_dinowm_options_test stamo)
