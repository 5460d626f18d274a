#!/usr/bin/env bash
# Regenerates the tables of docs/coverage.md: every built-in router against
# the coverage bound (the physical limit of any single router) on the two
# held-out sets and on a hard set where the bound is below 1 (5-8 sensors,
# coverage radius 0.7 m). The mec gains were tuned on the training set
# (generate --seed 1), never on these.
#
#   scripts/coverage-table.sh [WORK_DIR]     (default: runs/coverage; about 2 minutes)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-runs/coverage}"
cargo build --release -q -p skyrelay-cli
bin=target/release/skyrelay
rm -rf "$work"
mkdir -p "$work"
"$bin" generate --count 100 --seed 2 --out "$work/eval2" -q
"$bin" generate --count 100 --seed 3 --out "$work/eval3" -q
"$bin" generate --count 50 --seed 7 --sensors 5..8 --out "$work/big" -q
mkdir -p "$work/hard"
for f in "$work"/big/*.toml; do
    sed 's/^coverage_radius = .*/coverage_radius = 0.7/' "$f" > "$work/hard/$(basename "$f")"
done
# The learned router measured from the enclosing circle's centre instead
# of the centroid (docs/coverage.md), shipped as policies/lspi-router-mec.json;
# it was trained like the shipped default policy:
#   skyrelay generate --count 200 --seed 1 --out train
#   printf '[lspi]\nreference = "mec"\n' > lspi-mec.toml
#   skyrelay train train --episodes 200 --seed 1 --config lspi-mec.toml --out policies/lspi-router-mec.json
mec_policy=policies/lspi-router-mec.json
routers=(--router potential --router centroid --router mec --router lspi --router lspi-bare
    --router "lspi:$mec_policy" --router "lspi-bare:$mec_policy")
for set in eval2 eval3 hard; do
    "$bin" compare "$work/$set" "${routers[@]}" -q --out "$work/compare-$set"
done
"$bin" compare scenarios/paper.toml "${routers[@]}" -q --out "$work/compare-paper"
{
    for set in eval2 eval3 hard paper; do
        echo "## $set"
        cut -d'|' -f2,4,5,7,8,12,13 "$work/compare-$set/compare.md"
        echo
    done
} > "$work/tables.md"
echo "wrote $work/tables.md"
