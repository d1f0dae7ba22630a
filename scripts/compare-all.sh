#!/usr/bin/env bash
# The README's planner comparison: `stamo compare` on identical start/goal pairs, DINO-WM at its
# default CEM budget (H=5, 300 samples, top-30, 30 iterations). Reports go to $COMPARE_OUT
# (default out/compare/); the log has every plan call's goal distance (-v).
# Usage: [DINOWM_OBJECTIVE=last|all] scripts/compare-all.sh [EPISODES] [SEED] [METHODS] [ENV ...]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${STAMO_BIN:-build/src/cli/stamo}   # STAMO_BIN: a copy, so a rebuild cannot relink under a run
N=${1:-10}; S=${2:-1000}; M=${3:-stamo-open,stamo-mpc,dinowm-open}
shift $(( $# < 3 ? $# : 3 ))
envs=("$@"); [ ${#envs[@]} -gt 0 ] || envs=(reach wall point_maze push_cube)
O=${DINOWM_OBJECTIVE:-last}; OUT=${COMPARE_OUT:-out/compare}
mkdir -p "$OUT"
for e in "${envs[@]}"; do
  "$B" -v compare --env "$e" --episodes "$N" --seed "$S" --methods "$M" --dinowm-objective "$O" \
    --data "data/$e.hdf5" --out "$OUT/$e.png" --md "$OUT/$e.md" --json-out "$OUT/$e.json" --force > "$OUT/$e.log" 2>&1
  cat "$OUT/$e.md"
done
