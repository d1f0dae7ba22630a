#!/usr/bin/env bash
# push_cube's CEM search budget against closed-loop success (README "push_cube's search budget"): copies
# models/push_cube to out/search-budget/b_NAME with search_options {samples, topk, iterations[, init_std]}
# changed and runs `stamo eval --mode mpc` on the tuning seed; prints "NAME successes rate mean_plan_ms".
# Usage: [STAMO_BIN=build/src/cli/stamo] [EPISODES=40] [SEED=2] scripts/search-budget.sh NAME SAMPLES TOPK ITERATIONS [INIT_STD]
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -eq 4 ] || [ $# -eq 5 ] || { sed -n 2,5p "$0" | sed 's/^# \{0,1\}//'; exit 2; }
B=${STAMO_BIN:-build/src/cli/stamo}; n=$1; O=out/search-budget
mkdir -p "$O"; rm -rf "$O/b_$n"; cp -r models/push_cube "$O/b_$n"
"$B" bundle set "$O/b_$n" "search_options.samples=$2" "search_options.topk=$3" "search_options.iterations=$4" \
  ${5:+"search_options.init_std=$5"} > /dev/null
OMP_NUM_THREADS=1 "$B" eval --env push_cube --model "$O/b_$n" --episodes "${EPISODES:-40}" --seed "${SEED:-2}" \
  --mode mpc --out "$O/eval_$n.json" --force > "$O/eval_$n.log" 2>&1
python3 -c "import json,sys; d=json.load(open(sys.argv[1]))['aggregates']['stamo-mpc']; print(sys.argv[2], d['successes'], d['success_rate'], round(d['mean_plan_ms'], 1))" \
  "$O/eval_$n.json" "$n"
