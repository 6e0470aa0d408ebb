#!/usr/bin/env bash
# One job over 1, 2 and 4 ranks gives the results file of one rank (docs/scale-out.md section 9):
#   ranks_identical.sh SPEC.json [h5_compare options]
# The reference is `meniscus run`; each `mpiexec -n N meniscus-mpi` file must hold the same datasets, with
# every value identical except the columns the caller names with --sums (force sums over boundary links, added
# in rank order), which must agree within the caller's --rel bound. Exit 77 (skipped) without meniscus-mpi.
# MSC_RANKS_GATHER_ONLY_TOO=1: on 2 and 4 ranks also run with MSC_MPI_DEM_GATHER_ONLY (the DEM state gathered
# every sub-step, no ghost copies), which must give the same file bit for bit.
set -euo pipefail
spec=$1
shift
cli=$MSC_BUILD_DIR/meniscus
mpi=$MSC_BUILD_DIR/meniscus-mpi
py=${MSC_PYTHON:-/usr/bin/python3}
[ -x "$mpi" ] || { echo "no meniscus-mpi in $MSC_BUILD_DIR: skipped"; exit 77; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
"$cli" run "$spec" -o "$work/ref.h5" --quiet
status=0
for np in 1 2 4; do
  # shellcheck disable=SC2086
  "$MSC_MPIEXEC" -n "$np" $MSC_MPIEXEC_EXTRA "$mpi" "$spec" -o "$work/np$np.h5" --quiet
  "$py" "$MSC_SOURCE_DIR/tests/mpi/h5_compare.py" "$work/ref.h5" "$work/np$np.h5" "$@" || status=1
  if [ "${MSC_RANKS_GATHER_ONLY_TOO:-0}" = 1 ] && [ "$np" -gt 1 ]; then
    # shellcheck disable=SC2086
    MSC_MPI_DEM_GATHER_ONLY=1 "$MSC_MPIEXEC" -n "$np" $MSC_MPIEXEC_EXTRA -x MSC_MPI_DEM_GATHER_ONLY "$mpi" \
      "$spec" -o "$work/gather$np.h5" --quiet
    "$py" "$MSC_SOURCE_DIR/tests/mpi/h5_compare.py" "$work/gather$np.h5" "$work/np$np.h5" || status=1
  fi
done
exit $status
