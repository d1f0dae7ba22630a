#!/usr/bin/env bash
# All set-up, then the main job. Until planning lands, the main job collects a small dataset
# from a built-in MuJoCo environment and writes a contact sheet of it:
#   out/demo_push_cube.hdf5   8 expert episodes of push_cube (robomimic/LIBERO HDF5 layout)
#   out/sheet.png             rows = episodes, columns = evenly spaced frames
# Environment overrides: BUILD (build folder, default build), DEMO_ENV (default push_cube),
# DEMO_EPISODES (default 8).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
BUILD=${BUILD:-build}
ENV_NAME=${DEMO_ENV:-push_cube}
EPISODES=${DEMO_EPISODES:-8}
JOBS=${JOBS:-$(nproc)}
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD" -j "$JOBS" --target stamo
STAMO="$BUILD/src/cli/stamo"
mkdir -p out
"$STAMO" collect --env "$ENV_NAME" --episodes "$EPISODES" --policy expert --noise 0.3 --seed 1 \
  --out "out/demo_${ENV_NAME}.hdf5"
"$STAMO" dataset info "out/demo_${ENV_NAME}.hdf5"
"$STAMO" dataset sheet "out/demo_${ENV_NAME}.hdf5" --out out/sheet.png --episodes 8 --frames 8
echo "[demo] wrote out/demo_${ENV_NAME}.hdf5 and out/sheet.png"
