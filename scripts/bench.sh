#!/usr/bin/env bash
# make bench: prints every figure the product claims, with units and the baseline it is
# compared against in the same run.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/$build/bin/bench_step" "$root/scenarios"
# The network figures (docs/benchmarks.md): a real crane-server pinned to CPU 0 and the
# bots of bench_net on CPU 1, loopback only. About 10 minutes with the defaults; shorter
# with e.g. BENCH_NET_SECONDS=60 (final load run), BENCH_NET_SEARCH_SECONDS (each search
# trial, 20), BENCH_NET_SAMPLES (latency, 300), BENCH_NET_BW_SECONDS (20),
# BENCH_NET_ONLY=load,latency,bandwidth.
if [ -x "$root/$build/bin/bench_net" ]; then
    "$root/$build/bin/bench_net" "$root/$build/bin" "$root/scenarios"
fi
