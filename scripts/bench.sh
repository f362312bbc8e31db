#!/usr/bin/env bash
# make bench: prints every figure the product claims, with units and the baseline it is
# compared against in the same run.
set -euo pipefail
build=${1:-build}
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/$build/bin/bench_step" "$root/scenarios"
# The recording figures (docs/benchmarks.md, "Recording"): bytes per operating hour of two
# workloads, the time to open a one-hour recording and to seek in it. About 10 s.
"$root/$build/bin/bench_record" "$root/scenarios"
# The network figures (docs/benchmarks.md): a real crane-server pinned to CPU 0 and the
# bots of bench_net on CPU 1, loopback only. About 10 minutes with the defaults; shorter
# with e.g. BENCH_NET_SECONDS=60 (final load run), BENCH_NET_SEARCH_SECONDS (each search
# trial, 20), BENCH_NET_SAMPLES (latency, 300), BENCH_NET_BW_SECONDS (20),
# BENCH_NET_ONLY=load,latency,bandwidth.
if [ -x "$root/$build/bin/bench_net" ]; then
    # crane-server asks for 4 MB of socket buffer each way (docs/server.md, "UDP batching");
    # the kernel grants at most net.core.rmem_max/wmem_max (Debian's default: 208 kB, too
    # little for 500 sessions). Raised when we may (as root), left alone otherwise: the
    # server then warns, and a trial whose socket dropped datagrams fails.
    for k in rmem_max wmem_max; do
        f=/proc/sys/net/core/$k
        if [ -w "$f" ] && [ "$(cat "$f")" -lt 4194304 ]; then
            { echo 4194304 > "$f" && echo "bench.sh: net.core.$k raised to 4194304"; } 2>/dev/null || true
        fi
    done
    "$root/$build/bin/bench_net" "$root/$build/bin" "$root/scenarios"
fi
# Lossy links (docs/benchmarks.md, L2): test_session_lossy with its six viewers through 20 %
# loss for BENCH_LOSSY_SOAK_S seconds of server time (600) instead of make test's 12.
if [ -x "$root/$build/bin/test_session_lossy" ]; then
    CRANE_LOSSY_SOAK_S=${BENCH_LOSSY_SOAK_S:-600} "$root/$build/bin/test_session_lossy"
fi
# The windowed client's frame time and connect -> first frame (docs/benchmarks.md,
# "Windowed client"): a real crane-server with the LR 1600 scenario, a scripted headless
# operator and the windowed crane-client at 1280x720 under Mesa's llvmpipe, in Xvfb when
# there is no display (as the render tests run). About 2 minutes; BENCH_FRAME_SECONDS (per
# camera, 8), BENCH_FRAME_STARTS (extra starts, 5).
if [ -x "$root/$build/bin/bench_frame" ]; then
    export LIBGL_ALWAYS_SOFTWARE=1 GALLIUM_DRIVER=llvmpipe
    if [ -n "${DISPLAY:-}" ]; then
        "$root/$build/bin/bench_frame" "$root/$build/bin" "$root/scenarios"
    elif command -v xvfb-run >/dev/null 2>&1; then
        xvfb-run -a -s "-screen 0 1280x720x24 -noreset" \
            "$root/$build/bin/bench_frame" "$root/$build/bin" "$root/scenarios"
    else
        echo "bench.sh: no display and no xvfb-run (scripts/deps.sh installs xvfb)" >&2
        exit 1
    fi
fi
