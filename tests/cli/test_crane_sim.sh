#!/usr/bin/env bash
# crane-sim end to end: the scripted default lift completes, the CSV has the columns
# DESIGN.md names, two runs give the same state hash, --set changes the result, and bad
# input exits 2 with a message naming the file and the path. The event lines have the
# layout of docs/crane-sim.md's table, the same in a run and in its replay; options take
# "--opt VALUE" and "--opt=VALUE"; values past the limits of a run are refused, naming them.
# A script's pause, resume and reset act as they do in a live session.
set -u
bin=$1
root=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
pass=0
check() { # name, condition (command)
  if eval "$2"; then pass=$((pass + 1)); echo "ok   $1"; else fail=$((fail + 1)); echo "FAIL $1"; fi
}
check_eq() { # name, expected, actual: on a failure both are printed
  if [ "$2" = "$3" ]; then pass=$((pass + 1)); echo "ok   $1"; else
    fail=$((fail + 1)); printf 'FAIL %s\n  expected: %s\n  actual:   %s\n' "$1" "$2" "$3"; fi
}
# A command that must be refused: exit 2 within 10 s, the message holding each of the texts.
check_refused() { # name, "texts|..." , command...
  local name=$1 want=$2; shift 2
  local out rc t
  out=$(timeout 10 "$@" 2>&1 >/dev/null); rc=$?
  check_eq "$name: exit status" 2 "$rc"
  local IFS='|'
  for t in $want; do
    case $out in *"$t"*) pass=$((pass + 1)); echo "ok   $name: says '$t'" ;;
    *) fail=$((fail + 1)); printf "FAIL %s: says '%s'\n  actual:   %s\n" "$name" "$t" "$out" ;; esac
  done
}

scen="$root/scenarios/s0-tower-lift.json"
script="$root/scenarios/s0-tower-lift.script"

"$bin" "$scen" --script "$script" --csv "$tmp/a.csv" --events "$tmp/a.jsonl" --hash 2>"$tmp/a.err" >"$tmp/a.out"
rc=$?
check "the scripted default lift exits 0" "[ $rc -eq 0 ]"
check "the lift completes" "grep -q '\"type\":\"complete\"' '$tmp/a.jsonl'"
hdr=$(head -n 1 "$tmp/a.csv")
check "CSV starts with t and the crane columns" "[[ '$hdr' == t,TC1.radius_m,TC1.capacity_pct,TC1.hook_x,TC1.hook_y,TC1.hook_z,* ]]"
check "CSV has the rope and load columns" "[[ '$hdr' == *hoist.tension_n*bundle.x,bundle.y,bundle.z* ]]"
rows=$(wc -l <"$tmp/a.csv")
check "CSV has a row per 0.1 s" "[ $rows -ge 1000 ]"

h1=$(cat "$tmp/a.out" "$tmp/a.err" | grep -Eo '[0-9a-f]{16}' | head -n 1)
"$bin" "$scen" --script "$script" --hash >"$tmp/b.out" 2>&1
h2=$(grep -Eo '[0-9a-f]{16}' "$tmp/b.out" | head -n 1)
check "two runs give the same state hash ($h1)" "[ -n '$h1' ] && [ '$h1' = '$h2' ]"
"$bin" "$scen" --script "$script" --hash --set /loads/0/mass_kg=4100 >"$tmp/c.out" 2>&1
h3=$(grep -Eo '[0-9a-f]{16}' "$tmp/c.out" | head -n 1)
check "--set changes the result" "[ -n '$h3' ] && [ '$h3' != '$h1' ]"

"$bin" "$root/tests/data/bad/unknown-key.json" >"$tmp/d.out" 2>&1
rc=$?
check "a bad scenario exits 2" "[ $rc -eq 2 ]"
check "the message names the file and a JSON path" "grep -q 'unknown-key.json: /' '$tmp/d.out'"
printf '0 lever TC1 trolly 1\n' >"$tmp/bad.script"
"$bin" "$scen" --script "$tmp/bad.script" >"$tmp/e.out" 2>&1
rc=$?
check "a bad script exits 2 naming its line" "[ $rc -eq 2 ] && grep -q 'bad.script:1' '$tmp/e.out'"

# The event lines (docs/crane-sim.md, "Events (JSON lines)"): complete has the load's
# point and its distance from the target, as the client's has; a script's signal says who
# (a) and what (b) as the server's do, with its name, modifier and script line.
complete_pat='^\{"tick":[0-9]+,"t":[0-9.]+,"type":"complete","a":"bundle","b":"pad_set","point":\[[-0-9.e]+,[-0-9.e]+,[-0-9.e]+\],"error_m":[0-9.e-]+\}$'
check "complete has point and error_m ($(grep '"complete"' "$tmp/a.jsonl"))" \
  'grep -Eq "$complete_pat" "$tmp/a.jsonl"'
sig_line=$(grep -m 1 '"modifier"' "$tmp/a.jsonl")
check_eq "a signal with its modifier" \
  '{"tick":0,"t":0,"type":"signal","a":"script","b":"HOIST MOVE_SLOWLY","name":"HOIST","modifier":"MOVE_SLOWLY","line":10}' \
  "$sig_line"

# A recorded run and its replay write the same lines (a replay knows no script lines).
"$bin" "$scen" --script "$script" --events "$tmp/r.jsonl" --record "$tmp/r.rec" >/dev/null 2>&1
"$bin" --replay "$tmp/r.rec" --events "$tmp/p.jsonl" >/dev/null 2>&1
rc=$?
check_eq "the replay exits 0" 0 "$rc"
live=$(sed 's/,"line":[0-9]*//' "$tmp/r.jsonl")
replayed=$(cat "$tmp/p.jsonl")
check "the replay's event lines are the run's ($(wc -l <"$tmp/p.jsonl") lines)" \
  '[ -n "$replayed" ] && [ "$live" = "$replayed" ] || { diff <(echo "$live") <(echo "$replayed"); false; }'

# getopt_long: --opt=VALUE as --opt VALUE, unique abbreviations, the bad option named.
"$bin" "$scen" --duration=2 --rate=5 --csv="$tmp/eq.csv" --set=/wind/speed_mps=3 --hash >"$tmp/eq.out" 2>&1
rc=$?
"$bin" --dur 2 --rate 5 --csv "$tmp/sp.csv" --set /wind/speed_mps=3 --hash "$scen" >"$tmp/sp.out" 2>&1
check_eq "--opt=VALUE runs" 0 "$rc"
check_eq "--opt=VALUE, an abbreviation and the scenario last give the same run" \
  "$(cat "$tmp/sp.out")" "$(cat "$tmp/eq.out")"
check_eq "--duration=2 --rate=5: 11 rows and the header" 12 "$(wc -l <"$tmp/eq.csv")"
check_refused "an unknown option" "unknown option '--frobnicate'" "$bin" "$scen" --frobnicate
check_refused "an unknown option=value" "unknown option '--frobnicate=3'" "$bin" "$scen" --frobnicate=3
check_refused "a flag given a value" "--summary takes no value" "$bin" "$scen" --summary=yes
check_refused "an option without its value" "--duration needs a value" "$bin" "$scen" --duration
check_refused "a bad number" "--rate: 'fast' is not a finite number" "$bin" "$scen" --rate fast

# The limits of a run (docs/crane-sim.md): refused at once, the message naming the limit.
# Before them, --duration 1e300 overflowed the step count and ran 0 steps with exit 0, and
# --dt 1e-9 ran for hours.
check_refused "--duration 1e300" "--duration|2592000 s (30 days)" "$bin" "$scen" --duration 1e300
check_refused "--dt 1e-30" "--dt|1e-05 to 1 s" "$bin" "$scen" --dt 1e-30
check_refused "--dt 1e-9" "--dt|1e-05 to 1 s" "$bin" "$scen" --dt=1e-9
check_refused "a run of 1e11 steps" "1e+11 steps|at most 1e+09" "$bin" "$scen" --duration 1e6 --dt 1e-5
check_refused "--rate 1e300" "--rate|1000000 Hz" "$bin" "$scen" --rate 1e300
printf '2600000 end\n' >"$tmp/late.script"
check_refused "a script ending after 30 days" "the script's end at 2600000|2592000 s (30 days)" \
  "$bin" "$scen" --script "$tmp/late.script"
printf '1 end\n' >"$tmp/end.script"
"$bin" "$scen" --duration 2592000 --script "$tmp/end.script" --hash >"$tmp/long.out" 2>&1
rc=$?
check_eq "a duration of 30 days is accepted" 0 "$rc"
"$bin" "$scen" --duration 1e-3 --dt 1e-5 --hash >"$tmp/fine.out" 2>&1
rc=$?
check_eq "a step of 1e-5 s is accepted" 0 "$rc"

# An instructor's pause, resume and reset lines, as a live session runs them (docs/
# crane-sim.md): the script's times are the session's clock. A pause of 2 s at 10 s with
# every later line 2 s later is the plain lift: the same rows (world time) to 1e-6 (the
# levers are sampled on a clock that differs from the world's in its last bits), the
# same events but for the script lines and the paused and resumed ones, both at tick 1200
# (the world, and its tick, stand still). A reset at 8 s followed by the whole script 8 s
# later starts the lift over: the rows after it are the plain run's, and the tick goes on.
# The recording of such a run replays to its own hash. The references are the plain run's.
shift_script() { # at, by, file: lines at or after `at` move `by` seconds later
  awk -v at="$1" -v by="$2" '/^[ \t]*[0-9.]+[ \t]/ { if ($1 + 0 >= at) { t = $1 + by; sub(/^[ \t]*[0-9.]+/, t) } } { print }' "$3"
}
rows_agree() { # a.csv b.csv: same header, same number of rows, every value to 1e-6 relative
  awk -F, 'NR == FNR { a[FNR] = $0; n = FNR; next }
    { if (!(FNR in a)) { print "extra row " FNR; bad = 1; exit }
      split(a[FNR], x, ","); if (FNR == 1) { if (a[1] != $0) { print "headers differ"; bad = 1; exit } ; next }
      for (i = 1; i <= NF; i++) { d = x[i] - $i; if (d < 0) d = -d; m = x[i] < 0 ? -x[i] : x[i];
        if (d > 1e-6 * (m > 1 ? m : 1)) { print "row " FNR " column " i ": " x[i] " and " $i; bad = 1; exit } } }
    END { if (!bad && FNR != n) { print FNR " rows and " n; bad = 1 } exit bad }' "$1" "$2"
}
{ shift_script 10 2 "$script" | awk '!done && /^[ \t]*[0-9.]+[ \t]/ && $1 + 0 >= 12 { print "10 pause"; print "12 resume"; done = 1 } { print }'; } >"$tmp/pause.script"
"$bin" "$scen" --script "$tmp/pause.script" --csv "$tmp/pause.csv" --events "$tmp/pause.jsonl" >/dev/null 2>"$tmp/pause.err"
rc=$?
check_eq "a script with a pause exits 0" 0 "$rc"
check "a 2 s pause leaves the lift's rows as they were" 'rows_agree "$tmp/a.csv" "$tmp/pause.csv"'
check_eq "the pause and the resume are at one tick" \
  '{"tick":1200,"t":10,"type":"paused","a":"script","b":"","value":0}|{"tick":1200,"t":10,"type":"resumed","a":"script","b":"","value":0}' \
  "$(grep -E '"(paused|resumed)"' "$tmp/pause.jsonl" | paste -sd '|')"
strip_lines() { grep -Ev '"(paused|resumed|reset)"' "$1" | sed 's/,"line":[0-9]*//'; }
check "the events are the plain lift's" '[ "$(strip_lines "$tmp/a.jsonl")" = "$(strip_lines "$tmp/pause.jsonl")" ]'

{ awk '/^[ \t]*[0-9.]+[ \t]/ && $1 + 0 >= 8 { exit } { print }' "$script"; echo "8 reset"
  echo "8 lever TC1 hoist 0" # a reset starts the world over, not the operator's hands
  shift_script 0 8 "$script" | grep -E '^[ \t]*[0-9.]+[ \t]'; } >"$tmp/reset.script"
"$bin" "$scen" --script "$tmp/reset.script" --csv "$tmp/reset.csv" --events "$tmp/reset.jsonl" --record "$tmp/reset.crec" --hash >"$tmp/reset.out" 2>"$tmp/reset.err"
rc=$?
check_eq "a script with a reset exits 0" 0 "$rc"
check_eq "the reset is at tick 960" '{"tick":960,"t":8,"type":"reset","a":"script","b":"","value":0}' \
  "$(grep '"reset"' "$tmp/reset.jsonl")"
# the rows after the reset: from the one whose t goes back
awk -F, 'NR == 1 { print; next } $1 + 0 < last { on = 1 } on { print } { last = $1 + 0 }' "$tmp/reset.csv" >"$tmp/after.csv"
check "after the reset the lift is the plain one again" 'rows_agree "$tmp/a.csv" "$tmp/after.csv"'
check "the tick goes on: the completion is 960 steps later" \
  '[ "$(grep -o "\"tick\":[0-9]*,\"t\":[0-9.]*,\"type\":\"complete\"" "$tmp/a.jsonl" | grep -o "^\"tick\":[0-9]*" | cut -d: -f2)" -eq $(( $(grep -o "\"tick\":[0-9]*,\"t\":[0-9.]*,\"type\":\"complete\"" "$tmp/reset.jsonl" | grep -o "^\"tick\":[0-9]*" | cut -d: -f2) - 960 )) ]'
"$bin" --replay "$tmp/reset.crec" --hash >"$tmp/reset-replay.out" 2>"$tmp/reset-replay.err"
rc=$?
check_eq "the recording with the reset replays without a divergence" 0 "$rc"
check_eq "to the run's hash" "$(grep -Eo '^[0-9a-f]{16}$' "$tmp/reset.out")" "$(grep -Eo '^[0-9a-f]{16}$' "$tmp/reset-replay.out")"

echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
