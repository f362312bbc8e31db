#!/usr/bin/env bash
# crane-sim end to end: the scripted default lift completes, the CSV has the columns
# DESIGN.md names, two runs give the same state hash, --set changes the result, and bad
# input exits 2 with a message naming the file and the path.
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

echo "$pass passed, $fail failed"
[ $fail -eq 0 ]
