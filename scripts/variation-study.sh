#!/usr/bin/env bash
# The encoder under visual variation (issue 3): for each env, collect a dataset with seeded variation
# (table colour, light, camera jitter, distractor; fixed within an episode), train the built-in encoder
# with one median background per episode, and measure it with encoder-report (per-episode foreground).
# Writes data/<env>_var.hdf5, out/encoder-exp/<env>_var_ep/, and results/encoder/<env>_var_episode_bg_*.
# Usage: scripts/variation-study.sh [ENV ...]   (default: reach push_cube wall point_maze)
# Seeds are fixed (collect --seed 1, train --seed 0); training uses 2 threads.
set -euo pipefail
cd "$(dirname "$0")/.."
B=${STAMO_BIN:-build/src/cli/stamo}   # STAMO_BIN: a copy, so a rebuild cannot relink under a run
envs=("$@"); [ ${#envs[@]} -gt 0 ] || envs=(reach push_cube wall point_maze)
mkdir -p results/encoder out/encoder-exp
for e in "${envs[@]}"; do
  echo "=== $e ($(date +%T))"
  d="data/${e}_var.hdf5"; m="out/encoder-exp/${e}_var_ep"; r="results/encoder/${e}_var_episode_bg"
  [ -f "$d" ] || "$B" collect --env "$e" --episodes 400 --policy expert --noise 0.3 --seed 1 --variation --out "$d"
  [ -f "$m/encoder.pt" ] || "$B" train-encoder --data "$d" --tokens 2 --dim 32 --steps 6000 --seed 0 --out "$m" \
    --batch 16 --lr 0.001 --threads 2 --compressor attention --fg-weight 10 --freeze-at 0.6 \
    --checkpoint-every 500 --decoder-grid 16 --background episode
  cp "$m/train_encoder_command.txt" "${r}_train_encoder_command.txt"
  "$B" encoder-report --model "$m" --data "$d" --background episode --out "${r}_encoder_report.json" --force \
    | tee "${r}_encoder_report.md"
  "$B" reconstruct --model "$m" --data "$d" --out "${r}_recon.png" --force
done
