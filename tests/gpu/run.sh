#!/usr/bin/env bash
# GPU verification and benchmark, run on a GPU machine:
#   tests/gpu/run.sh [BUNDLE_DIR]
# BUNDLE_DIR (default .gpu) holds the programs made by /work/shared/tools/gpu-bundle from a CUDA build
# (gpu_cpu_equivalence, gpu_sanity, gpu_bench, and optionally physics_bridge_doublet, physics_bridge_triplet,
# lbm_sphere_drop, meniscusd, with their libraries); without it the script builds them (cmake + nvcc must be
# there). Writes logs and RESULTS-gpu.md under $OUT (default $TMPDIR/meniscus-gpu-out), prints a table and
# exits non-zero when any check fails (a skip on a GPU machine counts as a failure).
#   MSC_GPU_STEPS  which checks, default "equivalence bench sanity doublet triplet sphere_drop_r24 daemon ncu" (also:
#                  doublet_cpu triplet_cpu)
#   MSC_BENCH_ARGS extra arguments of gpu_bench
# Each check runs under a time limit (seconds, below) so that the whole script fits one device call.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bundle=${1:-$root/.gpu}
out=${OUT:-${TMPDIR:-/tmp}/meniscus-gpu-out}
commit=${MSC_COMMIT:-$(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo unknown)}
steps=${MSC_GPU_STEPS:-equivalence bench sanity doublet triplet sphere_drop_r24 daemon ncu}
mkdir -p "$out"
if [ ! -x "$bundle/bin/gpu_bench" ]; then
  echo "no bundle in $bundle: building"
  cmake -S "$root" -B "$root/build-cuda" -DMENISCUS_CUDA=ON >"$out/build.log" 2>&1 &&
    cmake --build "$root/build-cuda" -j"$(nproc)" --target gpu_cpu_equivalence gpu_sanity gpu_bench >>"$out/build.log" 2>&1 ||
    { echo "build failed, see $out/build.log"; tail -20 "$out/build.log"; exit 2; }
  mkdir -p "$bundle/bin"
  ln -sf "$root/build-cuda/tests/gpu_cpu_equivalence" "$root/build-cuda/tests/gpu_sanity" \
    "$root/build-cuda/bench/gpu_bench" "$bundle/bin/"
fi
nvidia-smi --query-gpu=name,memory.total,clocks.sm,clocks.max.sm,clocks.mem,power.limit --format=csv \
  2>&1 | tee "$out/nvidia-smi.txt"
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-$(nproc)}
declare -A rc
declare -a ran
# check NAME LIMIT_S PROGRAM ARGS...: runs one check under `timeout`, log in $out/NAME.txt
check() {
  local name=$1 limit=$2
  shift 2
  case " $steps " in *" $name "*) ;; *) return 0 ;; esac
  if ! command -v "$1" >/dev/null; then
    echo "=== $name: $1 not in the bundle"
    rc[$name]=127
    ran+=("$name")
    return 0
  fi
  echo "=== $name (limit ${limit} s)"
  local t0=$SECONDS
  timeout "$limit" "$@" 2>&1 | tee "$out/$name.txt"
  rc[$name]=${PIPESTATUS[0]}
  echo "--- $name: rc ${rc[$name]}, $((SECONDS - t0)) s"
  ran+=("$name")
}
b=$bundle/bin
# CPU = GPU for in-place and A/B streaming, in place = A/B bit for bit, checkpoints at an odd step, device
# clusters = CPU flood fill
check equivalence 300 "$b/gpu_cpu_equivalence"
# shellcheck disable=SC2086
check bench 300 "$b/gpu_bench" --markdown "$out/RESULTS-gpu.md" --commit "$commit" ${MSC_BENCH_ARGS:-}
check sanity 60 "$b/gpu_sanity"
# the physics tests' own pass criteria on the GPU (bridge_sim.c: BRIDGE_BACKEND=cuda)
BRIDGE_BACKEND=cuda check doublet 90 "$b/physics_bridge_doublet"
BRIDGE_BACKEND=cuda check triplet 200 "$b/physics_bridge_triplet"
# issue 3 item 4 at a resolution where the 150 deg drop's contact circle exceeds W (R_s = R_d = 24 cells; the
# CI's R = 8 keeps 150 deg as known_defect lbm_sphere_drop_150): 30, 90, 150 deg within +-4 deg (measured
# 2026-12-22 on an H200: 31.19, 88.90, 148.81 deg, 15-18 s each)
SPHERE_BACKEND=cuda check sphere_drop_r24 120 "$b/lbm_sphere_drop" 60000 1000 0 2 0 24 12
# the same two on the machine's CPU cores (informative: both outputs side by side, CPU = GPU is checked at the
# backend level by equivalence; the equilibrations stop on convergence tests, so step counts may differ)
check doublet_cpu 120 "$b/physics_bridge_doublet"
check triplet_cpu 240 "$b/physics_bridge_triplet"
# meniscusd: --gpus auto places a worker on each card, a job asking for cuda runs there
check daemon 150 bash "$root/tests/gpu/daemon_check.sh" "$b" "$root"
# one hardware profile of the sweep with fixed grains (128^3): memory throughput, occupancy, stalls
if command -v ncu >/dev/null && [ -x "$b/gpu_bench" ]; then
  # --clock-control none: the card's clocks stay as they are
  check ncu 60 ncu --clock-control none --kernel-name regex:'sweep' --launch-skip 60 --launch-count 1 \
    --section SpeedOfLight --section MemoryWorkloadAnalysis --section Occupancy --section WarpStateStats \
    --section LaunchStats "$b/gpu_bench" --sizes 128 --grains 3000 --no-variants --only-grains
fi

echo
echo "=== summary (commit $commit)"
printf '%-22s %-6s %s\n' check rc result
fail=0
for t in "${ran[@]}"; do
  r=${rc[$t]}
  case $r in 0) s=PASS ;; 77) s="SKIPPED on a GPU machine: counted as failure" ; fail=1 ;;
    124) s="TIMEOUT" ; fail=1 ;; *) s=FAIL ; fail=1 ;; esac
  printf '%-22s %-6s %s\n' "$t" "$r" "$s"
done
[ -f "$out/bench.txt" ] && grep -E '^ *(128|256|512|640)\^3' "$out/bench.txt"
if [ -f "$out/equivalence.txt" ]; then
  # the parts of issue 8 (session 3): each line ends in ok or FAIL
  for what in "inplace=a/b" "a/b " "checkpoint at step" "gpu>gpu a/b" "clusters" "record op=host" \
    "record gpu op=cpu"; do
    printf '%-22s ok %4d  FAIL %4d\n' "$what" "$(grep -F "$what" "$out/equivalence.txt" | grep -c ' ok')" \
      "$(grep -F "$what" "$out/equivalence.txt" | grep -c 'FAIL')"
  done
fi
exit $fail
