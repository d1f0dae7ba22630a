#!/usr/bin/env bash
# A long `stamo compare` (e.g. the issue's 50 episodes per environment) in resumable parts: episodes
# 0..EPISODES-1 in parts of at most PART, each part one process writing $OUT/<env>.e<first>-<last>.{json,md,log}.
# Any part JSON already in $OUT is reused whatever its size (earlier runs with another PART included), so a
# stopped run (or the next session) picks up where it left off; PART=1 loses at most one episode when stopped.
# When every episode of 0..EPISODES-1 is there, scripts/merge-compare.py joins the parts into $OUT/<env>.json/.md
# and `stamo compare --chart-from` draws $OUT/<env>.png.
# Usage: [STAMO_BIN=...] [DINOWM_OBJECTIVE=all] [COMPARE_OUT=out/compare50] [PART=10] \
#        scripts/compare-parts.sh ENV EPISODES [SEED] [METHODS]
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n 2,9p "$0" | sed 's/^# \{0,1\}//'; exit 2; }
e=$1; N=$2; S=${3:-1000}; M=${4:-stamo-open,stamo-mpc,dinowm-open,dinowm-mpc}
B=${STAMO_BIN:-build/src/cli/stamo}; O=${DINOWM_OBJECTIVE:-all}; OUT=${COMPARE_OUT:-out/compare50}
P=${PART:-10}
[[ $N =~ ^[0-9]+$ && $N -ge 1 && $P =~ ^[0-9]+$ && $P -ge 1 ]] || { echo "compare-parts: EPISODES and PART must be >= 1" >&2; exit 2; }
mkdir -p "$OUT"

# The last episode of the existing part that starts at episode $1 and ends before N (the longest), or -1.
part_end() {
  local best=-1 f r a b
  for f in "$OUT/$e".e"$1"-*.json; do
    [ -s "$f" ] || continue
    r=${f##*/"$e".e}; r=${r%.json}; a=${r%-*}; b=${r#*-}
    [[ $a == "$1" && $b =~ ^[0-9]+$ ]] || continue
    (( b < N && b > best )) && best=$b
  done
  echo "$best"
}

parts=(); k=0
while (( k < N )); do
  end=$(part_end "$k")
  if (( end >= 0 )); then
    echo "compare-parts: $OUT/$e.e$k-$end.json exists, reused"
    parts+=("$OUT/$e.e$k-$end.json"); k=$(( end + 1 )); continue
  fi
  # A new part: up to P episodes, stopping before the next episode where an existing part starts.
  n=1
  while (( n < P && k + n < N )) && (( $(part_end $(( k + n ))) < 0 )); do n=$(( n + 1 )); done
  base="$OUT/$e.e$k-$((k + n - 1))"
  echo "compare-parts: $e episodes $k..$((k + n - 1)) -> $base.json ($(date +%T))"
  "$B" -v compare --env "$e" --episodes "$n" --first-episode "$k" --seed "$S" --methods "$M" \
    --dinowm-objective "$O" --data "data/$e.hdf5" --md "$base.md.tmp" --json-out "$base.json.tmp" \
    > "$base.log" 2>&1
  mv "$base.md.tmp" "$base.md"; mv "$base.json.tmp" "$base.json"   # a part is there whole or not at all
  parts+=("$base.json"); k=$(( k + n ))
done
python3 scripts/merge-compare.py "$OUT/$e.json" "${parts[@]}" | tee "$OUT/$e.md"
"$B" compare --chart-from "$OUT/$e.json" --out "$OUT/$e.png"
