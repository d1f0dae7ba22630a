#!/usr/bin/env bash
# The README's planner figures: `stamo eval`, closed loop (MPC), 100 episodes, dset goals, seed 100,
# for every shipped bundle with and without latent path detours and refinement (and, on push_cube, without
# its CEM search). Reports go to out/eval/.
# Usage: [STAMO_BIN=build/src/cli/stamo] [EVAL_ENVS="reach wall point_maze push_cube"] scripts/eval-all.sh [EPISODES] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${STAMO_BIN:-build/src/cli/stamo}
N=${1:-100}; S=${2:-100}
mkdir -p out/eval
for e in ${EVAL_ENVS:-reach wall point_maze push_cube}; do
  variants=(default "--path none" "--no-refine")
  [ "$e" = push_cube ] && variants+=("--search none")  # its default adds the CEM search
  for v in "${variants[@]}"; do
    tag="${e}_$(echo "$v" | tr -d ' -')"
    args=(); [ "$v" = default ] || read -r -a args <<< "$v"
    "$B" eval --env "$e" --model "models/$e" --episodes "$N" --seed "$S" --mode mpc "${args[@]}" \
      --out "out/eval/$tag.json" --force > "out/eval/$tag.md" 2> "out/eval/$tag.log"
    tail -1 "out/eval/$tag.md"
  done
done
