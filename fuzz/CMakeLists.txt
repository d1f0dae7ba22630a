# libFuzzer targets (issue 19, docs/proof.md). Configured only with -DSTAMO_FUZZ=ON and clang:
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 \
#         -DSTAMO_FUZZ=ON -DSTAMO_BUILD_TESTS=OFF -DSTAMO_BUILD_BENCHMARKS=OFF
# Every target is torch-free: the sources under test are compiled in directly, or come from
# torch-free libraries (stamo_idl, stamo_data). Run them with fuzz/run.sh.

# stamo_fuzzer(name SOURCES ... LIBS ...): one libFuzzer binary.
function(stamo_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  stamo_warnings(${name})
endfunction()

# Request decoding: CDR bytes -> Cyclone's reader -> the service's conversion and checks.
stamo_fuzzer(fuzz_request
  SOURCES fuzz_request.cc cdr.cc
          ${PROJECT_SOURCE_DIR}/src/service/codec.cc ${PROJECT_SOURCE_DIR}/src/service/request_limits.cc
          ${PROJECT_SOURCE_DIR}/src/service/image_header.cc
  LIBS stamo_headers stamo_plan_types stamo_idl CycloneDDS::ddsc)
target_include_directories(fuzz_request PRIVATE ${PROJECT_SOURCE_DIR}/src/service)

# Bundle manifest JSON (latent/bundle.cc without the encoder loaders it dispatches to).
stamo_fuzzer(fuzz_manifest
  SOURCES fuzz_manifest.cc encoder_stubs.cc ${PROJECT_SOURCE_DIR}/latent/bundle.cc
          ${PROJECT_SOURCE_DIR}/latent/encoder.cc
  LIBS stamo_headers stamo_common stamo_latent_state nlohmann_json::nlohmann_json)

# Encoded images: the header parser, then OpenCV's decoder for what passes the size limit.
stamo_fuzzer(fuzz_image
  SOURCES fuzz_image.cc ${PROJECT_SOURCE_DIR}/src/service/image_header.cc
  LIBS stamo_headers)

# TorchScript encoder sidecar JSON (latent/torchscript_sidecar.cc, torch-free).
stamo_fuzzer(fuzz_sidecar
  SOURCES fuzz_sidecar.cc ${PROJECT_SOURCE_DIR}/latent/torchscript_sidecar.cc
  LIBS stamo_headers stamo_common nlohmann_json::nlohmann_json)

# HDF5 datasets read with stamo::data::Dataset: fuzz_hdf5 builds a valid but hostile file from
# the input with the HDF5 API (what the reader must survive); fuzz_hdf5_bytes takes the file's
# bytes from the input (mostly tests libhdf5 itself, which is not memory-safe on damaged files:
# run by hand, not in CI; docs/proof.md).
stamo_fuzzer(fuzz_hdf5 SOURCES fuzz_hdf5.cc LIBS stamo_data stamo_hdf5)
stamo_fuzzer(fuzz_hdf5_bytes SOURCES fuzz_hdf5_bytes.cc LIBS stamo_data stamo_hdf5)

# The seed corpora (not a fuzzer).
find_package(ZLIB REQUIRED)
add_executable(stamo_fuzz_seeds make_seeds.cc cdr.cc ${PROJECT_SOURCE_DIR}/src/service/codec.cc
  ${PROJECT_SOURCE_DIR}/src/service/request_limits.cc ${PROJECT_SOURCE_DIR}/src/service/image_header.cc)
target_include_directories(stamo_fuzz_seeds PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src/service)
target_link_libraries(stamo_fuzz_seeds PRIVATE stamo_headers stamo_plan_types stamo_idl stamo_data CycloneDDS::ddsc ZLIB::ZLIB)
stamo_warnings(stamo_fuzz_seeds)

# Every fuzzer (scripts/test.sh builds this target).
add_custom_target(fuzz_all DEPENDS fuzz_request fuzz_image fuzz_manifest fuzz_sidecar fuzz_hdf5)
