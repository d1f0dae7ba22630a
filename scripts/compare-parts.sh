#!/usr/bin/env bash
# A long `stamo compare` (e.g. the issue's 50 episodes per environment) in resumable parts: episodes
# 0..EPISODES-1 in parts of at most PART, each part one process writing $OUT/<env>.e<first>-<last>.{json,md,log}.
# Any part JSON already in $OUT is reused whatever its size (earlier runs with another PART included), so a
# stopped run (or the next session) picks up where it left off; PART=1 loses at most one episode when stopped.
# Several drivers of one environment may run at once (one per core): each claims its episodes first
# ($OUT/.claims, under a lock; a dead driver's claims are taken over), so no episode runs twice.
# When every episode of 0..EPISODES-1 is there, `stamo report merge` joins the parts into $OUT/<env>.json/.md
# and `stamo compare --chart-from` draws $OUT/<env>.png; until then the contiguous episodes from 0 are merged
# into $OUT/<env>.first<N>.{json,md,png} (other first<M> files of the environment are removed).
# MERGE_ONLY=1 runs nothing and only merges what is there.
# COMPARE_ARGS: extra `stamo compare` flags for every part (e.g. "--cem-iters 10").
# Usage: [STAMO_BIN=...] [DINOWM_OBJECTIVE=all] [COMPARE_OUT=out/compare50] [PART=10] [MERGE_ONLY=1] \
#        [COMPARE_ARGS=...] scripts/compare-parts.sh ENV EPISODES [SEED] [METHODS]
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n 2,14p "$0" | sed 's/^# \{0,1\}//'; exit 2; }
e=$1; N=$2; S=${3:-1000}; M=${4:-stamo-open,stamo-mpc,dinowm-open,dinowm-mpc}
B=${STAMO_BIN:-build/src/cli/stamo}; O=${DINOWM_OBJECTIVE:-all}; OUT=${COMPARE_OUT:-out/compare50}
P=${PART:-10}
[[ $N =~ ^[0-9]+$ && $N -ge 1 && $P =~ ^[0-9]+$ && $P -ge 1 ]] || { echo "compare-parts: EPISODES and PART must be >= 1" >&2; exit 2; }
mkdir -p "$OUT/.claims"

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

# Claims: $OUT/.claims/<env>.<k> holds the pid of the driver running episode k. Taken under one lock, so two
# drivers never claim the same episode; a claim whose driver is gone (killed, crashed) is taken over.
exec 9> "$OUT/.claims/lock"
mine=()
release() { local k; for k in "${mine[@]}"; do rm -f "$OUT/.claims/$e.$k"; done; mine=(); }
trap release EXIT
claimed_by_other() {  # episode $1 is claimed by a live driver other than this one
  local c="$OUT/.claims/$e.$1" pid
  [ -s "$c" ] || return 1
  pid=$(cat "$c")
  [[ $pid != "$$" ]] && kill -0 "$pid" 2> /dev/null
}
claim() {  # claim episode $1 unless it has a part or a live claim; under the lock
  (( $(part_end "$1") < 0 )) && ! claimed_by_other "$1" || return 1
  echo $$ > "$OUT/.claims/$e.$1"; mine+=("$1")
}

k=0
while (( k < N )); do
  end=$(part_end "$k")
  if (( end >= 0 )); then
    echo "compare-parts: $OUT/$e.e$k-$end.json exists, reused"
    k=$(( end + 1 )); continue
  fi
  if [[ ${MERGE_ONLY:-0} == 1 ]]; then k=$(( k + 1 )); continue; fi
  # A new part: up to P episodes this driver claims, stopping before an existing part or another's claim.
  flock 9
  n=0
  while (( n < P && k + n < N )) && claim $(( k + n )); do n=$(( n + 1 )); done
  flock -u 9
  if (( n == 0 )); then
    echo "compare-parts: episode $k is being run by driver $(cat "$OUT/.claims/$e.$k" 2> /dev/null || echo '?'), skipped"
    k=$(( k + 1 )); continue
  fi
  base="$OUT/$e.e$k-$((k + n - 1))"
  echo "compare-parts: $e episodes $k..$((k + n - 1)) -> $base.json ($(date +%T))"
  "$B" -v compare --env "$e" --episodes "$n" --first-episode "$k" --seed "$S" --methods "$M" \
    --dinowm-objective "$O" --data "data/$e.hdf5" ${COMPARE_ARGS:-} --md "$base.md.tmp" --json-out "$base.json.tmp" --force \
    > "$base.log" 2>&1
  mv "$base.md.tmp" "$base.md"; mv "$base.json.tmp" "$base.json"   # a part is there whole or not at all
  release; k=$(( k + n ))
done

# Merge what is there: every episode, or the contiguous ones from episode 0 (under the lock: two drivers
# finishing together would otherwise leave a first<N> merge beside the full one).
flock 9
parts=(); k=0
while (( k < N )); do
  end=$(part_end "$k"); (( end >= 0 )) || break
  parts+=("$OUT/$e.e$k-$end.json"); k=$(( end + 1 ))
done
drop_firsts() {  # remove the environment's first<M> merges other than first$1 (all of them when $1 is empty)
  local f
  for f in "$OUT/$e".first*.json "$OUT/$e".first*.md "$OUT/$e".first*.png; do
    [[ -e $f && ( -z $1 || ${f##*/} != "$e.first$1."* ) ]] && rm -f "$f"
  done
  return 0
}
if (( k == N )); then
  drop_firsts ""
  "$B" report merge "${parts[@]}" --out "$OUT/$e.json" --md "$OUT/$e.md" --force
  "$B" compare --chart-from "$OUT/$e.json" --out "$OUT/$e.png" --force
elif (( k > 0 )); then
  echo "compare-parts: episode $k of $e is not there yet (another driver, or a failed part): merging the first $k"
  drop_firsts "$k"
  "$B" report merge "${parts[@]}" --out "$OUT/$e.first$k.json" --md "$OUT/$e.first$k.md" --force
  "$B" compare --chart-from "$OUT/$e.first$k.json" --out "$OUT/$e.first$k.png" --force
else
  echo "compare-parts: episode 0 of $e is not there yet: nothing to merge"
fi
