#!/bin/bash
# Speed runs: both planners in one process, pinned to core 1 (the long evaluations pinned to core 0).
cd /work/main
B=/work/bin/stamo-s16b
run() { # name env first n methods objective
  local out=/work/runs/ratio/$1
  echo "$(date -u +%T) start $1"
  OMP_NUM_THREADS=1 taskset -c 1 $B -v compare --env $2 --first-episode $3 --episodes $4 --seed 1000 --methods $5 \
    --dinowm-objective $6 --data data/$2.hdf5 --md $out.md --json-out $out.json --force > $out.log 2>&1
  echo "$(date -u +%T) done $1 exit $?"
}
run reach.open.e10-14 reach 10 5 stamo-open,dinowm-open last
run point_maze.open.e10-14 point_maze 10 5 stamo-open,dinowm-open last
run push_cube.open.e10-12 push_cube 10 3 stamo-open,dinowm-open last
run wall.mpc.e10-11 wall 10 2 stamo-mpc,dinowm-mpc all
run point_maze.mpc.e10-11 point_maze 10 2 stamo-mpc,dinowm-mpc all
