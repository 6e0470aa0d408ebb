#!/usr/bin/env bash
# Issue 3 benchmarks: CPU throughput vs copy bandwidth, error vs run time (Laplace, sessile), appended to
# bench/RESULTS.md (append only) with date, machine and commit; PNG of the sweep via /usr/bin/python3.
# Usage: bench/lbm_bench.sh [build-dir] [seconds-per-throughput-case]
# LBM_BENCH_SWEEP=0 skips the error-vs-time sweep (minutes) and records the throughput tables only.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-$here/../build-lbm}"
secs="${2:-3}"
out="$here/RESULTS.md"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$build/bench/lbm_bench" "$secs" | tee "$tmp/throughput.md"
sweep="${LBM_BENCH_SWEEP:-1}"
if [ "$sweep" != 0 ]; then "$build/bench/lbm_sweep" "$tmp/sweep.csv" | tee "$tmp/sweep.md"; fi
if [ ! -f "$out" ]; then
  printf '# Benchmark results\n\nAppend-only log of measured results (newest last).\n' >"$out"
fi
{
  printf '\n## lbm CPU backend (issue 3), %s\n\n' "$(date -u '+%Y-%m-%d %H:%M UTC')"
  printf -- '- machine: %s, %s cores\n' "$(lscpu | grep 'Model name' | sed 's/Model name:[ ]*//')" "$(nproc)"
  printf -- '- commit: %s (working tree may have uncommitted changes)\n' "$(git -C "$here" rev-parse --short HEAD)"
  printf -- '- OMP_NUM_THREADS=%s, OMP_WAIT_POLICY=%s; load average after the run: %s\n\n' "${OMP_NUM_THREADS:-default}" \
    "${OMP_WAIT_POLICY:-default}" "$(cut -d' ' -f1-3 /proc/loadavg)"
  cat "$tmp/throughput.md"
  if [ "$sweep" != 0 ]; then
    printf '\nError against run time:\n\n'
    cat "$tmp/sweep.md"
  fi
} >>"$out"
if [ "$sweep" != 0 ] && /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
  /usr/bin/python3 - "$tmp/sweep.csv" "$here/lbm_error_vs_time.png" <<'PY'
import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
rows = list(csv.DictReader(open(sys.argv[1])))
fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
for ax, case, unit in ((axes[0], "laplace", "% error of dp"), (axes[1], "sessile", "angle error, deg")):
    r = [x for x in rows if x["case"] == case]
    t = [float(x["seconds"]) for x in r]
    e = [max(float(x["error"]), 1e-3) for x in r]
    ax.loglog(t, e, "o-")
    for x, tt, ee in zip(r, t, e):
        ax.annotate("R=" + x["resolution"], (tt, ee))
    ax.set_xlabel("wall time, s")
    ax.set_ylabel(unit)
    ax.set_title(case)
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=110)
PY
  echo "plot: $here/lbm_error_vs_time.png"
fi
