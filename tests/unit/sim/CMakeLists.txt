stamo_test(sim_environment_test
  SOURCES environment_test.cc
  LIBS stamo_sim
  LABELS unit sim
  TIMEOUT 300)
stamo_test(sim_renderer_test
  SOURCES renderer_test.cc
  LIBS stamo_sim mujoco::mujoco
  LABELS unit sim
  TIMEOUT 300)
