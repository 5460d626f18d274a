#!/usr/bin/env python3
"""The README's whole-process timing: `skyrelay run` of a scenario, start to
exit, for several builds taken in turn (each round runs every build once in
each mode), so that all of them see the same machine.

    python3 scripts/whole-run.py [--rounds N] [--scenario FILE] BINARY...

Two modes: `fresh` writes a new run directory each time; `force` replaces
the previous run's files in one directory (`--force`), which adds the
kernel's work of dropping the old files (about 3.4 MB for the paper run;
since `AtomicFile::commit_aside`, on a thread beside the last renames).
Prints, per mode and build, the median and the fastest run in ms and the
median's speed-up over the first build. The files of every build are
compared with the first build's: they must be identical (the summary's
own timing of the run aside).
"""

import argparse
import filecmp
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

MODES = ("fresh", "force")
FILES = ("trajectory.csv", "events.jsonl", "scene.json", "summary.json")
# The summary's timing of the run itself differs from run to run.
TIMINGS = ("wall_time", "steps_per_second")


def same(a: str, b: str) -> bool:
    if os.path.basename(a) != "summary.json":
        return filecmp.cmp(a, b, shallow=False)
    with open(a) as fa, open(b) as fb:
        ja, jb = json.load(fa), json.load(fb)
    for key in TIMINGS:
        ja.pop(key, None)
        jb.pop(key, None)
    return ja == jb


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("binaries", nargs="+", help="skyrelay binaries; the first is the reference")
    parser.add_argument("--rounds", type=int, default=40)
    root_dir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    parser.add_argument("--scenario", default=os.path.join(root_dir, "scenarios", "paper.toml"))
    args = parser.parse_args()
    binaries = [os.path.abspath(b) for b in args.binaries]
    work = tempfile.mkdtemp(prefix="skyrelay-whole-run-")
    try:
        def run(i: int, out: str, force: bool) -> float:
            command = [binaries[i], "run", args.scenario, "--out", out, "--quiet"] + (["--force"] if force else [])
            started = time.perf_counter()
            subprocess.run(command, check=True)
            return time.perf_counter() - started

        forced = [os.path.join(work, f"{i}-force") for i in range(len(binaries))]
        for i, out in enumerate(forced):
            run(i, out, False)
        for i, out in enumerate(forced[1:], start=1):
            for name in FILES:
                if not same(os.path.join(forced[0], name), os.path.join(out, name)):
                    print(f"{binaries[i]}: {name} differs from {binaries[0]}'s", file=sys.stderr)
                    return 1
        times = {(i, m): [] for i in range(len(binaries)) for m in MODES}
        for r in range(args.rounds):
            for i in range(len(binaries)):
                fresh = os.path.join(work, f"{i}-fresh")
                times[(i, "fresh")].append(run(i, fresh, False))
                shutil.rmtree(fresh)
                times[(i, "force")].append(run(i, forced[i], True))
        for mode in MODES:
            reference = statistics.median(times[(0, mode)])
            for i, binary in enumerate(binaries):
                t = times[(i, mode)]
                median = statistics.median(t)
                print(
                    f"{mode:5}  {binary}: median {median * 1e3:6.1f} ms, fastest {min(t) * 1e3:6.1f} ms,"
                    f" {reference / median:.2f}x the first"
                )
    finally:
        shutil.rmtree(work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
