#!/usr/bin/env bash
# meniscusd with --slurm-partition runs a "ranks": 2 job through sbatch (server/slurm_job.c, docs/scale-out.md
# section 8) on a private single-node Slurm that this test starts from Debian's packages (slurmctld, slurmd,
# slurm-client; deploy/install-deps.sh installs them) in its work dir, as root, with AuthType=auth/none, so
# no munged and nothing outside the work dir. Checked: the job succeeds in Slurm with the records and the
# results file of the mpirun path; one that ends while the daemon is down is found succeeded by the next
# daemon; a long job is RUNNING in squeue with progress in the API, counts against --quota-jobs, is found
# again after a daemon stop (SIGTERM) and a daemon kill (SIGKILL) without a second submission, is submitted
# again with --resume after Slurm's SIGUSR1 made its ranks checkpoint and stop, and its cancel goes through
# scancel; a job still PENDING in Slurm is cancelled too; a job that Slurm forgot while the
# daemon was down (and whose run never reported its end) ends failed with the reason. Slurm is torn down on
# any exit, and the test stops itself after 200 s (MSC_SLURM_TEST_LIMIT_S), before CTest's timeout. Exit 77
# only without the Slurm packages or root (the private slurmd runs as root).
source "$MSC_SOURCE_DIR/tests/server/lib.sh"
MPI_TOOL=$MSC_BUILD_DIR/meniscus-mpi
[ -x "$MPI_TOOL" ] || { echo "SKIP: no meniscus-mpi"; exit 77; }
for b in slurmctld slurmd sbatch squeue scancel sinfo scontrol; do
  command -v "$b" >/dev/null || { echo "SKIP: Slurm not installed (no $b: apt-get install slurmctld slurmd slurm-client)"; exit 77; }
done
[ "$(id -u)" -eq 0 ] || { echo "SKIP: the private Slurm runs slurmd as root"; exit 77; }
export OMP_NUM_THREADS=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export MENISCUS_MPIRUN=$MSC_MPIEXEC MENISCUS_MPIRUN_ARGS=$MSC_MPIEXEC_EXTRA MENISCUS_MPI_TOOL=$MPI_TOOL

# ---- a private Slurm: config, state and logs under $WORK/slurm, ports picked free ----
SL=$WORK/slurm
mkdir -p "$SL/state" "$SL/spool"
read -r CTLD_PORT SLURMD_PORT < <("$PY" -c '
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*[x.getsockname()[1] for x in s])')
# at least 2 CPUs for a 2-task job on a 1-core box (config_overrides: slurmd takes the configured count)
CPUS=$(nproc)
[ "$CPUS" -ge 2 ] || CPUS=2
cat >"$SL/slurm.conf" <<EOF
ClusterName=msctest
SlurmctldHost=localhost
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/none
CredType=cred/none
StateSaveLocation=$SL/state
SlurmdSpoolDir=$SL/spool
SlurmctldPidFile=$SL/slurmctld.pid
SlurmdPidFile=$SL/slurmd.pid
SlurmctldLogFile=$SL/slurmctld.log
SlurmdLogFile=$SL/slurmd.log
SlurmdParameters=config_overrides
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
KillWait=5
MessageTimeout=5
NodeName=msc NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=$CPUS State=UNKNOWN
PartitionName=msc Nodes=msc Default=YES MaxTime=INFINITE State=UP OverSubscribe=FORCE
EOF
export SLURM_CONF=$SL/slurm.conf
CTLD_PID=""
SLURMD_PID=""
start_ctld() { # start_ctld [-c]: -c forgets every job (a cluster whose controller lost its state)
  slurmctld -D "$@" >>"$SL/slurmctld.out" 2>&1 &
  CTLD_PID=$!
}
stop_pid() { # stop_pid PID: TERM, then KILL after 5 s
  local p=$1
  [ -n "$p" ] || return 0
  kill -TERM "$p" 2>/dev/null || return 0
  for _ in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$p" 2>/dev/null || true
  wait "$p" 2>/dev/null || true
}
slurm_down() {
  # the jobs first (their slurmstepd outlives slurmd), then the daemons; any process of a job folder last
  if [ -n "$CTLD_PID" ] && kill -0 "$CTLD_PID" 2>/dev/null; then
    timeout 10 scancel --partition=msc >/dev/null 2>&1 || true
    for _ in $(seq 1 50); do
      [ -z "$(timeout 5 squeue -h -o %i 2>/dev/null)" ] && break
      sleep 0.2
    done
  fi
  stop_pid "$SLURMD_PID"
  SLURMD_PID=""
  stop_pid "$CTLD_PID"
  CTLD_PID=""
  local p
  for p in $(pgrep -f "$WORK/" 2>/dev/null || true); do
    if [ "$p" != "$$" ]; then kill -KILL "$p" 2>/dev/null || true; fi
  done
}
WATCHDOG=""
on_exit() {
  local rc=$?
  if [ -n "$WATCHDOG" ]; then
    pkill -P "$WATCHDOG" 2>/dev/null || true # its sleep
    kill "$WATCHDOG" 2>/dev/null || true
  fi
  [ "$FAILS" -gt 0 ] || [ "$rc" -ne 0 ] && for f in slurmctld.out slurmd.out; do
    echo "--- last lines of $f"
    tail -n 8 "$SL/$f" 2>/dev/null || true
  done
  slurm_down
  cleanup
}
trap on_exit EXIT
# CTest's timeout kills without a trap, which would leave slurmctld and slurmd behind: stop well before it
trap 'echo "FAIL: the test ran past its ${MSC_SLURM_TEST_LIMIT_S:-200} s"; exit 1' TERM INT
(sleep "${MSC_SLURM_TEST_LIMIT_S:-200}" && kill -TERM $$) >/dev/null 2>&1 &
WATCHDOG=$!
start_ctld -c
slurmd -D -N msc >>"$SL/slurmd.out" 2>&1 &
SLURMD_PID=$!
node_idle() { [ "$(timeout 5 sinfo -h -n msc -o %t 2>/dev/null)" = idle ]; }
for _ in $(seq 1 150); do node_idle && break; sleep 0.2; done
check "$(node_idle && echo ok)" "the private Slurm's node is idle in sinfo"
node_idle || exit 1
# squeue's state of Slurm job ID (finished jobs too, while slurmctld holds them); empty if unknown
sstate() { timeout 10 squeue -h -t all -j "$1" -o %T 2>/dev/null || true; }

SPEC=$SRC/tests/mpi/specs/laplace-drop.json
"$PY" - "$SPEC" "$WORK/two.json" "$WORK/long.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["ranks"] = 2
json.dump(s, open(sys.argv[2], "w"))
s["name"] = "slurm-long"
s["protocol"] = [{"stage": "run", "steps": 200000}]
json.dump(s, open(sys.argv[3], "w"))
PY
# a relative data dir: the batch job starts elsewhere, so its script must name every file by an absolute path
cd "$WORK"
# --quota-jobs 1: a running Slurm job counts as any running job
DARGS=(--data-dir data --cpu-workers 1 --quota-jobs 1 --checkpoint-every 0 --slurm-partition msc --slurm-poll 0.3)

# ---- 1. a 2-rank job through sbatch: the records and results of the mpirun path ----
start_daemon d "${DARGS[@]}"
submit "$WORK/two.json"
expect_code 201 "submit a 2-rank job"
J2=$JOB
wait_state "$J2" succeeded 120 || true
check "$(is "$(jget 'J["state"]')" succeeded)" "2-rank Slurm job succeeded"
check "$(is "$(jget 'J["records"]')" 5)" "5 records in the job object"
SID2=$(cat "$WORK/data/jobs/$J2/slurm.jobid" 2>/dev/null || true)
check "$([ -n "$SID2" ] && grep -q "submitted to Slurm partition msc as job $SID2 (2 tasks)" "$WORK/data/jobs/$J2/job.log" && echo ok)" \
  "submitted with sbatch, Slurm job id '$SID2' kept in slurm.jobid"
check "$(is "$(sstate "$SID2")" COMPLETED)" "Slurm job $SID2 COMPLETED"
check "$(is "$(jget 'J["device"]')" "slurm:$SID2")" "the job object's device names the Slurm job"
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
  "the Slurm job's results file equals a direct 2-rank mpirun run"

# ---- 1b. the same job, with the daemon down while it runs and ends: the next daemon takes its end ----
submit "$WORK/two.json"
expect_code 201 "submit the 2-rank job again"
JD=$JOB
wait_records "$JD" 1 120 || true
SIDD=$(cat "$WORK/data/jobs/$JD/slurm.jobid" 2>/dev/null || true)
stop_daemon KILL
for _ in $(seq 1 600); do case "$(sstate "$SIDD")" in PENDING | RUNNING | COMPLETING) sleep 0.1 ;; *) break ;; esac; done
check "$([ -n "$SIDD" ] && is "$(sstate "$SIDD")" COMPLETED)" "Slurm job '$SIDD' COMPLETED while the daemon was down"
start_daemon d "${DARGS[@]}"
wait_state "$JD" succeeded 60 || true
check "$(is "$(jget 'J["state"]') $(jget 'J["records"]')" "succeeded 5")" "the next daemon finds it succeeded, 5 records"
CODE=$(curl -s -o "$WORK/daemon2.h5" -w '%{http_code}' "$BASE/v1/jobs/$JD/result")
check "$([ "$CODE" = 200 ] && "$PY" "$SRC/tests/mpi/h5_compare.py" "$WORK/direct.h5" "$WORK/daemon2.h5" --skip spec >/dev/null && echo ok)" \
  "its results file equals the direct 2-rank run"

# ---- 2. a long job: RUNNING in squeue, progress in the API; found again after SIGTERM and SIGKILL ----
submit "$WORK/long.json"
expect_code 201 "submit a long 2-rank job"
JL=$JOB
wait_records "$JL" 2 120 || true
SIDL=$(cat "$WORK/data/jobs/$JL/slurm.jobid" 2>/dev/null || true)
check "$([ -n "$SIDL" ] && is "$(sstate "$SIDL")" RUNNING)" "long job RUNNING in squeue (Slurm job '$SIDL')"
req GET "/v1/jobs/$JL"
check "$(is "$(jget 'J["state"] == "running" and J["step"] > 0 and J["progress"] > 0')" True)" \
  "running with progress in the API"
submit "$WORK/two.json"
expect_code 429 "a second job over --quota-jobs 1 while the Slurm job runs"
for how in TERM KILL; do
  req GET "/v1/jobs/$JL"
  R0=$(jget 'J["records"]')
  stop_daemon $how
  check "$(is "$(sstate "$SIDL")" RUNNING)" "Slurm job still RUNNING after the daemon's SIG$how"
  start_daemon d "${DARGS[@]}"
  wait_records "$JL" $((R0 + 1)) 120 || true
  check "$(grep -c "following Slurm job $SIDL again" "$WORK/data/jobs/$JL/job.log" | grep -qx "$([ $how = TERM ] && echo 1 || echo 2)" && echo ok)" \
    "after SIG$how the restarted daemon follows Slurm job $SIDL again"
  req GET "/v1/jobs/$JL"
  check "$(is "$(jget 'J["state"]')" running)" "job running again after SIG$how"
  check "$(is "$(cat "$WORK/data/jobs/$JL/slurm.jobid")" "$SIDL")" "no second submission after SIG$how"
  req GET "/v1/jobs/$JL/series"
  check "$(is "$(jget '[r["seq"] for r in J["records"]] == list(range(len(J["records"]))) and len(J["records"]) >= '"$((R0 + 1))")" True)" \
    "series gap- and duplicate-free after SIG$how (>= $((R0 + 1)) records)"
done
# SIGUSR1 from Slurm to the batch shell (which is mpirun: slurm.sh execs it): the ranks write a checkpoint set
# and stop; the daemon submits the job again with --resume and the new Slurm job restores the set
timeout 10 scancel --signal=USR1 --batch "$SIDL" || true
SIDR=""
for _ in $(seq 1 300); do
  SIDR=$(cat "$WORK/data/jobs/$JL/slurm.jobid" 2>/dev/null || true)
  [ -n "$SIDR" ] && [ "$SIDR" != "$SIDL" ] && break
  sleep 0.1
done
check "$([ -n "$SIDR" ] && [ "$SIDR" != "$SIDL" ] && echo ok)" \
  "stopped with a checkpoint in Slurm: submitted again (Slurm job $SIDL, then '$SIDR')"
check "$(grep -q "Slurm job $SIDL stopped with a checkpoint" "$WORK/data/jobs/$JL/job.log" && echo ok)" \
  "the job log says Slurm job $SIDL stopped with a checkpoint"
wait_lines "$WORK/data/jobs/$JL/job.log" "restored from" 1 60 || true
req GET "/v1/jobs/$JL"
R1=$(jget 'J["records"]')
wait_records "$JL" $((R1 + 1)) 120 || true
FROM=$(sed -n 's/.*restored from .*checkpoint\.set\.g[0-9]* at step \([0-9]*\) .*/\1/p' "$WORK/data/jobs/$JL/job.log" | tail -1)
STOP=$(sed -n 's/.*checkpointed and stopped at step \([0-9]*\);.*/\1/p' "$WORK/data/jobs/$JL/job.log" | tail -1)
check "$([ "${FROM:-0}" -gt 0 ] && [ "${FROM:-0}" = "${STOP:-x}" ] && echo ok)" \
  "Slurm job $SIDR resumed the set at step ${FROM:-none} > 0 (stopped at ${STOP:-none})"
req GET "/v1/jobs/$JL/series"
check "$(is "$(jget '[r["seq"] for r in J["records"]] == list(range(len(J["records"]))) and len(J["records"]) >= '"$((R1 + 1))")" True)" \
  "series gap- and duplicate-free after the resubmission (>= $((R1 + 1)) records)"
[ -n "$SIDR" ] && SIDL=$SIDR
req POST "/v1/jobs/$JL/cancel"
check "$(case "$CODE" in 200 | 202) echo ok ;; esac)" "cancel accepted ($CODE)"
wait_state "$JL" cancelled 60 || true
check "$(is "$(jget 'J["state"]')" cancelled)" "cancelled Slurm job"
check "$(grep -q "scancel $SIDL" "$WORK/data/jobs/$JL/job.log" && echo ok)" "scancel $SIDL ran"
check "$([ -z "$(timeout 10 squeue -h -j "$SIDL" 2>&1)" ] && is "$(sstate "$SIDL")" CANCELLED)" \
  "squeue: Slurm job $SIDL no longer queued or running, state CANCELLED"
check "$(! pgrep -f "$WORK/data/jobs/$JL/spec.json" >/dev/null && echo ok)" "no rank of the cancelled job left"

# ---- 3. a job still PENDING in Slurm (its node drained) is cancelled through scancel as well ----
timeout 10 scontrol update nodename=msc state=drain reason=meniscus-test
submit "$WORK/long.json"
expect_code 201 "submit a 2-rank job to a drained node"
JP=$JOB
for _ in $(seq 1 100); do [ -s "$WORK/data/jobs/$JP/slurm.jobid" ] && break; sleep 0.1; done
SIDP=$(cat "$WORK/data/jobs/$JP/slurm.jobid" 2>/dev/null || true)
check "$([ -n "$SIDP" ] && is "$(sstate "$SIDP")" PENDING)" "Slurm job '$SIDP' PENDING on the drained node"
req GET "/v1/jobs/$JP"
check "$(is "$(jget 'J["state"]')" running)" "the daemon's job is running (its worker follows the pending Slurm job)"
req POST "/v1/jobs/$JP/cancel"
wait_state "$JP" cancelled 60 || true
check "$(is "$(jget 'J["state"]')" cancelled)" "pending Slurm job cancelled"
check "$(grep -q "scancel $SIDP" "$WORK/data/jobs/$JP/job.log" && is "$(sstate "$SIDP")" CANCELLED)" \
  "scancel $SIDP ran, state CANCELLED"
timeout 10 scontrol update nodename=msc state=resume
for _ in $(seq 1 150); do node_idle && break; sleep 0.2; done

# ---- 4. a Slurm job that Slurm forgets while the daemon is down: failed, with the reason ----
submit "$WORK/long.json"
expect_code 201 "submit a third 2-rank job"
JF=$JOB
wait_records "$JF" 1 120 || true
SIDF=$(cat "$WORK/data/jobs/$JF/slurm.jobid" 2>/dev/null || true)
stop_daemon KILL
# the job's processes die without a word (a node that crashed; scancel would let the run write its end
# line, "cancelled"), then the controller comes back without its state: the daemon has nothing to go by
# (newest first: the ranks before their mpirun, which could otherwise pass a signal on to them)
for p in $(pgrep -f "$WORK/data/jobs/$JF/" | sort -rn || true); do kill -KILL "$p" 2>/dev/null || true; done
for _ in $(seq 1 100); do case "$(sstate "$SIDF")" in RUNNING | COMPLETING) sleep 0.1 ;; *) break ;; esac; done
check "$(! grep -q '"event":"end"' "$WORK/data/jobs/$JF/events.ndjson" && echo ok)" "the killed run wrote no end line"
stop_pid "$CTLD_PID"
start_ctld -c # a controller that lost its state: the job id is unknown to squeue
for _ in $(seq 1 100); do timeout 5 squeue -h >/dev/null 2>&1 && break; sleep 0.2; done
start_daemon d "${DARGS[@]}"
wait_state "$JF" failed 60 || true
check "$(is "$(jget 'J["state"]')" failed)" "job whose Slurm job is gone: failed"
check "$(jget 'J["error"]["message"]' | grep -q "Slurm job $SIDF is no longer known to Slurm" && echo ok)" \
  "the error says the Slurm job is gone: $(jget 'J["error"]["message"]')"
stop_daemon

# ---- 5. sbatch refuses (a partition this cluster does not have): failed, with sbatch's message ----
start_daemon d --data-dir data --cpu-workers 1 --checkpoint-every 0 --slurm-partition nosuch --slurm-poll 0.3
submit "$WORK/two.json"
JN=$JOB
wait_state "$JN" failed 60 || true
check "$(jget 'J["error"]["message"]' | grep -q "sbatch failed: .*nvalid partition" && echo ok)" \
  "a refused submission fails the job with sbatch's message: $(jget 'J["error"]["message"]')"
stop_daemon
finish
