#!/usr/bin/env bash
# "device": "auto" on a daemon without GPU workers (issue 8: "falls back to the CPU when none is present,
# saying so in the job"): the job runs on a CPU worker with the CPU backend and its job object carries a
# device_note saying why; a job that asked for the CPU carries none. --gpus none makes the test the same on
# a GPU machine.
source "$MSC_SOURCE_DIR/tests/server/lib.sh"
"$PY" - "$HERE/tiny_drop.json" "$WORK/auto.json" <<'PYEOF'
import json, sys
s = json.load(open(sys.argv[1]))
s["device"] = "auto"
s["protocol"] = [{"stage": "run", "steps": 40}]
json.dump(s, open(sys.argv[2], "w"))
PYEOF
start_daemon auto --gpus none
submit "$WORK/auto.json"
expect_code 201 "submit an auto job"
wait_state "$JOB" succeeded 60 || FAILS=$((FAILS + 1))
req GET "/v1/jobs/$JOB"
check "$(is "$(jget 'J["device"]')" cpu:0)" "the auto job ran on cpu:0"
check "$(is "$(jget 'J["backend"]')" cpu)" "with the CPU backend"
check "$(jget '"ok" if "auto" in J.get("device_note", "") and "no GPU" in J["device_note"] else ""')" \
  "its job object says why: $(jget 'J.get("device_note")')"
submit "$HERE/tiny_drop.json"
wait_state "$JOB" succeeded 60 || FAILS=$((FAILS + 1))
req GET "/v1/jobs/$JOB"
check "$(is "$(jget '"device_note" in J')" False)" "a job that asked for the CPU has no device_note"
stop_daemon
finish
