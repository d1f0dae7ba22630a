#!/usr/bin/env bash
# Rebuild the planning parts of the shipped bundles from their encoders, as their recipes say
# (recipes/<env>.json: every setting with the reason it was chosen): manifest, data manifold,
# linear + MLP heads, forward model, the DINO-WM baseline's predictor, (push_cube) the latent
# dynamics of the planner's CEM search, and the planner settings. One `stamo bundle build` each.
# Usage: scripts/build-bundles.sh [ENV ...]   (default: every recipe)
# Needs build/src/cli/stamo and data/<env>.hdf5 (scripts/test.sh collects them).
# Seeds are fixed; MLP and predictor training is multi-threaded, so weights are
# reproducible up to float reduction order.
set -euo pipefail
cd "$(dirname "$0")/.."
B=build/src/cli/stamo
[ -x "$B" ] || { echo "build-bundles: error: $B not built (run scripts/test.sh or ninja -C build stamo)" >&2; exit 2; }
envs=("$@")
if [ ${#envs[@]} -eq 0 ]; then
  for r in recipes/*.json; do envs+=("$(basename "$r" .json)"); done
fi

for e in "${envs[@]}"; do
  [ -f "recipes/$e.json" ] || { echo "build-bundles: error: recipes/$e.json missing" >&2; exit 2; }
  [ -f "data/$e.hdf5" ] || { echo "build-bundles: error: data/$e.hdf5 missing" >&2; exit 2; }
  [ -f "models/$e/encoder.pt" ] || { echo "build-bundles: error: models/$e/encoder.pt missing" >&2; exit 2; }
  echo "=== $e"
  "$B" bundle build --recipe "recipes/$e.json" --data "data/$e.hdf5" --model "models/$e" --force
done
