# Library stamo_common: what every layer shares and nothing else (no torch, no OpenCV, no
# HDF5): atomic file writes, SHA-256, message escaping, JSON text bounds, fault points; header-only:
# timing.h (ms_since), eigen_types.h (MatrixRowF).
add_library(stamo_common STATIC
  atomic_file.cc
  fault.cc
  hash.cc
  json_text.cc
  text.cc
)
target_include_directories(stamo_common PUBLIC ${PROJECT_SOURCE_DIR}/include)
stamo_warnings(stamo_common)
