#!/usr/bin/env bash
# The README's large-team table: steps per second of the `scale` example
# (L sensors on a 1 m grid, L/2 obstacles) over
# SECONDS of simulated time, on one and two threads, the best of RUNS runs,
# with peak memory. Each size is run on one and on two threads in turn, and,
# with a second binary (an earlier build of the example), each run of this
# build alternates with one of that one, so that what is compared sees the
# same machine.
#
#   scripts/scale-table.sh [SECONDS [RUNS [OTHER_SCALE_BINARY]]]
#
# Prints "threads sensors obstacles steps/s VmHWM(kB) [other steps/s]".
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-10}
runs=${2:-3}
other=${3:-}
cargo build --release -q -p skyrelay --example scale
this=target/release/examples/scale
rate() { sed -E 's/.* ([0-9]+) steps\/s.*VmHWM:\s+([0-9]+) kB/\1 \2/'; }
for l in 125 250 500 1000 2000 4000 8000 10000 16000; do
  for threads in 1 2; do
    r=$((l / 2))
    best=0 best_other=0 memory=0
    for _ in $(seq "$runs"); do
      read -r steps memory < <(RAYON_NUM_THREADS=$threads "$this" "$l" "$r" "$seconds" | rate)
      if [ "$steps" -gt "$best" ]; then best=$steps; fi
      if [ -n "$other" ]; then
        read -r steps _ < <(RAYON_NUM_THREADS=$threads "$other" "$l" "$r" "$seconds" | rate)
        if [ "$steps" -gt "$best_other" ]; then best_other=$steps; fi
      fi
    done
    echo "$threads $l $r $best $memory${other:+ $best_other}"
  done
done | sort -s -n -k1,1
