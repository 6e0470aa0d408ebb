#!/usr/bin/env bash
# The triplet examples of issue 4 to the end on the CUDA backend: api/examples/triplet-merge*.json (theta 20,
# 40, 50 deg) and triplet-cycle.json, snapshots left out so the results files stay small enough to come back
# from the device machine ($OUT/<name>.h5, series and stage ends); read them with
#   /usr/bin/python3 bench/triplet_report.py DIR
#   tests/gpu/examples.sh [BUNDLE_DIR] [EXAMPLE ...]
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
bundle=${1:-$root/.gpu}
shift || true
out=${OUT:-${TMPDIR:-/tmp}/meniscus-gpu-out}
mkdir -p "$out"
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(triplet-merge-theta20 triplet-merge-theta40 triplet-merge triplet-cycle)
# MSC_EXAMPLE_PARALLEL=1 runs them side by side (each is ~1 M cells, far from filling a GPU; the host-side
# records run on their own cores), so a short device call holds all four. MSC_EXAMPLE_FORCE=link runs them with
# numerics.interface_force "link" (docs/stability.md Owed 14: the growing speed of the default force)
one() {
  local name=$1
  python3 - "$root/api/examples/$name.json" "$out/$name.json" "${MSC_EXAMPLE_FORCE:-}" <<'PYEOF'
import json, sys
s = json.load(open(sys.argv[1]))
s.setdefault("record", {}).pop("snapshots", None)
if sys.argv[3]:
    s.setdefault("numerics", {})["interface_force"] = sys.argv[3]
json.dump(s, open(sys.argv[2], "w"), indent=1)
PYEOF
  t0=$SECONDS
  timeout "${MSC_EXAMPLE_S:-150}" "$bundle/bin/meniscus" run "$out/$name.json" -o "$out/$name.h5" --device cuda \
    2>"$out/$name.log"
  echo "$name: rc $?, $((SECONDS - t0)) s; $(tail -n 2 "$out/$name.log" | tr '\n' ' ')"
  grep -E "stage|diverged|error|checkpoint" "$out/$name.log" | grep -v '^\[' >"$out/$name.stages.txt"
  rm -f "$out/$name.json" "$out/$name.log"
}
for name in "${names[@]}"; do
  if [ "${MSC_EXAMPLE_PARALLEL:-0}" = 1 ]; then one "$name" & else one "$name"; fi
done
wait
