#!/usr/bin/env bash
# CPU wall time per step of `meniscus-mpi` over 1, 2 and 4 ranks (docs/scale-out.md section 9):
#   bench/mpi_bench.sh BUILD_DIR [SPEC.json] [LABEL]
# One OpenMP thread per rank. The time per step is cells / MLUPS of the run's records (the protocol's own
# timing of each window's steps, which leaves out setup, records and snapshots), median over the records
# after the first; the halo is what `meniscus validate` plans for the spec with "ranks": N (the bytes a rank
# receives per step, equal to what the backend sends: tests/mpi/backend_test.c). Prints one table row per
# rank count.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -euo pipefail
build=$1
spec=${2:-$(dirname "$0")/mpi_bench.json}
label=${3:-$(basename "$build")}
py=${MSC_PYTHON:-/usr/bin/python3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
printf "%-14s %5s %12s %12s %14s\n" build ranks "ms/step" "MLUPS" "halo B/step"
for np in 1 2 4; do
  mpiexec -n "$np" --oversubscribe "$build/meniscus-mpi" "$spec" -o "$work/r$np.h5" --quiet
  "$py" - "$work/r$np.h5" > "$work/t" <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
m = f["/series/mlups"][1:]
n = float(np.prod(f["/spec"].attrs["grid"]))
med = float(np.median(m))
print("%.3f %.2f" % (n / med * 1e-3, med))
PY
  read -r ms mlups < "$work/t"
  halo=0
  if [ "$np" -gt 1 ]; then
    "$py" -c "import json,sys; s=json.load(open(sys.argv[1])); s['ranks']=int(sys.argv[2]); json.dump(s,open(sys.argv[3],'w'))" \
      "$spec" "$np" "$work/s$np.json"
    halo=$("$build/meniscus" validate "$work/s$np.json" | sed -n 's/.*halo up to \([^,]*\/step\).*/\1/p' | head -1)
  fi
  printf "%-14s %5d %12s %12s %14s\n" "$label" "$np" "$ms" "$mlups" "$halo"
done
