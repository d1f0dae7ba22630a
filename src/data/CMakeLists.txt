# Trajectory datasets: robomimic/LIBERO-layout HDF5 writer and reader, contact sheets.
add_library(stamo_data STATIC
  h5_util.cc
  dataset_writer.cc
  dataset_reader.cc
  contact_sheet.cc
)
target_link_libraries(stamo_data
  PUBLIC stamo_headers stamo_common
  PRIVATE stamo_hdf5 spdlog::spdlog nlohmann_json::nlohmann_json)
stamo_warnings(stamo_data)
