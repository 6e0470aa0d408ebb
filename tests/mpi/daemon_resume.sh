#!/usr/bin/env bash
# A "ranks": 2 job survives a daemon stop (server/mpi_job.c, docs/scale-out.md sections 7 and 8): meniscusd
# runs it with --checkpoint (a set every second, so generations are switched and the old ones removed), gets
# SIGTERM mid-run, sends SIGUSR1 to mpirun, the ranks write a set and stop (exit 4), and the job is left
# queued to resume; the next daemon resumes it with --resume from that set (the engine's "restored from ...
# at step N", N > 0), and it ends with the series of an uninterrupted run (seq 0..n-1, n equal) and the
# results file of a direct uninterrupted 2-rank run, bit for bit. Exit 77 without meniscus-mpi.
source "$MSC_SOURCE_DIR/tests/server/lib.sh"
MPI_TOOL=$MSC_BUILD_DIR/meniscus-mpi
[ -x "$MPI_TOOL" ] || { echo "SKIP: no meniscus-mpi"; exit 77; }
export OMP_NUM_THREADS=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export MENISCUS_MPIRUN=$MSC_MPIEXEC MENISCUS_MPIRUN_ARGS=$MSC_MPIEXEC_EXTRA MENISCUS_MPI_TOOL=$MPI_TOOL
"$PY" - "$SRC/tests/mpi/specs/checkpoint.json" "$WORK/two.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["ranks"] = 2
# 1680 steps, 169 records: about 6 s on an idle 2-core box, so the daemon stop (about 1 s in, once the first
# generation of checkpoints exists) lands while the job runs; with 240 steps (1.4 s) an idle CI machine
# finished the job before the stop reached it
s["protocol"][-1]["steps"] = 1500
json.dump(s, open(sys.argv[2], "w"))
PY

start_daemon d1 --data-dir "$WORK/data" --cpu-workers 1 --checkpoint-every 1
submit "$WORK/two.json"
expect_code 201 "submit a 2-rank job"
J=$JOB
JD=$WORK/data/jobs/$J
MAN=$JD/checkpoint.set
# mid-run (17 of 43 records), after at least one periodic set, so the stop's set is a later generation
wait_records "$J" 17 120 || true
for _ in $(seq 100); do
  [ "$(awk '$1 == "generation" {print $2}' "$MAN" 2>/dev/null)" != "" ] && break
  sleep 0.1
done
stop_daemon TERM
check "$(is "$DRC" 0)" "the daemon stopped cleanly (exit $DRC)"
grep -q "asked the ranks for a checkpoint (SIGUSR1" "$JD/job.log" && r=ok || r=""
check "$r" "the daemon asked mpirun for a checkpoint"
STOP_STEP=$(sed -n 's/.*checkpointed and stopped at step \([0-9]*\); queued to resume.*/\1/p' "$JD/job.log" | tail -1)
check "$([ "${STOP_STEP:-0}" -gt 0 ] && echo ok)" "the job was checkpointed and queued at step ${STOP_STEP:-none} > 0"
check "$(is "$(jget 'J["state"]' "$JD/state.json")" queued)" "the stopped job is queued"
# one complete set: the manifest names a file per rank, and no file of another generation is left
check "$(grep -qx "ranks 2" "$MAN" 2>/dev/null && echo ok)" "the manifest names a 2-rank set"
GEN=$(awk '$1 == "generation" {print $2}' "$MAN" 2>/dev/null)
check "$([ "${GEN:-0}" -gt 0 ] && echo ok)" "more than one generation was written (generation ${GEN:-none})"
for k in 0 1; do
  name=$(awk -v k=$k '$1 == "rank" && $2 == k {print $3}' "$MAN" 2>/dev/null)
  check "$([ -n "$name" ] && [ -f "$JD/$name" ] && echo ok)" "rank $k's file of the set ($name)"
done
check "$(is "$(find "$JD" -name 'checkpoint.set.g*' ! -name "checkpoint.set.g$GEN" ! -name "checkpoint.set.g$GEN.rank1" | wc -l)" 0)" \
  "no file of an older or unfinished generation left"

start_daemon d2 --data-dir "$WORK/data" --cpu-workers 1 --checkpoint-every 1
wait_state "$J" succeeded 120 || true
check "$(is "$(jget 'J["state"]')" succeeded)" "the resumed 2-rank job succeeded"
N_JOB=$(jget 'J["records"]')
N_STAGES=$(jget 'len(J["stages"])')
grep -q "resuming on" "$JD/job.log" && r=ok || r=""
check "$r" "the second daemon resumed the job"
FROM=$(sed -n 's/.*restored from .*checkpoint\.set\.g[0-9]* at step \([0-9]*\) .*/\1/p' "$JD/job.log" | tail -1)
check "$([ "${FROM:-0}" -gt 0 ] && [ "${FROM:-0}" = "${STOP_STEP:-x}" ] && echo ok)" \
  "the ranks restored the set at step ${FROM:-none} (stopped at ${STOP_STEP:-none})"
req GET "/v1/jobs/$J/series"
expect_code 200 "series"
check "$(is "$(jget '[r["seq"] for r in J["records"]] == list(range(len(J["records"])))')" True)" \
  "the series is seq 0..n-1, no gap, no duplicate"
N_SERIES=$(jget 'len(J["records"])')
CODE=$(curl -s -o "$WORK/daemon.h5" -w '%{http_code}' "$BASE/v1/jobs/$J/result")
expect_code 200 "result"
stop_daemon

# the same spec uninterrupted, straight through mpiexec
# shellcheck disable=SC2086
"$MSC_MPIEXEC" -n 2 $MSC_MPIEXEC_EXTRA "$MPI_TOOL" "$WORK/two.json" -o "$WORK/direct.h5" --quiet
N_DIRECT=$("$PY" -c "import h5py,sys; print(h5py.File(sys.argv[1],'r')['/series/step'].shape[0])" "$WORK/direct.h5")
N_DIRECT_STAGES=$("$PY" -c "import h5py,sys; print(h5py.File(sys.argv[1],'r')['/stages/step'].shape[0])" "$WORK/direct.h5")
check "$([ "$N_SERIES" = "$N_DIRECT" ] && [ "$N_JOB" = "$N_DIRECT" ] && echo ok)" \
  "the series has the uninterrupted run's $N_DIRECT records (series $N_SERIES, job $N_JOB)"
check "$(is "$N_STAGES" "$N_DIRECT_STAGES")" "the job has the uninterrupted run's $N_DIRECT_STAGES stage ends ($N_STAGES)"
check "$("$PY" "$SRC/tests/mpi/h5_compare.py" "$WORK/direct.h5" "$WORK/daemon.h5" --skip spec >/dev/null && echo ok)" \
  "the resumed job's results file equals an uninterrupted 2-rank run"
finish
