#!/usr/bin/env bash
# make bench: prints every figure the product claims, with units and the baseline it is
# compared against in the same run.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/$build/bin/bench_step" "$root/scenarios"
