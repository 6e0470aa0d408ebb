#!/usr/bin/env bash
# The whole life of a tiny job through real HTTP: submit (201 + Location, on disk before the reply), get,
# SSE and NDJSON streams with every record in order, a dropped SSE connection resumed with Last-Event-ID,
# series (JSON, CSV, fields, max_points, since, long-poll), result with Range (206/416), idempotent resubmit,
# list with filters and cursor pages, cancel (keeps data), delete rules (409 while not finished, then 204).
source "$(dirname "$0")/lib.sh"
CHECK="$PY $HERE/check_stream.py"
start_daemon d --data-dir "$WORK/data" --cpu-workers 1 --checkpoint-every 0
# the tiny drop, run long enough (21 records over 20000 steps: 3 s on an idle machine, 64-85 s under ASan, so
# the waits below allow 200 s) that the streams
# below connect while it is still running, however fast the kernels get
"$PY" - "$HERE/tiny_drop.json" "$WORK/drop.json" <<'PYEOF'
import json, sys
s = json.load(open(sys.argv[1]))
s["protocol"] = [{"stage": "run", "steps": 20000}]
s["record"] = {"every_steps": 1000}
json.dump(s, open(sys.argv[2], "w"), indent=1)
PYEOF

# dry run: the report of a submit, nothing stored, no job made; bad values and unstable scenes as for a submit
req POST "/v1/jobs?dry_run=1" --data-binary "@$HERE/tiny_drop.json"
expect_code 200 "dry run"
check "$(is "$(jget '"ok" if J["dry_run"] is True and J["accepted"] is True and "id" not in J and J["cells"] > 0 and "plan" in J and "stability" in J else "bad"')" ok)" \
  "dry run reports plan and stability, no id"
check "$([ -z "$(ls -A "$WORK/data/jobs" 2>/dev/null)" ] && echo ok)" "dry run stored nothing"
req POST "/v1/jobs?dry_run=maybe" --data-binary "@$HERE/tiny_drop.json"
expect_code 400 "dry_run=maybe"
sed 's/"dx": 6.25e-05/"dx": 0.00025/' "$WORK/drop.json" >"$WORK/coarse.json"
req POST "/v1/jobs?dry_run=true" --data-binary "@$WORK/coarse.json"
expect_code 422 "dry run of an unstable scene"
req GET /v1/jobs
check "$(is "$(jget 'len(J["jobs"])')" 0)" "no job after dry runs"

submit "$WORK/drop.json" -H 'Idempotency-Key: tiny-1'
expect_code 201 "submit"
loc=$(header Location)
check "$(is "$loc" "/v1/jobs/$JOB")" "Location header ($loc)"
check "$(echo "$JOB" | grep -Eq '^[0-9a-f]{16}$' && echo ok)" "random 16-hex id ($JOB)"
check "$([ -s "$WORK/data/jobs/$JOB/spec.json" ] && [ -s "$WORK/data/jobs/$JOB/state.json" ] && echo ok)" \
  "job folder on disk after 201"
check "$(is "$(jget '"ok" if all(k in J for k in ["id","state","owner","created_at","progress","stage","eta_s","error","plan","stability","device","mlups","step"]) else "missing"')" ok)" \
  "job object fields"
check "$(is "$(jget 'J["owner"]')" local)" "owner local without tokens"

# idempotent resubmit: same key + same body = same job; same key + other body = 409
submit "$WORK/drop.json" -H 'Idempotency-Key: tiny-1'
expect_code 200 "idempotent resubmit"
check "$(is "$(jget 'J["id"]')" "$(basename "$loc")")" "same job id on resubmit"
JOB=$(basename "$loc")
req POST /v1/jobs --data-binary "@$HERE/tiny_dry.json" -H 'Idempotency-Key: tiny-1'
expect_code 409 "same key, different body"

# SSE: first part, then drop the connection
curl -sN "$BASE/v1/jobs/$JOB/events" >"$WORK/sse1" &
ssepid=$!
wait_lines "$WORK/sse1" '^id: ' 2 60 || true
kill $ssepid 2>/dev/null || true
wait $ssepid 2>/dev/null || true
last=$(grep '^id: ' "$WORK/sse1" | tail -1 | cut -d' ' -f2)
check "$([ -n "$last" ] && echo ok)" "SSE delivered records before the drop"
# NDJSON from the start, concurrently with the resumed SSE
curl -sN -H 'Accept: application/x-ndjson' "$BASE/v1/jobs/$JOB/events" >"$WORK/nd" &
ndpid=$!
curl -sN --max-time 200 -H "Last-Event-ID: $last" "$BASE/v1/jobs/$JOB/events" >"$WORK/sse2"
wait $ndpid
check "$($CHECK sse "$WORK/sse2" --expect-first $((last + 1)) --finished >/dev/null && echo ok)" \
  "resumed SSE starts after Last-Event-ID ($($CHECK sse "$WORK/sse2" --expect-first $((last + 1)) --finished))"
check "$($CHECK sse "$WORK/sse1" "$WORK/sse2" --expect-first 0 --expect-total 21 --finished >/dev/null && echo ok)" \
  "SSE before+after the drop: every record once, in order ($($CHECK sse "$WORK/sse1" "$WORK/sse2" --expect-total 21))"
check "$($CHECK ndjson "$WORK/nd" --expect-total 21 --finished >/dev/null && echo ok)" \
  "NDJSON: every record in order ($($CHECK ndjson "$WORK/nd" --expect-total 21 --finished))"
check "$(grep -q '^event: stage' "$WORK/sse2" && echo ok)" "SSE has a stage event"
check "$(grep -q '^event: progress' "$WORK/sse1" "$WORK/sse2" && echo ok)" "SSE has progress events"
curl -sN "$BASE/v1/jobs/$JOB/events?format=ndjson&since=20" >"$WORK/nd2"
check "$($CHECK ndjson "$WORK/nd2" --expect-first 20 --expect-total 1 --finished >/dev/null && echo ok)" \
  "finished job: stream from since=20 ends with the final state"

wait_state "$JOB" succeeded 200
check "$(is "$(jget 'J["progress"]')" 1.0)" "progress 1 at the end"
check "$(is "$(jget 'J["records"]')" 21)" "21 records"
check "$([ -n "$(jget 'J["finished_at"]')" ] && echo ok)" "finished_at set"

# series
req GET "/v1/jobs/$JOB/series"
expect_code 200 "series"
check "$(is "$(jget '[r["seq"] for r in J["records"]] == list(range(21))')" True)" "series has seq 0..20"
check "$(is "$(jget 'J["next"]')" 21)" "series next"
req GET "/v1/jobs/$JOB/series?since=15&fields=time,saturation"
check "$(is "$(jget 'sorted(J["records"][0].keys())')" "['saturation', 'seq', 'time']")" "fields filter"
check "$(is "$(jget 'len(J["records"])')" 6)" "since=15 gives 6 records"
req GET "/v1/jobs/$JOB/series?max_points=5"
check "$(is "$(jget '[r["seq"] for r in J["records"]]')" "[0, 5, 10, 15, 20]")" "max_points thins evenly"
req GET "/v1/jobs/$JOB/series?format=csv&fields=step,saturation"
check "$(is "$(head -1 "$WORK/body")" "seq,step,saturation")" "CSV header"
check "$(is "$(wc -l <"$WORK/body" | tr -d ' ')" 22)" "CSV rows"
check "$(header Content-Type | grep -q text/csv && echo ok)" "CSV content type"
req GET "/v1/jobs/$JOB/series?fields=bogus"
expect_code 400 "unknown field"
check "$(is "$(jget 'J["errors"][0]["pointer"]')" /query/fields)" "unknown field pointer"
t0=$(date +%s.%N)
req GET "/v1/jobs/$JOB/series?since=21&wait=5"
t1=$(date +%s.%N)
check "$("$PY" -c "print('ok' if $t1 - $t0 < 3 else 'slow')")" "long-poll on a finished job answers at once"
check "$(is "$(jget 'len(J["records"])')" 0)" "nothing after the end"

# result file with ranges
req GET "/v1/jobs/$JOB/result" -o "$WORK/result.h5"
CODE=$(curl -s -o "$WORK/result.h5" -w '%{http_code}' "$BASE/v1/jobs/$JOB/result")
expect_code 200 "result"
size=$(stat -c %s "$WORK/result.h5")
check "$([ "$(head -c 8 "$WORK/result.h5" | od -An -c | tr -d ' ')" = '211HDF\r\n032\n' ] && echo ok)" "result is HDF5"
req GET "/v1/jobs/$JOB/result" -H 'Range: bytes=0-7'
expect_code 206 "range"
check "$(is "$(header Content-Range)" "bytes 0-7/$size")" "Content-Range"
check "$(is "$(stat -c %s "$WORK/body")" 8)" "8 bytes"
req GET "/v1/jobs/$JOB/result" -H 'Range: bytes=-4'
expect_code 206 "suffix range"
req GET "/v1/jobs/$JOB/result" -H "Range: bytes=$size-"
expect_code 416 "unsatisfiable range"
check "$(is "$(header Content-Range)" "bytes */$size")" "416 Content-Range"

# cancel a finished job: 409; delete a finished job later
req POST "/v1/jobs/$JOB/cancel"
expect_code 409 "cancel finished"

# a second, running job: cancel keeps data; delete while running is 409
submit "$HERE/slow_drop.json"
J2=$JOB
expect_code 201 "submit 2"
wait_records "$J2" 3 60
have=$(jget 'J["records"]')
req GET "/v1/jobs/$J2/series?since=$((have + 1))&wait=30"
check "$([ "$(jget 'J["count"]')" -ge 1 ] && [ "$(jget 'J["records"][0]["seq"]')" = $((have + 1)) ] && echo ok)" \
  "long-poll wakes up with the next record"
req DELETE "/v1/jobs/$J2"
expect_code 409 "delete running"
req POST "/v1/jobs/$J2/cancel"
check "$([ "$CODE" = 202 ] || [ "$CODE" = 200 ] && echo ok)" "cancel running ($CODE)"
wait_state "$J2" cancelled 30
check "$(is "$(jget 'J["error"]["kind"]')" cancelled)" "cancelled error kind"
check "$(jget 'J["error"]["message"]' | grep -q 'by local' && echo ok)" "cancelled by whom"
n2=$(jget 'J["records"]')
check "$([ "$n2" -ge 3 ] && echo ok)" "cancel kept the records ($n2)"
req GET "/v1/jobs/$J2/series"
check "$(is "$(jget 'len(J["records"])')" "$n2")" "series of the cancelled job"

# a queued job cancelled at once (the worker is busy with a long one)
submit "$HERE/slow_drop.json"
J3=$JOB
submit "$HERE/tiny_dry.json"
J4=$JOB
req POST "/v1/jobs/$J4/cancel"
check "$([ "$CODE" = 200 ] || [ "$CODE" = 202 ] && echo ok)" "cancel queued ($CODE)"
wait_state "$J4" cancelled 30

# list: filters and pages
req GET "/v1/jobs?state=cancelled"
check "$(is "$(jget 'sorted(j["id"] for j in J["jobs"]) == sorted(["'$J2'", "'$J4'"])')" True)" "state filter"
req GET "/v1/jobs?limit=2"
check "$(is "$(jget 'len(J["jobs"])')" 2)" "page of 2"
cur=$(jget 'J["next_cursor"]')
ids=$(jget '" ".join(j["id"] for j in J["jobs"])')
req GET "/v1/jobs?limit=2&cursor=$cur"
ids="$ids $(jget '" ".join(j["id"] for j in J["jobs"])')"
check "$(is "$(jget 'J["next_cursor"]')" None)" "last page has no cursor"
check "$(is "$(echo $ids | tr ' ' '\n' | sort | tr '\n' ' ')" "$(echo $JOB $J2 $J3 $(basename "$loc") | tr ' ' '\n' | sort | tr '\n' ' ')")" \
  "pages cover every job once"
req GET "/v1/jobs?owner=local&state=succeeded,cancelled"
check "$([ "$(jget 'len(J["jobs"])')" -ge 3 ] && echo ok)" "owner + states filter"

# delete a finished job: 204, then 404, folder gone
req DELETE "/v1/jobs/$J2"
expect_code 204 "delete finished"
req GET "/v1/jobs/$J2"
expect_code 404 "deleted job is gone"
check "$([ ! -e "$WORK/data/jobs/$J2" ] && echo ok)" "folder removed"

req POST "/v1/jobs/$J3/cancel"
wait_state "$J3" cancelled 30
req GET /metrics
check "$(grep -q '^meniscus_jobs{state="succeeded"} 1' "$WORK/body" && echo ok)" "metrics count succeeded"
stop_daemon TERM
check "$(is "$DRC" 0)" "clean exit"
finish
