#!/usr/bin/env bash
# The sanitizer and fuzz runs of the test suite (docs/proof.md); scripts/test.sh runs this after
# the main tests, and so does CI.
#   scripts/proof.sh [--asan-only | --fuzz-only]
# 1. AddressSanitizer + UndefinedBehaviorSanitizer (-DSTAMO_SANITIZE=address,undefined, every
#    finding aborts): the torch-free libraries (common, data, sim, the service and its request
#    checks) and their unit and service tests, in build-asan/. The libtorch-linked tests are not in
#    this run: see docs/proof.md for why.
# 2. libFuzzer (clang-14, -DSTAMO_FUZZ=ON, ASan + UBSan): every target of fuzz/ on its seed corpus
#    for FUZZ_SECONDS (default 40) each, in build-fuzz/.
# Environment: JOBS (default nproc), FUZZ_SECONDS.
set -euo pipefail
cd "$(dirname "$0")/.."
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
JOBS=${JOBS:-$(nproc)}
FUZZ_SECONDS=${FUZZ_SECONDS:-40}
MODE=${1:-all}
case "$MODE" in
  all | --asan-only | --fuzz-only) ;;
  -h | --help) sed -n '2,11p' "$0"; exit 0 ;;
  *) echo "proof.sh: unknown option '$MODE' (--asan-only, --fuzz-only)" >&2; exit 2 ;;
esac

# Test executables of the sanitizer run, and the directory each is built in.
ASAN_TESTS=(
  tests/unit/common/atomic_file_test tests/unit/common/hash_test tests/unit/common/text_test
  tests/unit/data/dataset_limits_test tests/unit/data/dataset_test
  tests/unit/sim/sim_environment_test
  tests/unit/service/service_codec_test tests/unit/service/service_test_backend_test
  tests/unit/service/service_image_header_test tests/unit/service/service_request_limits_test
  tests/unit/service/service_security_unit_test tests/unit/service/service_plan_server_test
  tests/integration/service_process_test tests/integration/service_replica_test
)

if [ "$MODE" != --fuzz-only ]; then
  echo "[proof] ASan + UBSan build of the torch-free tests (build-asan)"
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSTAMO_SANITIZE=address,undefined \
    -DSTAMO_BUILD_BENCHMARKS=OFF -DSTAMO_WERROR="${STAMO_WERROR:-OFF}" >/tmp/stamo-build-asan.configure.log \
    || { cat /tmp/stamo-build-asan.configure.log; exit 1; }
  targets=()
  for t in "${ASAN_TESTS[@]}"; do targets+=("$(basename "$t")"); done
  # The process tests start these helpers.
  targets+=(service_test_server service_test_client)
  cmake --build build-asan -j "$JOBS" --target "${targets[@]}"
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:symbolize=1
  export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
  export LSAN_OPTIONS=suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0
  failed=()
  for t in "${ASAN_TESTS[@]}"; do
    log="build-asan/$(basename "$t").log"
    # Every test of the executable in one process, from build-asan (the tests find their helpers
    # and data relative to it); a sanitizer finding aborts it non-zero.
    if (cd build-asan && "./$t" --gtest_brief=1) >"$log" 2>&1; then
      echo "[proof] asan: $(basename "$t") ok ($(grep -o '\[  PASSED  \] [0-9]* test' "$log" | grep -o '[0-9]*') tests)"
    else
      failed+=("$t")
      echo "[proof] asan: $(basename "$t") FAILED; log $log"
      grep -m5 -E 'ERROR: (AddressSanitizer|LeakSanitizer)|runtime error:|SUMMARY|\[  FAILED  \]' "$log" | sed 's/^/  /'
    fi
  done
  if [ ${#failed[@]} -gt 0 ]; then
    echo "[proof] sanitizer run: ${#failed[@]} executable(s) failed" >&2
    exit 1
  fi
fi

if [ "$MODE" != --asan-only ]; then
  echo "[proof] libFuzzer build (build-fuzz, clang-14)"
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang-14 \
    -DCMAKE_CXX_COMPILER=clang++-14 -DSTAMO_FUZZ=ON -DSTAMO_BUILD_TESTS=OFF -DSTAMO_BUILD_BENCHMARKS=OFF \
    >/tmp/stamo-build-fuzz.configure.log || { cat /tmp/stamo-build-fuzz.configure.log; exit 1; }
  cmake --build build-fuzz -j "$JOBS" --target fuzz_all
  bash fuzz/run.sh build-fuzz -max_total_time="$FUZZ_SECONDS"
fi
