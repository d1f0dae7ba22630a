#!/usr/bin/env bash
# A long `stamo compare` (e.g. the issue's 50 episodes per environment) in resumable parts: episodes
# FIRST.. in parts of PART, each part one process writing $OUT/<env>.e<first>-<last>.{json,md,log}; a part
# whose JSON exists is skipped, so a stopped run (or the next session) picks up where it left off. When
# every part of 0..EPISODES-1 is there, scripts/merge-compare.py joins them into $OUT/<env>.json/.md.
# Usage: [STAMO_BIN=...] [DINOWM_OBJECTIVE=all] [COMPARE_OUT=out/compare50] [PART=10] \
#        scripts/compare-parts.sh ENV EPISODES [SEED] [METHODS]
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n 2,7p "$0" | sed 's/^# \{0,1\}//'; exit 2; }
e=$1; N=$2; S=${3:-1000}; M=${4:-stamo-open,stamo-mpc,dinowm-open,dinowm-mpc}
B=${STAMO_BIN:-build/src/cli/stamo}; O=${DINOWM_OBJECTIVE:-all}; OUT=${COMPARE_OUT:-out/compare50}
P=${PART:-10}
mkdir -p "$OUT"
parts=()
for ((k = 0; k < N; k += P)); do
  n=$(( N - k < P ? N - k : P )); base="$OUT/$e.e$k-$((k + n - 1))"
  parts+=("$base.json")
  if [ -s "$base.json" ]; then echo "compare-parts: $base.json exists, skipped"; continue; fi
  echo "compare-parts: $e episodes $k..$((k + n - 1)) -> $base.json ($(date +%T))"
  "$B" -v compare --env "$e" --episodes "$n" --first-episode "$k" --seed "$S" --methods "$M" \
    --dinowm-objective "$O" --data "data/$e.hdf5" --md "$base.md.tmp" --json-out "$base.json.tmp" \
    > "$base.log" 2>&1
  mv "$base.md.tmp" "$base.md"; mv "$base.json.tmp" "$base.json"   # a part is there whole or not at all
done
python3 scripts/merge-compare.py "$OUT/$e.json" "${parts[@]}" | tee "$OUT/$e.md"
