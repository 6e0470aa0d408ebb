#!/usr/bin/env bash
# meniscusd on a GPU machine (called by tests/gpu/run.sh): with --gpus auto and no CPU worker it must start one
# cuda worker per device, list the card in /v1/devices, and run a job that asks for device "cuda" (the demo
# doublet, api/examples/demo.json) to success on cuda:0. Exits non-zero on any failure.
#   tests/gpu/daemon_check.sh BUNDLE_BIN REPO_ROOT
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -uo pipefail
bin=$1
root=$2
t=$(mktemp -d)
py=$(command -v python3)
"$bin/meniscusd" --listen 127.0.0.1:0 --port-file "$t/port" --data-dir "$t/data" --gpus auto --cpu-workers 0 \
  --examples-dir "$root/api/examples" --schema "$root/api/schema/job-spec.schema.json" \
  --web-dir "$root/clients/web" >"$t/daemon.log" 2>&1 &
pid=$!
for _ in $(seq 50); do [ -s "$t/port" ] && break; sleep 0.2; done
if [ ! -s "$t/port" ]; then
  echo "FAIL: meniscusd did not start"; cat "$t/daemon.log"; kill "$pid" 2>/dev/null; exit 1
fi
url="http://127.0.0.1:$(cat "$t/port")"
fail=0
curl -s "$url/v1/devices" >"$t/devices.json"
echo "/v1/devices: $(cat "$t/devices.json")"
"$py" - "$t/devices.json" <<'PY' || fail=1
import json, sys
d = json.load(open(sys.argv[1]))
cuda = [x for x in d["devices"] if x.get("kind") == "cuda"]
workers = [w["device"] for w in d["workers"]]
ok = len(cuda) >= 1 and all(w.startswith("cuda:") for w in workers) and len(workers) == len(cuda)
print("devices: %d cuda, workers %s: %s" % (len(cuda), workers, "ok" if ok else "FAIL"))
sys.exit(0 if ok else 1)
PY
sed 's/"device": "auto"/"device": "cuda"/' "$root/api/examples/demo.json" >"$t/job.json"
curl -s -X POST -H 'Content-Type: application/json' --data-binary @"$t/job.json" "$url/v1/jobs" >"$t/submit.json"
id=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1])).get("id",""))' "$t/submit.json")
if [ -z "$id" ]; then
  echo "FAIL: submit: $(cat "$t/submit.json")"; fail=1
else
  status=""
  for _ in $(seq 120); do
    curl -s "$url/v1/jobs/$id" >"$t/job-status.json"
    status=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1])).get("state",""))' "$t/job-status.json")
    case $status in succeeded | failed | cancelled) break ;; esac
    sleep 1
  done
  echo "job $id: $(cat "$t/job-status.json")"
  "$py" - "$t/job-status.json" <<'PY' || fail=1
import json, sys
j = json.load(open(sys.argv[1]))
ok = j.get("state") == "succeeded" and str(j.get("device", "")).startswith("cuda")
print("job on %s: %s: %s" % (j.get("device"), j.get("state"), "ok" if ok else "FAIL"))
sys.exit(0 if ok else 1)
PY
fi
kill "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
[ $fail = 0 ] || { echo "--- daemon log"; tail -30 "$t/daemon.log"; }
exit $fail
