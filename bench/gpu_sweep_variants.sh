#!/usr/bin/env bash
# The CUDA sweep with solids under each of its settings, on a GPU machine:
#   bench/gpu_sweep_variants.sh [BUNDLE_DIR]
# BUNDLE_DIR (default .gpu) holds gpu_bench, gpu_sanity and gpu_cpu_equivalence from /work/shared/tools/gpu-bundle
# (docs/cuda.md "Running on a GPU machine"). Runs gpu_sanity alone on the card, then
# `gpu_bench --only-grains --no-variants` with MSC_CU_SWEEP_MASK_IN=0 (the wrapped boundary path of session 7)
# and =1 (the offset-indexed boundary path, the default since session 8; docs/cuda.md "Where the time goes"),
# then the full bench into $OUT/RESULTS-gpu.md and gpu_cpu_equivalence in the time left.
# Logs in $OUT (default $TMPDIR/meniscus-gpu-out). Environment: MSC_COMMIT (for the table), CALL_S (the whole
# run's budget in seconds, default 480), SIZES (default 128,256,512), FULL=0 (skip the full bench).
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -u
t0=$SECONDS
b=${1:-.gpu}/bin
out=${OUT:-${TMPDIR:-/tmp}/meniscus-gpu-out}
mkdir -p "$out"
commit=${MSC_COMMIT:-unknown}
nvidia-smi --query-gpu=name,memory.total,clocks.sm,clocks.max.sm,clocks.mem --format=csv
echo "=== sanity alone"
timeout 90 "$b/gpu_sanity" >"$out/sanity.txt" 2>&1
echo "rc $?"
tail -12 "$out/sanity.txt"
run_variant() { # NAME SIZES ENV...
  local name=$1 sizes=$2
  shift 2
  echo "=== $name ($*)"
  env "$@" timeout 150 "$b/gpu_bench" --sizes "$sizes" --only-grains --no-variants >"$out/bench-$name.txt" 2>&1
  echo "rc $? at $((SECONDS - t0)) s"
  grep -E '^ *(128|256|512)\^3' "$out/bench-$name.txt" | head -8
}
sizes=${SIZES:-128,256,512}
run_variant wrapped "$sizes" MSC_CU_SWEEP_MASK_IN=0
run_variant mask_interior "$sizes" MSC_CU_SWEEP_MASK_IN=1
if [ "${FULL:-1}" != 0 ]; then
  echo "=== full bench (default settings) at $((SECONDS - t0)) s"
  timeout 200 "$b/gpu_bench" --markdown "$out/RESULTS-gpu.md" --commit "$commit" >"$out/bench-full.txt" 2>&1
  echo "rc $?"
  grep -E '^ *(128|256|512|640)\^3|copy' "$out/bench-full.txt" | head -20
fi
left=$((${CALL_S:-480} - (SECONDS - t0)))
echo "=== equivalence at $((SECONDS - t0)) s, $left s left"
timeout $((left > 40 ? left - 20 : 20)) "$b/gpu_cpu_equivalence" >"$out/equivalence.txt" 2>&1
echo "rc $? (124: cut by the time limit)"
echo "ok $(grep -c ' ok' "$out/equivalence.txt") FAIL $(grep -c FAIL "$out/equivalence.txt")"
grep FAIL "$out/equivalence.txt" | head
echo "done at $((SECONDS - t0)) s"
