#!/usr/bin/env bash
# Restart recovery: kill -9 of the daemon mid-run, restart, the job resumes from its checkpoint and finishes
# with a complete series (seq 0..N-1, no gap, no duplicate, in the API, series.ndjson and the HDF5 file);
# queued jobs stay queued across restarts; SIGTERM checkpoints the running job and exits within the bound,
# and the job resumes on the next start.
source "$(dirname "$0")/lib.sh"
N=51 # medium_drop: 8000 steps, a record every 160 (long enough to checkpoint, every 0.1 s, before it ends)
D=(--data-dir "$WORK/data" --checkpoint-every 0.1)

series_ok() { # series_ok ID: the API series is exactly 0..N-1
  req GET "/v1/jobs/$1/series"
  jget '"ok" if [r["seq"] for r in J["records"]] == list(range('$N')) else [r["seq"] for r in J["records"]]'
}
file_ok() { # file_ok ID: series.ndjson is exactly 0..N-1
  "$PY" - "$WORK/data/jobs/$1/series.ndjson" "$N" <<'PYEOF'
import json, sys
seqs = [json.loads(l)["seq"] for l in open(sys.argv[1])]
print("ok" if seqs == list(range(int(sys.argv[2]))) else seqs)
PYEOF
}
h5_ok() { # h5_ok ID: the HDF5 series has N records with strictly increasing steps (skipped without h5py)
  "$PY" - "$WORK/data/jobs/$1/result.h5" "$N" <<'PYEOF'
import sys
try:
    import h5py
except ImportError:
    print("ok"); sys.exit(0)
with h5py.File(sys.argv[1], "r") as f:
    step = list(f["series/step"][:])
ok = len(step) == int(sys.argv[2]) and all(b > a for a, b in zip(step, step[1:]))
print("ok" if ok else f"steps {step}")
PYEOF
}

# ---- kill -9 mid-run ----
start_daemon d1 "${D[@]}" --cpu-workers 1
submit "$HERE/medium_drop.json"
M1=$JOB
submit "$HERE/tiny_dry.json"
T2=$JOB
wait_records "$M1" 8 90
for _ in $(seq 1 100); do [ -s "$WORK/data/jobs/$M1/checkpoint.h5" ] && break; sleep 0.1; done
check "$([ -s "$WORK/data/jobs/$M1/checkpoint.h5" ] && echo ok)" "a checkpoint exists before the kill"
stop_daemon KILL
check "$(is "$(jget 'J["state"]' "$WORK/data/jobs/$M1/state.json")" running)" "state.json says running after kill -9"
kept=$(wc -l <"$WORK/data/jobs/$M1/series.ndjson")

# restart without workers: nothing runs, everything is still there and queued
start_daemon d2 "${D[@]}" --cpu-workers 0
req GET "/v1/jobs/$M1"
check "$(is "$(jget 'J["state"]')" queued)" "interrupted job is queued again"
check "$([ "$(jget 'J["records"]')" -ge 8 ] && echo ok)" "its records were reloaded ($(jget 'J["records"]'), file had $kept)"
req GET "/v1/jobs/$T2"
check "$(is "$(jget 'J["state"]')" queued)" "queued job stays queued"
stop_daemon TERM
check "$(is "$DRC" 0)" "clean exit of the idle daemon"

# restart with a worker: the job resumes and completes with a complete series
start_daemon d3 "${D[@]}" --cpu-workers 1
wait_state "$M1" succeeded 400
check "$(grep -q "job=$M1: resuming" "$WORK/d3.log" && echo ok)" "the job resumed from its checkpoint"
check "$(is "$(series_ok "$M1")" ok)" "API series 0..$((N - 1)) after kill -9 ($(series_ok "$M1"))"
check "$(is "$(file_ok "$M1")" ok)" "series.ndjson 0..$((N - 1)) ($(file_ok "$M1"))"
check "$(is "$(h5_ok "$M1")" ok)" "HDF5 series complete ($(h5_ok "$M1"))"
curl -sN "$BASE/v1/jobs/$M1/events?format=ndjson" >"$WORK/nd"
check "$("$PY" "$HERE/check_stream.py" ndjson "$WORK/nd" --expect-total $N --finished >/dev/null && echo ok)" \
  "the event stream of the resumed job has every record once"
wait_state "$T2" succeeded 60

# ---- SIGTERM: checkpoint and stop within the bound ----
submit "$HERE/medium_drop.json"
M3=$JOB
wait_records "$M3" 5 90
t0=$(date +%s.%N)
stop_daemon TERM
t1=$(date +%s.%N)
check "$(is "$DRC" 0)" "SIGTERM: exit status 0"
check "$("$PY" -c "print('ok' if $t1 - $t0 < 12 else 'slow: %.1f s' % ($t1 - $t0))")" "SIGTERM: exit within the bound"
check "$(is "$(jget 'J["state"]' "$WORK/data/jobs/$M3/state.json")" queued)" "SIGTERM: job queued for resume"
check "$(is "$(jget 'J["internal"]["resume"]' "$WORK/data/jobs/$M3/state.json")" True)" "SIGTERM: resume flag"
check "$(grep -q "job=$M3: checkpointed and stopped" "$WORK/d3.log" && echo ok)" "SIGTERM: job checkpointed"
start_daemon d4 "${D[@]}" --cpu-workers 1
wait_state "$M3" succeeded 400
check "$(is "$(series_ok "$M3")" ok)" "series complete after SIGTERM + restart ($(series_ok "$M3"))"
check "$(is "$(file_ok "$M3")" ok)" "series.ndjson complete after SIGTERM + restart"
check "$(is "$(h5_ok "$M3")" ok)" "HDF5 complete after SIGTERM + restart"

# ---- a checkpoint this version cannot resume (damaged, or an older daemon's layout): start over ----
submit "$HERE/medium_drop.json"
M4=$JOB
wait_records "$M4" 5 90
stop_daemon TERM
check "$(is "$(jget 'J["state"]' "$WORK/data/jobs/$M4/state.json")" queued)" "second SIGTERM: job queued for resume"
printf 'not a checkpoint\n' >"$WORK/data/jobs/$M4/checkpoint.h5"
start_daemon d5 "${D[@]}" --cpu-workers 1
wait_state "$M4" succeeded 400
check "$(grep -q "job=$M4: starting on .*the checkpoint cannot be resumed" "$WORK/d5.log" && echo ok)" \
  "an unusable checkpoint: the job starts over (log says why)"
check "$(is "$(series_ok "$M4")" ok)" "series complete after starting over ($(series_ok "$M4"))"
check "$(is "$(file_ok "$M4")" ok)" "series.ndjson complete after starting over"
check "$(is "$(h5_ok "$M4")" ok)" "HDF5 complete after starting over"
stop_daemon TERM
finish
