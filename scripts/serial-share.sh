#!/usr/bin/env bash
# How much of a large-team step stays on one thread: `perf record` of the
# `scale` example on two threads (the scenario's setup skipped), the samples
# of the stepping thread and of the pool's other thread, less each one's
# idle loop (rayon's waiting, the kernel). The work the stepping thread does
# beyond the other's is the serial share; with it, Amdahl's bound on two
# cores. It moves far less with the load on the host than steps per second
# (on a 2-core virtual machine the same build's two-thread speed-up varied
# from 1.1x to 1.7x within half an hour); run it a few times all the same.
#
#   scripts/serial-share.sh [SCALE_BINARY [SENSORS [OBSTACLES [SECONDS]]]]
#
# Needs `perf`. Defaults: this checkout's example, 10,000 sensors, 5,000
# obstacles, 6 s (600 steps).
set -euo pipefail
cd "$(dirname "$0")/.."
binary=${1:-}
if [ -z "$binary" ]; then
  cargo build --release -q -p skyrelay --example scale
  binary=target/release/examples/scale
fi
sensors=${2:-10000}
obstacles=${3:-5000}
seconds=${4:-6}
data=$(mktemp)
trap 'rm -f "$data"' EXIT
# -D: start sampling once the scenario is built (0.2-0.3 s at 10,000 sensors).
RAYON_NUM_THREADS=2 perf record -q -D 500 -F 4000 -o "$data" "$binary" "$sensors" "$obstacles" "$seconds" >/dev/null
perf report -i "$data" --no-children --sort pid,sym --stdio 2>/dev/null | python3 -c '
import re, sys
from collections import defaultdict
total, idle = defaultdict(float), defaultdict(float)
waiting = re.compile(r"sched_yield|find_work|wait_until|rayon_core::sleep|futex|syscall|take_local_job|steal")
for line in sys.stdin:
    m = re.match(r"\s+([0-9.]+)%\s+(\d+):\S+\s+\[(.)\]\s+(.*)", line)
    if not m:
        continue
    share, pid, space, symbol = float(m[1]), int(m[2]), m[3], m[4]
    total[pid] += share
    if space == "k" or waiting.search(symbol):
        idle[pid] += share
if len(total) != 2:
    sys.exit(f"expected two threads, found {len(total)}")
stepping, other = sorted(total)
work = {p: total[p] - idle[p] for p in total}
serial = (work[stepping] - work[other]) / (work[stepping] + work[other])
print(f"stepping thread {total[stepping]:.1f} % of samples ({idle[stepping]:.1f} idle or kernel), "
      f"pool thread {total[other]:.1f} % ({idle[other]:.1f}); serial share {100 * serial:.1f} % of the work, "
      f"Amdahl bound on two cores {1 / (serial + (1 - serial) / 2):.2f}x")
'
