# Tests of the latent/ library.
stamo_test(latent_state_test
  SOURCES latent_state_test.cc
  LIBS stamo_latent
  LABELS unit latent)
