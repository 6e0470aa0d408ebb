#!/usr/bin/env bash
# meniscusd runs a spec with "ranks": 2 as an MPI job (server/mpi_job.c, docs/scale-out.md section 8):
# the job succeeds, its records reach the job object and the series endpoint, its results file is the one a
# direct `mpiexec -n 2 meniscus-mpi` run writes (bit for bit); a long 2-rank job checkpointed by a daemon stop
# whose set lost a rank's file starts over with the reason in its log, and, cancelled, ends cancelled with its
# mpirun gone. Exit 77 without meniscus-mpi.
source "$MSC_SOURCE_DIR/tests/server/lib.sh"
MPI_TOOL=$MSC_BUILD_DIR/meniscus-mpi
[ -x "$MPI_TOOL" ] || { echo "SKIP: no meniscus-mpi"; exit 77; }
export OMP_NUM_THREADS=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export MENISCUS_MPIRUN=$MSC_MPIEXEC MENISCUS_MPIRUN_ARGS=$MSC_MPIEXEC_EXTRA MENISCUS_MPI_TOOL=$MPI_TOOL
SPEC=$SRC/tests/mpi/specs/laplace-drop.json
"$PY" - "$SPEC" "$WORK/two.json" "$WORK/long.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["ranks"] = 2
json.dump(s, open(sys.argv[2], "w"))
s["name"] = "mpi-long"
s["protocol"] = [{"stage": "run", "steps": 200000}]
json.dump(s, open(sys.argv[3], "w"))
PY

start_daemon d --data-dir "$WORK/data" --cpu-workers 1 --checkpoint-every 0
submit "$WORK/two.json"
expect_code 201 "submit a 2-rank job"
J2=$JOB
wait_state "$J2" succeeded 240 || true
check "$(is "$(jget 'J["state"]')" succeeded)" "2-rank job succeeded"
check "$(is "$(jget 'J["records"]')" 5)" "5 records in the job object"
req GET "/v1/jobs/$J2/series"
expect_code 200 "series"
check "$(is "$(jget '[r["seq"] for r in J["records"]] == list(range(5)) and all("saturation" in r for r in J["records"])')" True)" \
  "series has seq 0..4 with the record keys"
CODE=$(curl -s -o "$WORK/daemon.h5" -w '%{http_code}' "$BASE/v1/jobs/$J2/result")
expect_code 200 "result"
# shellcheck disable=SC2086
"$MSC_MPIEXEC" -n 2 $MSC_MPIEXEC_EXTRA "$MPI_TOOL" "$WORK/two.json" -o "$WORK/direct.h5" --quiet
# /spec is the spec text as each run was given it (the daemon stores the submitted body): not compared
check "$("$PY" "$SRC/tests/mpi/h5_compare.py" "$WORK/direct.h5" "$WORK/daemon.h5" --skip spec >/dev/null && echo ok)" \
  "the daemon's results file equals a direct 2-rank run"

submit "$WORK/long.json"
expect_code 201 "submit a long 2-rank job"
JL=$JOB
wait_records "$JL" 2 120 || true
# a daemon stop checkpoints it (SIGUSR1 to mpirun); with a rank's file of the set gone, the next daemon starts
# it over from step 0 and its log says why (as for a local job with an unusable checkpoint)
stop_daemon TERM
MAN=$WORK/data/jobs/$JL/checkpoint.set
R1=$(awk '$1 == "rank" && $2 == 1 {print $3}' "$MAN" 2>/dev/null)
check "$([ -n "$R1" ] && [ -f "$WORK/data/jobs/$JL/$R1" ] && echo ok)" "the stop left a 2-rank checkpoint set"
rm -f "$WORK/data/jobs/$JL/$R1"
start_daemon d --data-dir "$WORK/data" --cpu-workers 1 --checkpoint-every 0
wait_records "$JL" 2 120 || true
check "$(grep -q "the checkpoint cannot be resumed (rank 1's checkpoint .*), from the start" "$WORK/data/jobs/$JL/job.log" && echo ok)" \
  "a set without rank 1's file: started over, and the job log says why"
check "$(! grep -q "restored from" "$WORK/data/jobs/$JL/job.log" && echo ok)" "no rank restored the incomplete set"
check "$([ ! -e "$MAN" ] && echo ok)" "the incomplete set was removed"
req POST "/v1/jobs/$JL/cancel"
check "$(case "$CODE" in 200 | 202) echo ok ;; esac)" "cancel accepted ($CODE)"
wait_state "$JL" cancelled 60 || true
check "$(is "$(jget 'J["state"]')" cancelled)" "cancelled 2-rank job"
check "$([ ! -e "$WORK/data/jobs/$JL/mpirun.pid" ] && echo ok)" "mpirun gone (no pid file)"
check "$(! pgrep -f "$WORK/data/jobs/$JL/spec.json" >/dev/null && echo ok)" "no rank of the cancelled job left"
stop_daemon
finish
