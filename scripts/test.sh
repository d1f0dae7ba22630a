#!/usr/bin/env bash
# All set-up, then the whole test suite: install deps, configure, build, collect the
# datasets the shipped-model tests read (deterministic, seed 1), run ctest, then the sanitizer
# and fuzz runs (scripts/proof.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD=${BUILD:-build}
# ccache (when installed) keys objects by paths relative to the checkout, so clones elsewhere share hits.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSTAMO_WERROR="${STAMO_WERROR:-OFF}"
cmake --build "$BUILD" -j "$(nproc)"
# The shipped bundles in models/ were trained on these exact datasets (same command, same seed);
# the shipped-model tests measure on their held-out episodes.
for env in reach push_cube wall point_maze; do
  if [ ! -f "data/$env.hdf5" ]; then
    "$BUILD/src/cli/stamo" collect --env "$env" --episodes 400 --policy expert --noise 0.3 --seed 1 \
      --out "data/$env.hdf5"
  fi
done
ctest --test-dir "$BUILD" --output-on-failure -j "$(nproc)" --timeout 900
# Sanitizers and fuzzing (docs/proof.md): ASan + UBSan on the torch-free tests, then every libFuzzer
# target on its seed corpus. STAMO_PROOF=0 skips them.
if [ "${STAMO_PROOF:-1}" != 0 ]; then
  bash scripts/proof.sh
fi
