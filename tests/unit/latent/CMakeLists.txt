# Tests of the latent/ library.
stamo_test(latent_state_test
  SOURCES latent_state_test.cc
  LIBS stamo_latent
  LABELS unit latent)

stamo_test(stamo_encoder_test
  SOURCES stamo_encoder_test.cc
  LIBS stamo_latent
  LABELS unit latent
  TIMEOUT 300)

stamo_test(torchscript_encoder_test
  SOURCES torchscript_encoder_test.cc
  LIBS stamo_latent stamo_torch nlohmann_json::nlohmann_json
  LABELS unit latent
  TIMEOUT 300)

stamo_test(bundle_test
  SOURCES bundle_test.cc
  LIBS stamo_latent stamo_torch nlohmann_json::nlohmann_json
  LABELS unit latent
  TIMEOUT 300)

stamo_test(shipped_encoder_test
  SOURCES shipped_encoder_test.cc
  LIBS stamo_latent stamo_data
  LABELS unit latent
  TIMEOUT 600)

stamo_test(encoder_report_test
  SOURCES encoder_report_test.cc
  LIBS stamo_latent stamo_data
  LABELS unit latent
  TIMEOUT 300)

stamo_test(image_metrics_test
  SOURCES image_metrics_test.cc
  LIBS stamo_latent
  LABELS unit latent)

stamo_test(bundle_update_test
  SOURCES bundle_update_test.cc
  LIBS stamo_latent nlohmann_json::nlohmann_json
  LABELS unit latent)
