#!/usr/bin/env bash
# make fuzz: each libFuzzer target for SECONDS seconds on its seed corpus (copied, so the
# checked-in corpus only grows by hand).
set -euo pipefail
build=${1:-build-fuzz}
secs=${2:-300}
root=$(cd "$(dirname "$0")/.." && pwd)
for f in "$root/$build"/bin/fuzz_*; do
  [ -x "$f" ] || continue
  name=$(basename "$f"); area=${name#fuzz_}
  work=$(mktemp -d)
  cp -r "$root/tests/fuzz/corpus/$area/." "$work/" 2>/dev/null || true
  echo "== $name for ${secs}s"
  "$f" -max_total_time="$secs" -max_len=65536 "$work"
  rm -rf "$work"
done
