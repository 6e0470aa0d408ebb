#!/usr/bin/env bash
# Checkpoints over ranks (docs/scale-out.md section 7), as tests/physics/run_cli.sh does for one rank: for N in
# 2 and 4, `meniscus-mpi --checkpoint` stopped by a signal to mpiexec (every rank writes its file at the end
# of the window, then rank 0 the manifest that names the set) and resumed with --resume, with a torn file of
# a further generation beside the set, gives the results file of an uninterrupted N-rank run bit for bit
# (every dataset but the wall-clock MLUPS); a resume on another rank count is refused with a message and
# leaves the results file alone. The signal is SIGUSR1, which mpiexec forwards and nothing else (after a
# forwarded SIGTERM Open MPI kills the ranks within odls_base_sigkill_timeout = 1 s, maybe before the window
# ends). Exit 77 (skipped) without meniscus-mpi.
#   ranks_checkpoint.sh SPEC.json
set -euo pipefail
spec=$1
mpi=$MSC_BUILD_DIR/meniscus-mpi
py=${MSC_PYTHON:-/usr/bin/python3}
[ -x "$mpi" ] || { echo "no meniscus-mpi in $MSC_BUILD_DIR: skipped"; exit 77; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
records() { "$py" -c "import h5py,sys; print(h5py.File(sys.argv[1],'r')['/series/step'].shape[0])" "$1" 2>/dev/null || echo 0; }
for np in 2 4; do
  sig=USR1
  # shellcheck disable=SC2086
  "$MSC_MPIEXEC" -n "$np" $MSC_MPIEXEC_EXTRA "$mpi" "$spec" -o "$work/full$np.h5" --quiet
  # shellcheck disable=SC2086
  "$MSC_MPIEXEC" -n "$np" $MSC_MPIEXEC_EXTRA "$mpi" "$spec" -o "$work/parts$np.h5" \
    --checkpoint "$work/ck$np.h5" --checkpoint-every 1e9 2> "$work/stopped$np.log" &
  pid=$!
  for _ in $(seq 600); do
    [ -f "$work/parts$np.h5" ] && [ "$(records "$work/parts$np.h5")" -ge 8 ] && break
    sleep 0.1
  done
  kill -$sig $pid
  set +e
  wait $pid
  rc=$?
  set -e
  grep -q "run suspended" "$work/stopped$np.log" || { cat "$work/stopped$np.log"; echo "np $np: not suspended by SIG$sig (exit $rc)"; exit 1; }
  # the manifest names one file per rank, each present (engine/mpi/checkpoint_set.h)
  man=$work/ck$np.h5
  head -1 "$man" 2>/dev/null | grep -q "^meniscus-checkpoint-set 1$" || { cat "$work/stopped$np.log"; echo "np $np: no manifest after SIGUSR1 (exit $rc)"; exit 1; }
  grep -qx "ranks $np" "$man" || { cat "$man"; echo "np $np: the manifest does not say $np ranks"; exit 1; }
  for ((k = 0; k < np; k++)); do
    name=$(awk -v k=$k '$1 == "rank" && $2 == k {print $3}' "$man")
    if [ -z "$name" ] || [ ! -f "$work/$name" ]; then cat "$man"; echo "np $np: no checkpoint of rank $k"; exit 1; fi
  done
  # a stop while rank 0 had written its file of the next set and the others not yet: that file (torn here)
  # is not named by the manifest, so the resume reads the complete set and removes it
  gen=$(awk '$1 == "generation" {print $2}' "$man")
  echo torn > "$man.g$((gen + 1))"
  n_at_stop=$(records "$work/parts$np.h5")
  # shellcheck disable=SC2086
  "$MSC_MPIEXEC" -n "$np" $MSC_MPIEXEC_EXTRA "$mpi" "$spec" -o "$work/parts$np.h5" --quiet \
    --checkpoint "$work/ck$np.h5" --resume
  [ ! -e "$man.g$((gen + 1))" ] || { echo "np $np: the resume left the next generation's torn file"; exit 1; }
  echo "np $np: stopped by SIG$sig (exit $rc) after $n_at_stop records, resumed from generation $gen"
  "$py" "$MSC_SOURCE_DIR/tests/mpi/h5_compare.py" "$work/full$np.h5" "$work/parts$np.h5"
done
# the set of 2 ranks on 4: refused, the results file untouched
cp "$work/parts2.h5" "$work/before.h5"
set +e
# shellcheck disable=SC2086
"$MSC_MPIEXEC" -n 4 $MSC_MPIEXEC_EXTRA "$mpi" "$spec" -o "$work/parts2.h5" --quiet \
  --checkpoint "$work/ck2.h5" --resume 2> "$work/refused.log"
rc=$?
set -e
cat "$work/refused.log"
[ $rc -ne 0 ] || { echo "a 2-rank checkpoint set was resumed on 4 ranks"; exit 1; }
grep -q "rank count" "$work/refused.log" || { echo "the refusal does not say why"; exit 1; }
cmp -s "$work/before.h5" "$work/parts2.h5" || { echo "the refused resume changed the results file"; exit 1; }
echo "a 2-rank checkpoint set is refused on 4 ranks"
