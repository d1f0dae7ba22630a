#!/bin/bash
# Layers.PlannerLinksNothingOfTheDinoWmBaseline: the StaMo planner's archives (the layers
# stamo_planner links: models, path, optimize, the facade) neither define nor use a symbol of the
# DINO-WM baseline (stamo_dinowm) or of the evaluation layer above it (stamo_eval).
# usage: layering_test.sh BASELINE_ARCHIVE PLANNER_ARCHIVE...
set -euo pipefail
baseline=$1
shift
# The baseline's own symbols: strong definitions in namespace stamo, demangled (weak ones, W/V, are
# inline functions and template instances that any user of a header emits too).
mapfile -t own < <(nm -C --defined-only "$baseline" | awk '$2 ~ /^[TDBR]$/ {$1=""; $2=""; print substr($0, 3)}' |
                   grep '^stamo::' | sort -u)
[ "${#own[@]}" -gt 0 ] || { echo "no stamo:: symbol defined in $baseline: nothing to compare"; exit 1; }
status=0
for a in "$@"; do
  # Every symbol the archive defines or references, demangled.
  syms=$(nm -C "$a" | sed -E 's/^[0-9a-f]* *[A-Za-z] //' | sort -u)
  hits=$(comm -12 <(printf '%s\n' "$syms") <(printf '%s\n' "${own[@]}") || true)
  names=$(printf '%s\n' "$syms" | grep -i 'dinowm' || true)
  if [ -n "$hits$names" ]; then
    echo "$(basename "$a") uses the baseline:"
    printf '%s\n' "$hits" "$names" | grep -v '^$' | sort -u | head -20
    status=1
  fi
done
[ $status -eq 0 ] && echo "the planner's $# archives use none of the baseline's ${#own[@]} symbols"
exit $status
