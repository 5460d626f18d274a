#!/usr/bin/env bash
# Regenerates the shipped LSPI policy and its results table (docs/lspi.md):
# 200 training scenarios (seed 1), 50 + 100 held-out evaluation scenarios
# (seeds 2 and 3),
# 200 training episodes (seed 1), then the comparison with the potential
# router on the held-out sets, the paper scenario and the shipped scenarios.
#
#   scripts/train-policy.sh [WORK_DIR]     (default: runs/policy)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-runs/policy}"
cargo build --release -p skyrelay-cli
bin=target/release/skyrelay
rm -rf "$work"
"$bin" generate --count 200 --seed 1 --out "$work/train"
"$bin" generate --count 50 --seed 2 --out "$work/eval"
"$bin" generate --count 100 --seed 3 --out "$work/eval3"
"$bin" train "$work/train" --episodes 200 --seed 1 --out policies/lspi-router.json \
    --curve "$work/lspi-router.curve.csv" --force
# The policy just written is embedded in the binary: rebuild before comparing.
cargo build --release -p skyrelay-cli
"$bin" compare "$work/eval" --router potential --router lspi --router lspi-online --out "$work/compare-eval"
"$bin" compare "$work/eval3" --router potential --router lspi --out "$work/compare-eval3"
"$bin" compare scenarios/paper.toml --router potential --router lspi --out "$work/compare-paper"
"$bin" compare scenarios --router potential --router lspi --out "$work/compare-shipped"
