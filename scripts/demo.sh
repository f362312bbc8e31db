#!/usr/bin/env bash
# make demo: runs the product on the default scenario (scenarios/s0-tower-lift.json).
# With the network built: crane-server on loopback, its join codes, then the operator
# window when there is a display, else a headless scripted operator that performs the lift
# in real time and prints the events as they happen.
# Without it (or with DEMO_OFFLINE=1): crane-sim runs the same lift offline with a summary.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
bin="$root/$build/bin"
scen="$root/scenarios/s0-tower-lift.json"
script="$root/scenarios/s0-tower-lift.script"

offline() {
  echo "== crane-sim: the default lift, offline, as fast as the CPU allows"
  "$bin/crane-sim" "$scen" --script "$script" --duration 240 --summary \
    --events "$root/$build/demo-events.jsonl" --csv "$root/$build/demo.csv"
}

if [ "${DEMO_OFFLINE:-0}" = 1 ] || [ ! -x "$bin/crane-server" ] || [ ! -x "$bin/crane-client" ]; then
  offline
  exit 0
fi

offline
echo
echo "== crane-server and the operator client, in real time"
out=$(mktemp)
"$bin/crane-server" --bind 127.0.0.1 --port 0 --scenario "$scen" >"$out" 2>"$root/$build/demo-server.log" &
srv=$!
trap 'kill $srv 2>/dev/null || true; rm -f "$out"' EXIT
for _ in $(seq 1 100); do grep -q '^ready' "$out" && break; sleep 0.1; done
if ! grep -q '^ready' "$out"; then
  echo "crane-server did not start; see $root/$build/demo-server.log" >&2
  exit 1
fi
port=$(sed -n 's/^listening .*:\([0-9]*\)$/\1/p' "$out")
echo "server on 127.0.0.1:$port; seats:"
sed -n 's/^seat /  /p' "$out"
op=$(awk '$1 == "seat" && $3 == "operator" {print $5; exit}' "$out")
sig=$(awk '$1 == "seat" && $3 == "signal" {print $5; exit}' "$out")
echo "a second person joins as signal person with:"
echo "  $bin/crane-client --connect 127.0.0.1:$port --code $sig --headless --events -"
echo "  (or the same with a window: leave out --headless)"
if [ -n "${DISPLAY:-}" ] && ldd "$bin/crane-client" 2>/dev/null | grep -q glfw; then
  echo "opening the operator window (F1 shows the keys; close it to stop the demo)"
  "$bin/crane-client" --connect "127.0.0.1:$port" --code "$op" --name operator
else
  echo "no display: a headless scripted operator drives the lift; events:"
  "$bin/crane-client" --headless --connect "127.0.0.1:$port" --code "$op" --name operator \
    --script "$script" --duration 150 --events - --csv "$root/$build/demo-client.csv"
fi
# The server records every live session (docs/server.md, "Recording and replay").
echo "the session is recorded under crane-data/: list the recordings with"
echo "  $bin/crane-server --list-recordings"
echo "and replay one with $bin/crane-server --replay FILE (a replay session to join) or"
echo "  $bin/crane-sim --replay FILE --csv - (offline, re-simulated)"
echo "when the server stops, each recording gets its debrief beside it (FILE.html: the score,"
echo "the deductions, plots; open it in a browser), or write one with $bin/crane-server --debrief FILE"
