#!/usr/bin/env bash
# docs/stability.md Owed 14 on a GPU: the equilibrated doublet bridge of bench/stability_long/long_run_bridge_100000
# run 1e5 steps after equilibrium at several resolutions, with the default interface force ("standard") and
# with "link", all side by side on one card (each is far from filling it). Results: $OUT/<case>.h5 (series and
# grain forces, no snapshots); read them with
#   /usr/bin/python3 bench/long_bridge_report.py DIR
#   bench/long_bridge_gpu.sh [BUNDLE_DIR]
#   MSC_LONG_CPR     cells per radius, default "5 10 20"
#   MSC_LONG_FORCES  default "standard link"
#   MSC_LONG_STEPS   steps after equilibrium, default 100000
#   MSC_LONG_S       time limit per run in seconds, default 500
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bundle=${1:-$root/.gpu}
out=${OUT:-${TMPDIR:-/tmp}/meniscus-gpu-out}
mkdir -p "$out"
one() {
  local cpr=$1 force=$2 name="long-bridge-r$1-$2"
  python3 - "$root/bench/stability_long/long_run_bridge_100000/spec.json" "$out/$name.json" "$cpr" "$force" \
    "${MSC_LONG_STEPS:-100000}" <<'PYEOF'
import json, sys
s = json.load(open(sys.argv[1]))
cpr, force, steps = int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
n = s["numerics"]
n["cells_per_radius"] = cpr
n["interface_force"] = force
# a tighter equilibrium than the CI case (Owed 14: the stage drift check failed on the early settling), with
# room for the slower relaxation of finer lattices (diffusive: ~ cpr^2)
n["equilibrium_tolerance"] = 4e-4
n["max_steps_per_stage"] = 15000 * max(1, (cpr // 5) ** 2)
s["protocol"][1]["steps"] = steps
s["record"] = {"every_steps": max(250, steps // 400)}
json.dump(s, open(sys.argv[2], "w"), indent=1)
PYEOF
  local t0=$SECONDS
  timeout "${MSC_LONG_S:-500}" "$bundle/bin/meniscus" run "$out/$name.json" -o "$out/$name.h5" --device cuda \
    2>"$out/$name.log"
  echo "$name: rc $?, $((SECONDS - t0)) s; $(tail -n 2 "$out/$name.log" | tr '\n' ' ')"
  grep -E "stage|diverged|error" "$out/$name.log" | grep -v '^\[' >"$out/$name.stages.txt"
  rm -f "$out/$name.log"
}
for cpr in ${MSC_LONG_CPR:-5 10 20}; do
  for force in ${MSC_LONG_FORCES:-standard link}; do
    one "$cpr" "$force" &
  done
done
wait
