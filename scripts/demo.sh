#!/usr/bin/env bash
# make demo: runs the product on the embedded default scenario. Until the server and the
# client exist, that is crane-sim with a scripted operator and a readable summary.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
scen="$root/scenarios/s0-tower-lift.json"
script="$root/scenarios/s0-tower-lift.script"
args=("$scen" --duration 240 --summary --events "$root/$build/demo-events.jsonl")
[ -f "$script" ] && args+=(--script "$script")
exec "$root/$build/bin/crane-sim" "${args[@]}" --csv "$root/$build/demo.csv"
