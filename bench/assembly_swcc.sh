#!/usr/bin/env bash
# Scaled-down wet assembly on the CPU (DESIGN section 7 item 9): packing -> seeding at contacts -> walls removed
# -> wetting path -> drying path, then the SWCC, p_cap(S_r) and chi(S_r) from the results file.
# usage: bash bench/assembly_swcc.sh [BUILD_DIR] [THREADS]   (writes bench/assembly_swcc.png, prints a table)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-build}
threads=${2:-2}
out=${TMPDIR:-/tmp}/assembly_swcc.h5
rm -f "$out"
"$build/meniscus" validate "$here/assembly_swcc.json" | grep -E "lattice:|bytes total|stable"
start=$(date +%s)
"$build/meniscus" run "$here/assembly_swcc.json" -o "$out" --threads "$threads" --quiet || echo "run failed (rc $?)"
echo "wall time $(( $(date +%s) - start )) s"
/usr/bin/python3 "$here/assembly_swcc.py" "$out" "$here/assembly_swcc.png"
