# Sanitizer builds: -DSTAMO_SANITIZE=address,undefined (any list -fsanitize= takes).
#
# Applies to every target of the project (C and C++), before the parts are added. Third-party
# libraries (libtorch, Cyclone DDS, HDF5, OpenCV, MuJoCo) are not rebuilt: ASan intercepts
# their allocations and memory functions, but reports no error inside their own code.
# Every UBSan finding aborts (-fno-sanitize-recover=all), whatever UBSAN_OPTIONS says.
# Run the tests with the environment scripts/test.sh sets (docs/proof.md):
#   ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
#   LSAN_OPTIONS=suppressions=tests/sanitizers/lsan.supp
set(STAMO_SANITIZE "" CACHE STRING
    "Sanitizers for every target, as -fsanitize= takes them (e.g. address,undefined); empty = none")

if(STAMO_SANITIZE)
  set(_stamo_san_flags -fsanitize=${STAMO_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_compile_options(${_stamo_san_flags})
  add_link_options(-fsanitize=${STAMO_SANITIZE})
  # Tests scale their timing allowances by this (tests/test_timing.h).
  add_compile_definitions(STAMO_SANITIZED=1)
  # GCC 12 with ASan reports -Wmaybe-uninitialized inside libtorch's headers where they are
  # inlined into our code (c10::optional<at::Generator> in Tensor::uniform_, stamo_encoder.cc):
  # a false positive of the instrumented build only; it stays a warning here, an error elsewhere.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wno-error=maybe-uninitialized>)
  endif()
  message(STATUS "stamo: sanitizers ${STAMO_SANITIZE} on every target")
endif()

# Fuzz builds (-DSTAMO_FUZZ=ON): clang, ASan + UBSan unless STAMO_SANITIZE says otherwise, and
# libFuzzer's coverage instrumentation on every target (the fuzz binaries add -fsanitize=fuzzer).
if(STAMO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "STAMO_FUZZ needs clang (libFuzzer): -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  if(NOT STAMO_SANITIZE)
    add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
    add_link_options(-fsanitize=address,undefined)
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
