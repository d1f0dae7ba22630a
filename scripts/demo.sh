#!/usr/bin/env bash
# All set-up, then the main job: plan from a shipped start/goal image pair on the built-in
# default model (models/reach), print the plan and write the picture out/plan.png
# (start, decoded latent waypoints, goal, and the actions over time).
# Environment overrides: BUILD (build folder, default build), DEMO_MODEL (default models/reach),
# DEMO_START / DEMO_GOAL (default examples/data/reach_{start,goal}.png).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD=${BUILD:-build}
MODEL=${DEMO_MODEL:-models/reach}
START=${DEMO_START:-examples/data/reach_start.png}
GOAL=${DEMO_GOAL:-examples/data/reach_goal.png}
JOBS=${JOBS:-$(nproc)}
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD" -j "$JOBS" --target stamo
STAMO="$BUILD/src/cli/stamo"
mkdir -p out
"$STAMO" plan --model "$MODEL" --start "$START" --goal "$GOAL" --viz out/plan.png --force
echo "[demo] wrote out/plan.png"
