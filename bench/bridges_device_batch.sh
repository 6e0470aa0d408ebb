#!/bin/bash
# One batch of bridge runs on a many-core machine (the cpu backend with OpenMP), results under $OUT.
# Usage: bench/bridges_device_batch.sh JOBFILE TIME_LIMIT_S
# JOBFILE lines: "doublet R GAP THETA VSTAR MAX_STEPS THREADS" or
#                "triplet R GAP THETA V0 VMAX VMIN INC_UP INC_DOWN MAX_STEPS THREADS"
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -u
JOBS=$1
LIMIT=${2:-540}
OUT=${OUT:-/tmp/out}
mkdir -p "$OUT" /tmp/bb
SRC="engine/lbm/*.c engine/scene/*.c engine/couple/*.c engine/observe/*.c"
for prog in doublet triplet; do
  gcc -O3 -march=native -fopenmp -std=c11 -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -DNDEBUG \
    -Iengine/include -Iengine -Itests/physics -Itests/common $SRC engine/cuda/none.c tests/physics/bridge_sim.c \
    tests/physics/oracle/young_laplace.c tests/physics/bridge_${prog}_cli.c -lm -o /tmp/bb/bridge_${prog}_cli &
done
wait
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)" > "$OUT/machine.txt"
i=0
while read -r kind args; do
  [ -z "$kind" ] && continue
  case "$kind" in \#*) continue ;; esac
  i=$((i + 1))
  if [ "$kind" = doublet ]; then
    set -- $args
    ( BRIDGE_MAX_WALL_S=$((LIMIT - 40)) OMP_NUM_THREADS=$6 timeout "$LIMIT" /tmp/bb/bridge_doublet_cli $1 $2 $3 $4 $5 $6 0 >> "$OUT/doublets.txt" 2>> "$OUT/errors.txt" \
      || echo "doublet $args: exit $?" >> "$OUT/errors.txt" ) &
  else
    set -- $args
    ( OMP_NUM_THREADS=${10} timeout "$LIMIT" /tmp/bb/bridge_triplet_cli $args 1 > "$OUT/triplet_$i.txt" 2> "$OUT/triplet_$i.log" \
      || echo "triplet $args: exit $?" >> "$OUT/errors.txt" ) &
  fi
done < "$JOBS"
wait
ls -la "$OUT"
