#!/usr/bin/env bash
# A Fast DDS client generated from idl/plan.idl by fastddsgen gets the same plan from
# `stamo serve` (Cyclone DDS) as the Cyclone client `stamo request`, with "" for the head,
# the path planner and the search (the defaults, as the IDL says), discovering the service on
# loopback through examples/fastdds/profile.xml alone.
#
#   fastdds_interop_test.sh STAMO FASTDDS_CLIENT PROFILE MODELS_DIR IMAGES_DIR SCRATCH [MISSING]
# FASTDDS_CLIENT "" (not built): exit 77 (ctest: skipped) naming MISSING.
set -euo pipefail
STAMO=$1 CLIENT=$2 PROFILE=$3 MODELS=$4 IMAGES=$5 SCRATCH=$6 MISSING=${7:-}
if [ -z "$CLIENT" ]; then
  echo "SKIPPED: the Fast DDS client was not built (missing: ${MISSING:-fastddsgen or libfastrtps-dev})"
  exit 77
fi
MODEL=reach
DOMAIN=201
[ -f "$MODELS/$MODEL/manifest.json" ] || { echo "FAIL: no bundle $MODELS/$MODEL"; exit 1; }
rm -rf "$SCRATCH" && mkdir -p "$SCRATCH/models"
ln -s "$(cd "$MODELS/$MODEL" && pwd)" "$SCRATCH/models/$MODEL"
export CYCLONEDDS_URI='<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces></General><Discovery><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex><LeaseDuration>1s</LeaseDuration></Discovery><Internal><SPDPResponseMaxDelay>20ms</SPDPResponseMaxDelay></Internal></Domain></CycloneDDS>'

"$STAMO" serve --models "$SCRATCH/models" --domain $DOMAIN --workers 1 --quiet 2> "$SCRATCH/serve.log" &
SERVE=$!
trap 'kill $SERVE 2>/dev/null || true; wait $SERVE 2>/dev/null || true' EXIT
up=0
for _ in $(seq 60); do
  if "$STAMO" status --json --wait-ms 500 --domain $DOMAIN 2>/dev/null | grep -q "\"$MODEL\""; then up=1; break; fi
  kill -0 $SERVE 2>/dev/null || break
done
[ $up = 1 ] || { echo "FAIL: stamo serve did not come up"; cat "$SCRATCH/serve.log"; exit 1; }

ARGS=(--head "" --planner "" --search "" --seed 7 --max-waypoints 8)
"$STAMO" --json request --model $MODEL --start "$IMAGES/${MODEL}_start.png" --goal "$IMAGES/${MODEL}_goal.png" \
  --domain $DOMAIN --no-waypoints "${ARGS[@]}" > "$SCRATCH/cyclone.json"
FASTRTPS_DEFAULT_PROFILES_FILE="$PROFILE" "$CLIENT" $MODEL "$IMAGES/${MODEL}_start.png" "$IMAGES/${MODEL}_goal.png" \
  $DOMAIN "${ARGS[@]}" > "$SCRATCH/fastdds.json"

python3 - "$SCRATCH/cyclone.json" "$SCRATCH/fastdds.json" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
f = json.load(open(sys.argv[2]))
assert c["status"] == "ok", c["status"] + ": " + c["message"]
assert f["status"] == "ok", f["status"] + ": " + f["message"]
assert len(c["actions"]) > 0, "empty plan"
assert [f["rows"], f["cols"]] == c["actions_shape"], (f["rows"], f["cols"], c["actions_shape"])
assert f["actions"] == c["actions"], "the plans differ:\n%s\n%s" % (f["actions"], c["actions"])
for k in ("chunk", "mode", "confidence", "model_hash", "service_id"):
    assert f[k] == c[k], (k, f[k], c[k])
print("OK: Fast DDS and Cyclone clients got the same %d x %d plan (mode %s) from %s" %
      (f["rows"], f["cols"], f["mode"], f["service_id"]))
PY
