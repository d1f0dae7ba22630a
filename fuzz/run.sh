#!/usr/bin/env bash
# Runs the libFuzzer targets of a fuzz build (fuzz/CMakeLists.txt) on their seed corpora.
#   fuzz/run.sh BUILD_DIR [-max_total_time=SECONDS | -runs=N] [TARGET...]
# Default: 60 s each, every target built in BUILD_DIR/fuzz. New inputs go to
# BUILD_DIR/fuzz-work/<target>/corpus, crashes to BUILD_DIR/fuzz-work/<target>/ (crash-*, leak-*,
# oom-*, timeout-*), the log to BUILD_DIR/fuzz-work/<target>.log. Prints one line per target and
# exits non-zero if any target found a crash, a leak, an out-of-memory or a timeout.
# Limits per input: $FUZZ_TIMEOUT s of wall time (default 25: every input here runs in
# milliseconds; the margin is for a loaded machine), 2 GiB RSS (-rss_limit_mb; also the malloc
# limit).
set -uo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:?usage: fuzz/run.sh BUILD_DIR [-max_total_time=S|-runs=N] [TARGET...]}
shift
LIMIT=-max_total_time=60
if [ $# -gt 0 ] && [[ "$1" == -* ]]; then LIMIT=$1; shift; fi
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
  for t in fuzz_request fuzz_image fuzz_manifest fuzz_sidecar fuzz_hdf5; do
    [ -x "$BUILD/fuzz/$t" ] && TARGETS+=("$t")
  done
fi
# Options per target: the longest input worth trying, a dictionary if there is one.
declare -A MAXLEN=([fuzz_request]=65536 [fuzz_image]=65536 [fuzz_manifest]=16384 [fuzz_sidecar]=4096
                   [fuzz_hdf5]=65536)
# ASan's quarantine (256 MB of freed memory kept poisoned) turns HDF5's per-open calloc of ~1 MB
# into fresh pages every time; 8 MB still catches a use after free within a run: 2.5x faster.
declare -A ASAN_EXTRA=([fuzz_hdf5]=":quarantine_size_mb=8:thread_local_quarantine_size_kb=64")
ASAN_BASE=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/fuzz/lsan.supp:print_suppressions=0}
failed=0
for t in "${TARGETS[@]}"; do
  bin="$BUILD/fuzz/$t"
  name=${t#fuzz_}
  work="$BUILD/fuzz-work/$t"
  mkdir -p "$work/corpus"
  args=("$LIMIT" -timeout="${FUZZ_TIMEOUT:-25}" -rss_limit_mb=2048 -max_len="${MAXLEN[$t]:-65536}" -print_final_stats=1
        -artifact_prefix="$work/")
  [ -f "fuzz/dict/$name.dict" ] && args+=(-dict="fuzz/dict/$name.dict")
  start=$(date +%s)
  seeds=()
  [ -d "fuzz/corpus/$name" ] && seeds+=("fuzz/corpus/$name")
  ASAN_OPTIONS="$ASAN_BASE${ASAN_EXTRA[$t]:-}" "$bin" "${args[@]}" "$work/corpus" "${seeds[@]}" >"$work.log" 2>&1
  rc=$?
  secs=$(( $(date +%s) - start ))
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work.log" | tail -1 | grep -o '[0-9]*$')
  speed=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$work.log" | tail -1 | grep -o '[0-9]*$')
  corpus=$(find "$work/corpus" -type f | wc -l)
  if [ $rc -eq 0 ]; then
    echo "fuzz: $t ok: ${execs:-?} executions in ${secs} s (${speed:-?}/s), no crash; corpus +${corpus} inputs"
  else
    failed=1
    artifact=$(ls -t "$work"/crash-* "$work"/leak-* "$work"/oom-* "$work"/timeout-* 2>/dev/null | head -1)
    echo "fuzz: $t FAILED (exit $rc) after ${execs:-?} executions: ${artifact:-no artifact}; log $work.log"
    grep -m3 -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|SUMMARY' "$work.log" | sed 's/^/  /'
  fi
done
exit $failed
