#!/usr/bin/env bash
# Bring your own encoder, end to end: an encoder traced by PyTorch with the shapes of a real
# StaMo export (tests/fixtures/make_torchscript_encoder.py --stamo-sized: 224 x 224 input,
# 2 x 1024 latent, 256 x 384 dense features; neither the built-in 64 x 64 nor 2 x 32) goes through `stamo init-bundle`, `build-manifold`,
# `train-head`, `probe`, `plan` and a closed-loop `eval` on a small collected dataset, and the
# bundle is served over DDS (`stamo serve --models`) giving `stamo request` the same plan as
# `stamo plan` in process.
#
#   byo_encoder_test.sh STAMO SOURCE_DIR SCRATCH
# Skipped (exit 77) when /usr/bin/python3 has no torch (Debian's python3-torch).
set -euo pipefail
STAMO=$1 SRC=$2 SCRATCH=$3
PY=/usr/bin/python3
if ! $PY -c 'import torch' 2>/dev/null; then
  echo "SKIPPED: /usr/bin/python3 has no torch (Debian python3-torch; scripts/install-deps.sh installs it)"
  exit 77
fi
fail() { echo "FAIL: $*"; exit 1; }
rm -rf "$SCRATCH" && mkdir -p "$SCRATCH/fixture" "$SCRATCH/models/byo"
B=$SCRATCH/models/byo
$PY "$SRC/tests/fixtures/make_torchscript_encoder.py" --out "$SCRATCH/fixture" --stamo-sized > /dev/null
cp "$SCRATCH/fixture/stamo224_encoder.pt" "$B/encoder.pt"
cp "$SCRATCH/fixture/stamo224_encoder.pt.json" "$B/encoder.pt.json"

"$STAMO" collect --env reach --episodes 24 --policy expert --noise 0.3 --seed 5 --threads 1 \
  --out "$SCRATCH/small.hdf5" > /dev/null

# init-bundle: kind torchscript found from the sidecar; the image size and latent shape are the sidecar's.
"$STAMO" --json init-bundle --model "$B" --env reach --chunk 4 > "$SCRATCH/init.json"
$PY - "$SCRATCH/init.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
e = m["encoder"]
assert e["kind"] == "torchscript", e
assert (e["tokens"], e["dim"]) == (2, 1024), e
assert e["sidecar"] == "encoder.pt.json", e
assert (m["image"]["width"], m["image"]["height"]) == (224, 224), m["image"]
PY
# Or the action space of a dataset instead of a built-in environment: the same for our file, and
# a LIBERO-layout file (7-D actions, camera agentview) when h5py is installed.
mkdir -p "$SCRATCH/fromdata" && cp "$B/encoder.pt" "$B/encoder.pt.json" "$SCRATCH/fromdata/"
"$STAMO" --json init-bundle --model "$SCRATCH/fromdata" --data "$SCRATCH/small.hdf5" > "$SCRATCH/init_data.json"
LIBERO=""
if $PY -c 'import h5py' 2>/dev/null; then
  $PY "$SRC/tests/fixtures/make_libero_file.py" --out "$SCRATCH/libero.hdf5"
  mkdir -p "$SCRATCH/libero" && cp "$B/encoder.pt" "$B/encoder.pt.json" "$SCRATCH/libero/"
  "$STAMO" --json init-bundle --model "$SCRATCH/libero" --data "$SCRATCH/libero.hdf5" > "$SCRATCH/init_libero.json"
  LIBERO="$SCRATCH/init_libero.json"
fi
$PY - "$SCRATCH/init.json" "$SCRATCH/init_data.json" "$LIBERO" <<'PY'
import json, sys
env = json.load(open(sys.argv[1]))
data = json.load(open(sys.argv[2]))
assert data["action"] == env["action"], (data["action"], env["action"])
assert data["env"] == "reach" and data["image"] == env["image"], data
assert data["encoder"] == env["encoder"], data["encoder"]
if sys.argv[3]:
    lib = json.load(open(sys.argv[3]))
    assert lib["action"]["dim"] == 7, lib["action"]
    assert lib["action"]["low"][6] == -1.0 and lib["action"]["high"][6] == 1.0, lib["action"]  # the gripper's range
    assert lib["env"] == "Libero_Kitchen_Tabletop_Manipulation", lib["env"]
    assert lib["image"]["camera"] == "agentview", lib["image"]
PY
"$STAMO" init-bundle --model "$SCRATCH/fromdata" --force > /dev/null 2>&1 && fail "init-bundle without --env or --data"

"$STAMO" build-manifold --model "$B" --data "$SCRATCH/small.hdf5" > /dev/null
"$STAMO" train-head --model "$B" --data "$SCRATCH/small.hdf5" --max-seconds 20 --max-epochs 40 --threads 1 > /dev/null
# (--no-dense --no-mlp: the probe's ridge on 256 x 384 dense features pooled to 6144-D takes minutes.)
"$STAMO" probe --model "$B" --data "$SCRATCH/small.hdf5" --horizons 4 --no-dense --no-mlp \
  --out "$SCRATCH/probe.png" > "$SCRATCH/probe.txt"
[ -s "$SCRATCH/probe.png" ] || fail "probe wrote no plot"
"$STAMO" bundle info "$B" > "$SCRATCH/info.txt"  # every file present, hashes equal

# Closed loop on the environment: the report covers every episode.
"$STAMO" --json eval --env reach --model "$B" --episodes 3 --seed 2 --max-waypoints 8 > "$SCRATCH/eval.json"
$PY - "$SCRATCH/eval.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
eps, agg = r["per_episode"]["stamo-mpc"], r["aggregates"]["stamo-mpc"]
assert r["header"]["episodes"] == 3 and len(eps) == 3, r
assert agg["failed_plans"] == 0, r
assert all(e["plans"] > 0 and e["steps"] > 0 for e in eps), eps
PY

# Served over DDS: the same plan as in process, for start/goal images at the encoder's size.
"$STAMO" render --env reach --seed 11 --size 224 --out "$SCRATCH/start.png" --goal-out "$SCRATCH/goal.png" > /dev/null
PLAN=(--start "$SCRATCH/start.png" --goal "$SCRATCH/goal.png" --seed 3 --max-waypoints 8)
"$STAMO" --json plan --model "$B" "${PLAN[@]}" > "$SCRATCH/plan.json"
DOMAIN=203
export CYCLONEDDS_URI='<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces></General><Discovery><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex><LeaseDuration>1s</LeaseDuration></Discovery><Internal><SPDPResponseMaxDelay>20ms</SPDPResponseMaxDelay></Internal></Domain></CycloneDDS>'
"$STAMO" serve --models "$SCRATCH/models" --domain $DOMAIN --workers 1 --quiet 2> "$SCRATCH/serve.log" &
SERVE=$!
trap 'kill $SERVE 2>/dev/null || true; wait $SERVE 2>/dev/null || true' EXIT
up=0
for _ in $(seq 60); do
  if "$STAMO" status --json --wait-ms 500 --domain $DOMAIN 2>/dev/null | grep -q '"byo"'; then up=1; break; fi
  kill -0 $SERVE 2>/dev/null || break
done
[ $up = 1 ] || { cat "$SCRATCH/serve.log"; fail "stamo serve did not serve the bundle"; }
"$STAMO" status --json --wait-ms 300 --domain $DOMAIN > "$SCRATCH/status.json"
"$STAMO" --json request --model byo --domain $DOMAIN --no-waypoints "${PLAN[@]}" > "$SCRATCH/request.json"
$PY - "$SCRATCH/plan.json" "$SCRATCH/request.json" "$SCRATCH/status.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
q = json.load(open(sys.argv[2]))
s = json.load(open(sys.argv[3]))
m = s[0]["models"][0]
assert m["image"] == [224, 224] and m["latent"] == [2, 1024], m
assert q["status"] == "ok", q["status"] + ": " + q["message"]
assert len(p["actions"]) > 0
assert q["actions"] == p["actions"], "served plan differs from stamo plan:\n%s\n%s" % (q["actions"], p["actions"])
print("OK: %d actions, served == in process" % len(p["actions"]))
PY
