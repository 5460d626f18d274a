#!/usr/bin/env bash
# The README's two-core figures: ROUNDS alternating rounds in which each
# given build of the `scale` example runs 10,000 sensors and 5,000
# obstacles for DURATION seconds of simulated time (environment variable,
# default 2; the README's scale table runs 10) on one thread and then on two
# (`RAYON_NUM_THREADS`), so that every build and thread count sees the
# same machine. Prints, per build, the median steps per second on one and
# on two threads and their ratio, and the median and range of the ratio
# within each round. On a shared 2-core virtual machine the
# ratio moves with the host's load (1.1x to 1.7x for one build within an
# hour): compare builds only within one run of this script.
#
#   [DURATION=S] scripts/two-cores.sh ROUNDS SCALE_BINARY...
#
# e.g. scripts/two-cores.sh 20 OLD/examples/scale target/release/examples/scale
#      DURATION=10 scripts/two-cores.sh 10 target/release/examples/scale
#
# Before and after the rounds it prints what the host gave each virtual
# core: the first build on one thread pinned to core 0 and, at the same
# time, to core 1 (`taskset`). When the two differ, two threads wait at
# every join for the slower one while an unpinned one-thread run lands on
# either, so two over one says partly which core that was: compare sets
# in which both cores ran alike, and fast.
set -euo pipefail
rounds=$1
shift
duration=${DURATION:-2}
rate() { grep -o '[0-9]* steps/s' | cut -d' ' -f1; }
cores() {
  RAYON_NUM_THREADS=1 taskset -c 0 "$1" 10000 5000 "$duration" | rate > "$2.0" &
  RAYON_NUM_THREADS=1 taskset -c 1 "$1" 10000 5000 "$duration" | rate > "$2.1"
  wait
  echo "$3: one thread on core 0 $(cat "$2.0") steps/s, on core 1 $(cat "$2.1") steps/s (both at once)"
}
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
cores "$1" "$scratch/before" "cores before"
for _ in $(seq "$rounds"); do
  for binary in "$@"; do
    for threads in 1 2; do
      speed=$(RAYON_NUM_THREADS=$threads "$binary" 10000 5000 "$duration" | rate)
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
    paired = [b / a for a, b in zip(ones, twos)]
    print(f"{binary}: 1 thread {one} steps/s, 2 threads {two} steps/s, {two / one:.2f}x "
          f"(round by round: median {statistics.median(paired):.2f}x, {min(paired):.2f}-{max(paired):.2f}), "
          f"{len(ones)} rounds")
'
cores "$1" "$scratch/after" "cores after"
