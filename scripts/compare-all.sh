#!/usr/bin/env bash
# The README's planner comparison: `stamo compare` on identical start/goal pairs, DINO-WM at its
# default CEM budget (H=5, 300 samples, top-30, 30 iterations). Reports go to out/compare/.
# Usage: scripts/compare-all.sh [EPISODES] [SEED] [METHODS] [ENV ...]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${STAMO_BIN:-build/src/cli/stamo}   # STAMO_BIN: a copy, so a rebuild cannot relink under a run
N=${1:-10}; S=${2:-1000}; M=${3:-stamo-open,stamo-mpc,dinowm-open}
shift $(( $# < 3 ? $# : 3 ))
envs=("$@"); [ ${#envs[@]} -gt 0 ] || envs=(reach wall point_maze push_cube)
mkdir -p out/compare
for e in "${envs[@]}"; do
  "$B" compare --env "$e" --episodes "$N" --seed "$S" --methods "$M" --data "data/$e.hdf5" \
    --out "out/compare/$e.png" --md "out/compare/$e.md" --json-out "out/compare/$e.json" \
    > "out/compare/$e.log" 2>&1
  cat "out/compare/$e.md"
done
