#!/usr/bin/env bash
# scripts/compare-parts.sh with a stand-in `stamo` that writes a valid per-episode report instantly: existing
# parts of any size are reused, only the missing episodes run (in parts of at most PART, stopping before the
# next existing part), the merge covers every episode once, and a second run runs nothing; two drivers at once
# run each episode once, a live driver's claim is skipped (the contiguous prefix is merged meanwhile) and a dead
# driver's claim is taken over. The merges are the real `stamo report merge` (argument 1: the stamo binary).
# usage: compare_parts_test.sh STAMO_BINARY
set -euo pipefail
real=$(realpath "$1")
src=$(cd "$(dirname "$0")/../.." && pwd)
t=$(mktemp -d); trap 'rm -rf "$t"' EXIT
cat > "$t/stamo" <<FAKE
#!/usr/bin/env bash
if [ "\$1" = report ]; then exec "$real" "\$@"; fi
FAKE
cat >> "$t/stamo" <<'FAKE'
# Stand-in for `stamo -v compare ...`: episode k succeeds when k is even; `compare --chart-from` touches --out.
first=0; n=1; md=; js=; out=
while [ $# -gt 0 ]; do
  case $1 in --first-episode) first=$2; shift;; --episodes) n=$2; shift;; --md) md=$2; shift;;
    --json-out) js=$2; shift;; --out) out=$2; shift;; esac; shift
done
if [ -n "$out" ]; then echo png > "$out"; exit 0; fi
echo "$first $n" >> "$(dirname "$js")/runs.txt"
sleep "${FAKE_SLEEP:-0}"
python3 - "$first" "$n" "$js" <<'PY'
import json, sys
k, n, path = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
eps = [{"episode": e, "success": e % 2 == 0, "steps": 10, "plan_ms": 1.0, "final_distance": 0.1, "call_ms": [1.0]}
       for e in range(k, k + n)]
json.dump({"env": "wall", "model": "m", "seed": 1000, "goals": "dset", "step_budget": 100, "replan_every_chunks": 1,
           "dinowm_options": {}, "stamo_path": "roadmap", "stamo_refiner": "mma", "first_episode": k, "episodes": n,
           "methods": {"stamo-mpc": {"per_episode": eps}}}, open(path, "w"))
PY
echo md > "$md"
FAKE
chmod +x "$t/stamo"
o="$t/out"; mkdir -p "$o"
run() { (cd "$src" && STAMO_BIN="$t/stamo" COMPARE_OUT="$o" PART=$1 bash scripts/compare-parts.sh wall "$2") > "$t/log" 2>&1 \
        || { cat "$t/log"; echo "FAIL: compare-parts.sh exited non-zero"; exit 1; }; }
fail() { echo "FAIL: $*"; cat "$t/log"; exit 1; }

run 3 2                                  # episodes 0-1 in one part
STAMO_BIN="$t/stamo" "$t/stamo" compare --first-episode 5 --episodes 1 --json-out "$o/wall.e5-5.json" --md "$o/wall.e5-5.md"
: > "$o/wall.e7-8.json"                   # an empty part file (a killed run) is not reused
rm -f "$o/runs.txt"
run 3 9                                   # episodes 0..8 with PART=3
[ "$(cat "$o/runs.txt")" = "$(printf '2 3\n6 3')" ] || fail "ran $(tr '\n' ';' < "$o/runs.txt"), expected 2..4 and 6..8"
grep -q "wall.e0-1.json exists, reused" "$t/log" || fail "e0-1 not reused"
grep -q "wall.e5-5.json exists, reused" "$t/log" || fail "e5-5 not reused"
python3 - "$o/wall.json" <<'PY' || fail "merged report wrong"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["header"]["episode_indices"] == list(range(9)), j["header"]["episode_indices"]
assert j["aggregates"]["stamo-mpc"]["successes"] == 5, j["aggregates"]["stamo-mpc"]["successes"]
PY
[ -s "$o/wall.png" ] || fail "no chart"
rm -f "$o/runs.txt"
run 1 9                                   # everything there: nothing runs, whatever PART is
[ ! -e "$o/runs.txt" ] || fail "a second run ran $(tr '\n' ';' < "$o/runs.txt")"

# Two drivers at once (each episode takes a while): every episode runs once, the last to finish merges all.
o="$t/two"; mkdir -p "$o"
for w in 1 2; do
  (cd "$src" && FAKE_SLEEP=1 STAMO_BIN="$t/stamo" COMPARE_OUT="$o" PART=1 bash scripts/compare-parts.sh wall 6) \
    > "$t/log$w" 2>&1 &
done
wait || { cat "$t/log1" "$t/log2"; fail "a driver exited non-zero"; }
[ "$(sort -n "$o/runs.txt" | cut -d' ' -f1 | tr '\n' ' ')" = "0 1 2 3 4 5 " ] \
  || fail "two drivers ran $(tr '\n' ';' < "$o/runs.txt"), expected each of 0..5 once"
grep -q "skipped" "$t/log1" "$t/log2" || fail "neither driver skipped an episode the other was running"
[ -s "$o/wall.json" ] && [ -z "$(ls "$o" | grep first)" ] || fail "no full merge, or a first<N> merge left: $(ls "$o")"

# A live driver's claim (a sleeping stand-in pid) on episode 2 of 4: 0, 1, 3 run, the first 2 are merged.
o="$t/claims"; mkdir -p "$o/.claims"
sleep 60 & live=$!
echo "$live" > "$o/.claims/wall.2"
run 1 4
(cd "$src" && MERGE_ONLY=1 STAMO_BIN="$t/stamo" COMPARE_OUT="$o" bash scripts/compare-parts.sh wall 5) > "$t/log5" 2>&1 \
  || fail "MERGE_ONLY exited non-zero"
[ "$(cat "$o/runs.txt")" = "$(printf '0 1\n1 1\n3 1')" ] || fail "MERGE_ONLY ran an episode"
kill "$live"; wait "$live" 2> /dev/null || true
[ "$(cat "$o/runs.txt")" = "$(printf '0 1\n1 1\n3 1')" ] || fail "ran $(tr '\n' ';' < "$o/runs.txt"), expected 0, 1, 3"
grep -q "episode 2 is being run by driver $live, skipped" "$t/log" || fail "claimed episode 2 not skipped"
[ -s "$o/wall.first2.json" ] && [ ! -e "$o/wall.json" ] || fail "expected wall.first2.json only: $(ls "$o")"
python3 -c "import json,sys; assert json.load(open(sys.argv[1]))['header']['episode_indices'] == [0, 1]" "$o/wall.first2.json" \
  || fail "first2 merge wrong"
# That driver is gone now: its claim is taken over, only episode 2 runs, the full merge replaces first2.
rm -f "$o/runs.txt"
run 1 4
[ "$(cat "$o/runs.txt")" = "2 1" ] || fail "ran $(tr '\n' ';' < "$o/runs.txt"), expected only 2 (a dead claim)"
[ -s "$o/wall.json" ] && [ ! -e "$o/wall.first2.json" ] || fail "expected wall.json without first2: $(ls "$o")"
[ -z "$(ls "$o/.claims" | grep -v lock)" ] || fail "claims left behind: $(ls "$o/.claims")"
echo "compare-parts: ok"
