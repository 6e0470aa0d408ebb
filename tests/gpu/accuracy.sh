#!/usr/bin/env bash
# bench/error_vs_time on a GPU machine without h5py: runs the verification scenes on the CUDA backend (8-32
# cells per radius) and on the machine's CPU cores (8-16; MSC_ACC_DEVICES="cuda cpu" picks them), keeps every spec and results file, and packs them
# under $OUT (one archive per device and scene, each under the device tool's 16 MiB per file). Measure them
# on a machine with h5py: unpack each device's archives into one folder, then
#   /usr/bin/python3 bench/error_vs_time --measure DIR_CUDA/runs.json,DIR_CPU/runs.json
#   tests/gpu/accuracy.sh [BUNDLE_DIR]
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bundle=${1:-$root/.gpu}
out=${OUT:-${TMPDIR:-/tmp}/meniscus-gpu-out}
export PYTHONUNBUFFERED=1
mkdir -p "$out"
work=${TMPDIR:-/tmp}/meniscus-accuracy
rm -rf "$work"
devices=" ${MSC_ACC_DEVICES:-cuda cpu} "
[[ $devices == *" cuda "* ]] && timeout "${MSC_ACC_CUDA_S:-240}" python3 "$root/bench/error_vs_time" --build "$bundle/bin" --devices cuda \
  --resolutions "${MSC_ACC_CUDA_RES:-8,12,16,24,32}" --keep "$work/cuda" --json "$work/cuda/runs.json"
echo "cuda sweep: rc $?"
[[ $devices == *" cpu "* ]] && timeout "${MSC_ACC_CPU_S:-240}" python3 "$root/bench/error_vs_time" --build "$bundle/bin" --devices cpu \
  --threads "$(nproc)" --resolutions "${MSC_ACC_CPU_RES:-8,12,16}" --keep "$work/cpu" --json "$work/cpu/runs.json"
echo "cpu sweep: rc $?"
for dev in cuda cpu; do
  [ -f "$work/$dev/runs.json" ] && cp "$work/$dev/runs.json" "$out/runs-$dev.json"
  for scene in laplace sessile doublet; do
    (cd "$work/$dev" 2>/dev/null && ls accuracy-"$scene"-* >/dev/null 2>&1 &&
      tar czf "$out/evt-$dev-$scene.tgz" accuracy-"$scene"-*)
  done
done
ls -la "$out"
# the serial DEM step against the grain count on this machine's (quiet) CPU: is the DEM on the critical path?
if [ -x "$bundle/bin/dem_step_bench" ]; then
  for t in 1 "$(nproc)"; do
    echo "dem_step_bench, OMP_NUM_THREADS=$t"
    OMP_NUM_THREADS=$t timeout 120 "$bundle/bin/dem_step_bench" 200 6 10 14 18 22 30
  done
fi
