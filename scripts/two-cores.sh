#!/usr/bin/env bash
# The README's two-core figures: ROUNDS alternating rounds in which each
# given build of the `scale` example runs 10,000 sensors and 5,000
# obstacles for 2 s of simulated time on one thread and then on two
# (`RAYON_NUM_THREADS`), so that every build and thread count sees the
# same machine. Prints, per build, the median steps per second on one and
# on two threads and their ratio. On a shared 2-core virtual machine the
# ratio moves with the host's load (1.1x to 1.7x for one build within an
# hour): compare builds only within one run of this script.
#
#   scripts/two-cores.sh ROUNDS SCALE_BINARY...
#
# e.g. scripts/two-cores.sh 20 OLD/examples/scale target/release/examples/scale
#
# Before and after the rounds it prints what the host gave each virtual
# core: a 2 s loop pinned to each core, both at once (`taskset`), that
# reads the clock and adds up the gaps over 0.3 ms in which its core was
# away. A core the host time-slices with another tenant's (on 2026-12-18
# one was away 50 % of the time, in gaps of 4 ms) holds its share of a
# step while it is away, and two threads wait at every join for it: two
# over one then says which core the one-thread run landed on, not how the
# build scales. Measure in an hour in which neither core is away.
set -euo pipefail
rounds=$1
shift
rate() { grep -o '[0-9]* steps/s' | cut -d' ' -f1; }
away() {
  local probe='
import sys, time
start = last = time.perf_counter()
gaps = []
while last - start < 2.0:
    now = time.perf_counter()
    if now - last > 3e-4:
        gaps.append(now - last)
    last = now
gaps.sort()
median = 1e3 * gaps[len(gaps) // 2] if gaps else 0.0
print(f"core {sys.argv[1]} away {100 * sum(gaps) / (last - start):.0f} % (median gap {median:.1f} ms)")'
  taskset -c 0 python3 -c "$probe" 0 > "$1.0" &
  taskset -c 1 python3 -c "$probe" 1 > "$1.1"
  wait
  echo "$2: $(cat "$1.0"), $(cat "$1.1")"
}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
away "$scratch/before" "cores before"
for _ in $(seq "$rounds"); do
  for binary in "$@"; do
    for threads in 1 2; do
      speed=$(RAYON_NUM_THREADS=$threads "$binary" 10000 5000 2 | rate)
      echo "$binary $threads $speed"
    done
  done
done | python3 -c '
import statistics, sys
from collections import defaultdict
rates = defaultdict(list)
for line in sys.stdin:
    binary, threads, rate = line.split()
    rates[(binary, threads)].append(int(rate))
for binary in dict.fromkeys(b for b, _ in rates):
    ones, twos = rates[(binary, "1")], rates[(binary, "2")]
    one, two = statistics.median(ones), statistics.median(twos)
    print(f"{binary}: 1 thread {one} steps/s, 2 threads {two} steps/s, {two / one:.2f}x, {len(ones)} rounds")
'
away "$scratch/after" "cores after"
