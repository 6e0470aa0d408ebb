#!/usr/bin/env bash
# The long stability cases (too slow for CI): bench/stability_long/<case>/{spec.json,expect}, run by the same
# runner as the CTest suite (tests/stability/run_case.py). The 1e5-step equilibrated bridge reports its volume
# and force drift over the run stage; the others are higher-resolution versions of CI cases.
#   bench/stability_long.sh [BUILD_DIR] [CASE...]      (default build; all cases)
# Prints one block per case and a summary; the JSON lines land in $OUT_JSON (default stability_long.jsonl).
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../build}
shift || true
cases=("$@")
[ ${#cases[@]} -gt 0 ] || cases=($(cd "$here/stability_long" && ls -d */ | tr -d /)) # folders; link_cost.py is a tool
summary=${OUT_JSON:-stability_long.jsonl}
fails=0
for c in "${cases[@]}"; do
  MSC_BUILD_DIR=$build MSC_STABILITY_TIMEOUT=${MSC_STABILITY_TIMEOUT:-7200} \
    /usr/bin/python3 "$here/../tests/stability/run_case.py" "$here/stability_long/$c" --summary "$summary" \
    --threads "${THREADS:-$(nproc)}" || fails=$((fails + 1))
done
echo "stability_long: ${#cases[@]} cases, $fails not as expected (details in $summary)"
[ $fails -eq 0 ]
