#!/usr/bin/env bash
# The divergence guard end to end (issue 9: "a run that still diverges is stopped at once with the reason
# and step, keeping what it recorded"). The stability report refuses every spec known to blow up, so no
# accepted spec diverges on its own; the guard is driven here through its own threshold,
# numerics.runaway_speed_lat: a relaxing drop whose spurious currents (~1e-4 cells/step) exceed a limit of
# 1e-6 trips it at the first record window, through the same stop-and-keep path a NaN or a real runaway
# takes (engine/protocol/stages.c check_divergence). Checked: meniscus run exits 1 naming the step, the
# speed and the limit, and keeps the results file with every record up to the stop; meniscusd marks the job
# failed with error kind "divergence", the step, and its records; out-of-range thresholds are refused with
# the field's JSON pointer.
source "$MSC_SOURCE_DIR/tests/server/lib.sh"
CLI=$MSC_BUILD_DIR/meniscus
[ -x "$CLI" ] || { echo "FAIL: $CLI is not built"; exit 1; }

# spec FILE LIMIT [EVERY]: the tiny drop with the guard's threshold and record window
spec() {
  "$PY" - "$HERE/tiny_drop.json" "$1" "$2" "${3:-20}" <<'PYEOF'
import json, sys
s = json.load(open(sys.argv[1]))
s["numerics"]["runaway_speed_lat"] = float(sys.argv[3])
s["record"]["every_steps"] = int(sys.argv[4])
json.dump(s, open(sys.argv[2], "w"))
PYEOF
}

# 1. the offline runner
spec "$WORK/trip.json" 1e-6 20
set +e
"$CLI" run "$WORK/trip.json" -o "$WORK/trip.h5" --quiet --threads 1 2>"$WORK/trip.err"
rc=$?
set -e
msg=$(cat "$WORK/trip.err")
check "$(is "$rc" 1)" "meniscus run of a tripped guard exits 1 (got $rc: $msg)"
check "$(grep -q 'diverged at step 20: max velocity .* cells/step exceeds 1e-06 (runaway)' "$WORK/trip.err" && echo ok)" \
  "the message names the step, the speed and the limit: $msg"
check "$(grep -q 'what was recorded so far is in' "$WORK/trip.err" && echo ok)" "the message says where the data is: $msg"
out=$("$PY" - "$WORK/trip.h5" <<'PYEOF'
import h5py, sys
with h5py.File(sys.argv[1], "r") as f:
    s = f["series"]
    steps = list(s["step"][:])
    v = s["max_velocity"][:]
    scale = __import__("json").loads(f["spec"].attrs["lattice"])["velocity_scale_si"]
    print("steps=%s last_speed_lat=%.3g" % (",".join(str(int(x)) for x in steps), v[-1] / scale))
PYEOF
) || out="unreadable: $out"
check "$(echo "$out" | grep -q '^steps=0,20 ' && echo ok)" "the results file keeps the initial record and the one at the stop ($out)"
speed=$(echo "$out" | sed -n 's/.*last_speed_lat=//p')
check "$("$PY" -c "import sys; print('ok' if float(sys.argv[1]) > 1e-6 else '')" "${speed:-0}")" \
  "the recorded speed at the stop is above the limit ($speed)"

# the default threshold lets the same drop run to its end
spec "$WORK/calm.json" 0.35 20
"$CLI" run "$WORK/calm.json" -o "$WORK/calm.h5" --quiet --threads 1 2>"$WORK/calm.err"
check "$(is "$?" 0)" "the drop runs to its end under the default threshold: $(cat "$WORK/calm.err")"

# out-of-range thresholds are refused with the field named
for bad in 0 1.5 -1; do
  spec "$WORK/bad.json" "$bad" 20
  set +e
  "$CLI" validate "$WORK/bad.json" >"$WORK/bad.out" 2>&1
  rc=$?
  set -e
  check "$([ "$rc" -ne 0 ] && grep -q '/numerics/runaway_speed_lat' "$WORK/bad.out" && echo ok)" \
    "runaway_speed_lat $bad refused naming /numerics/runaway_speed_lat (rc $rc: $(head -c 300 "$WORK/bad.out"))"
done

# 2. the daemon: the job fails with kind "divergence", the step and the records so far
start_daemon guard
submit "$WORK/trip.json"
expect_code 201 "submit the tripping spec"
wait_state "$JOB" failed 60 || FAILS=$((FAILS + 1))
req GET "/v1/jobs/$JOB"
check "$(is "$(jget 'J["error"]["kind"]')" divergence)" "job error kind is divergence"
check "$(is "$(jget 'J["error"]["step"]')" 20)" "job error names step 20"
check "$(jget '"ok" if "exceeds 1e-06 (runaway)" in J["error"]["message"] else ""')" "job error message names the limit"
check "$(is "$(jget 'J["records"]')" 2)" "the job kept its 2 records"
req GET "/v1/jobs/$JOB/result"
expect_code 200 "the results file of the diverged job can be downloaded"
submit "$WORK/bad.json"
expect_code 400 "a spec with runaway_speed_lat -1 is refused at submit"
check "$(jget '"ok" if "/numerics/runaway_speed_lat" in json.dumps(J) else ""')" "the 400 names the field"
stop_daemon
finish
