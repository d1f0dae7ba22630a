#!/usr/bin/env bash
# Rebuild the planning parts of the shipped bundles from their encoders:
#   manifest, data manifold, linear + MLP heads, forward model, planner settings,
#   the DINO-WM baseline's predictor, and (push_cube) the latent dynamics of the planner's CEM search.
# Usage: scripts/build-bundles.sh [ENV ...]   (default: reach push_cube wall point_maze)
# Needs build/src/cli/stamo and data/<env>.hdf5 (scripts/test.sh collects them).
# Seeds are fixed; MLP and predictor training is multi-threaded, so weights are
# reproducible up to float reduction order.
set -euo pipefail
cd "$(dirname "$0")/.."
B=build/src/cli/stamo
[ -x "$B" ] || { echo "build-bundles: error: $B not built (run scripts/test.sh or ninja -C build stamo)" >&2; exit 2; }
envs=("$@")
[ ${#envs[@]} -gt 0 ] || envs=(reach push_cube wall point_maze)

# Per-bundle planner settings, chosen on tuning episodes (`stamo eval --seed 1 --episodes 30 --mode mpc`,
# README "Planner"); reported figures use other seeds.
scale_of() { case "$1" in wall) echo 1.0 ;; reach) echo 2.0 ;; *) echo 1.5 ;; esac; }   # manifold radius multiplier
w_goal_of() { case "$1" in wall|point_maze) echo 0 ;; *) echo 1 ;; esac; }  # refiner latent-goal weight
time_of() { case "$1" in wall) echo 5 ;; *) echo 1 ;; esac; }  # OMPL budget (s): sparse corners of wall need more
# RRTConnect's budget after a roadmap miss (s): on wall (tuning seed 1) it rescued none of 97 misses in 5 s,
# nor in 1 s or 0.2 s (the same 99/100 episodes, step for step; mean plan 109 -> 32 ms with 0.2 s).
fallback_of() { case "$1" in wall) echo 0.2 ;; *) echo 1 ;; esac; }

for e in "${envs[@]}"; do
  [ -f "data/$e.hdf5" ] || { echo "build-bundles: error: data/$e.hdf5 missing" >&2; exit 2; }
  [ -f "models/$e/encoder.pt" ] || { echo "build-bundles: error: models/$e/encoder.pt missing" >&2; exit 2; }
  echo "=== $e"
  "$B" init-bundle --model "models/$e" --env "$e" --chunk 4 --force
  "$B" build-manifold --model "models/$e" --data "data/$e.hdf5" --scale "$(scale_of "$e")"
  "$B" train-head --model "models/$e" --data "data/$e.hdf5" --horizon 4 --seed 0 --max-seconds 30
  "$B" bundle set "models/$e" "refiner.w_goal=$(w_goal_of "$e")" "path_time_limit_s=$(time_of "$e")" \
    "path_fallback_time_limit_s=$(fallback_of "$e")"
  "$B" train-predictor --model "models/$e" --data "data/$e.hdf5" --steps 3000 --seed 0 --threads 1 \
    --viz "models/$e/predictor_nn.png" --force
  if [ "$e" = push_cube ]; then
    # Learned latent dynamics for the planner's CEM search (contact: the effector must go around the
    # cube, which no latent interpolation says); settings chosen on tuning seed 1, 40 episodes (README).
    "$B" train-predictor --model "models/$e" --data "data/$e.hdf5" --features latent --steps 10000 --seed 0 \
      --threads 2 --viz "models/$e/latent_predictor_nn.png" --force
    "$B" bundle set "models/$e" search=cem \
      --json '{"search_options": {"horizon": 5, "samples": 200, "topk": 20, "iterations": 12, "init_std": 0.5}}'
    # The data's transition graph; the CEM search starts from the head's actions along its shortest path
    # (going round the cube as the recorded pushes do). Chosen on tuning seed 100, 40 episodes: graph
    # seed 22/40 against the line's 13/40 (docs/results.md).
    "$B" build-transitions --model "models/$e" --data "data/$e.hdf5" --force
    "$B" bundle set "models/$e" search_seed=graph
  fi
done
