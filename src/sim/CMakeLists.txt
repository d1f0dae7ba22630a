# stamo_sim: the built-in MuJoCo environments (issue 2), headless rendering on OSMesa.
set(STAMO_SIM_MODELS
  ${CMAKE_CURRENT_SOURCE_DIR}/models/reach.xml
  ${CMAKE_CURRENT_SOURCE_DIR}/models/push_cube.xml
  ${CMAKE_CURRENT_SOURCE_DIR}/models/wall.xml
  ${CMAKE_CURRENT_SOURCE_DIR}/models/point_maze.xml
)
# The MJCF files are embedded as strings, so the binaries work from any folder.
set(STAMO_SIM_MODELS_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/stamo_sim_models.h)
add_custom_command(
  OUTPUT ${STAMO_SIM_MODELS_HEADER}
  COMMAND ${CMAKE_COMMAND} -DOUT=${STAMO_SIM_MODELS_HEADER} "-DMODELS=${STAMO_SIM_MODELS}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_models.cmake
  DEPENDS ${STAMO_SIM_MODELS} ${CMAKE_CURRENT_SOURCE_DIR}/embed_models.cmake
  COMMENT "Embedding MuJoCo models"
  VERBATIM)

add_library(stamo_sim STATIC
  environment.cc
  experts.cc
  mujoco_env.cc
  mujoco_util.cc
  renderer.cc
  reach_env.cc
  push_cube_env.cc
  wall_env.cc
  point_maze_env.cc
  ${STAMO_SIM_MODELS_HEADER}
)
target_include_directories(stamo_sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(stamo_sim PRIVATE STAMO_SIM_MODEL_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/models")
target_link_libraries(stamo_sim
  PUBLIC stamo_headers
  PRIVATE mujoco::mujoco PkgConfig::OSMESA spdlog::spdlog)
stamo_warnings(stamo_sim)
