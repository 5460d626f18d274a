#!/usr/bin/env bash
# Regenerates the shipped LSPI policy (policies/lspi-router.json and its
# learner statistics policies/lspi-router.stats) and every table of
# docs/lspi.md, collected in WORK_DIR/tables.md:
#   - 200 training scenarios (seed 1), held-out sets of 50 (seed 2) and 100
#     (seed 3) scenarios;
#   - 200 training episodes (seed 1);
#   - routers compared on the held-out sets, the paper scenario and the
#     shipped scenarios: frozen and learning on, with and without the
#     shield, from the policy and from scratch;
#   - learning across missions with `skyrelay fly`: from scratch over the
#     200 training scenarios (shielded and bare), and on from the shipped
#     policy over the 50 held-out ones (no forgetting, and forgetting 0.999);
#   - the gentler action set (accel = 0.3 m/s^2) and its effort.
#
#   scripts/train-policy.sh [WORK_DIR]     (default: runs/policy; about 5 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-runs/policy}"
cargo build --release -p skyrelay-cli
bin=target/release/skyrelay
rm -rf "$work"
mkdir -p "$work"
"$bin" generate --count 200 --seed 1 --out "$work/train" -q
"$bin" generate --count 50 --seed 2 --out "$work/eval" -q
"$bin" generate --count 100 --seed 3 --out "$work/eval3" -q
"$bin" train "$work/train" --episodes 200 --seed 1 --out policies/lspi-router.json \
    --curve "$work/lspi-router.curve.csv" --force | tee "$work/train.txt"
# The policy just written is embedded in the binary: rebuild before comparing.
cargo build --release -p skyrelay-cli
policy=policies/lspi-router.json
routers=(--router potential --router lspi --router lspi-bare --router "lspi-online:$policy"
    --router "lspi-online-bare:$policy" --router lspi-online --router lspi-online-bare)
"$bin" compare "$work/eval" "${routers[@]}" -q --out "$work/compare-eval"
"$bin" compare scenarios/paper.toml "${routers[@]}" -q --out "$work/compare-paper"
"$bin" compare "$work/eval3" --router potential --router lspi --router lspi-bare \
    --router "lspi-online:$policy" -q --out "$work/compare-eval3"
"$bin" compare scenarios --router potential --router lspi --router lspi-bare -q --out "$work/compare-shipped"

# Learning across missions.
mkdir -p "$work/fly-scratch" "$work/fly-scratch-bare" "$work/fly-on" "$work/fly-on-forgetting" "$work/gentle"
"$bin" fly "$work/train" --policy none --learn --seed 1 --out "$work/fly-scratch/router.json" \
    --force > "$work/fly-scratch.txt"
"$bin" fly "$work/train" --policy none --learn --no-shield --seed 1 \
    --out "$work/fly-scratch-bare/router.json" --force > "$work/fly-scratch-bare.txt"
"$bin" fly "$work/eval" --policy "$policy" --learn --seed 1 --out "$work/fly-on/router.json" \
    --force > "$work/fly-on.txt"
"$bin" fly "$work/eval" --policy "$policy" --learn --seed 1 --forgetting 0.999 \
    --out "$work/fly-on-forgetting/router.json" --force > "$work/fly-on-forgetting.txt"

# Effort: a gentler action set.
printf '[lspi]\naccel = 0.3\n' > "$work/gentle.toml"
"$bin" train "$work/train" --episodes 200 --seed 1 --config "$work/gentle.toml" \
    --out "$work/gentle/router.json" --force > "$work/gentle.txt"
"$bin" compare "$work/eval" --router potential --router lspi --router "lspi:$work/gentle/router.json" \
    --router "lspi-bare:$work/gentle/router.json" -q --out "$work/compare-gentle"

# Every table in one file: the columns docs/lspi.md quotes.
columns() { cut -d'|' -f2-8,14 "$1"; }
{
    echo "## Held-out, 50 scenarios (generate --seed 2)"; columns "$work/compare-eval/compare.md"; echo
    echo "## Held-out, 100 scenarios (generate --seed 3)"; columns "$work/compare-eval3/compare.md"; echo
    echo "## Paper scenario"; columns "$work/compare-paper/compare.md"; echo
    echo "## Shipped scenarios"; columns "$work/compare-shipped/compare.md"; echo
    echo "## Effort: accel = 0.3 m/s^2, 50 held-out scenarios"; columns "$work/compare-gentle/compare.md"; echo
    echo "## Training"; sed -n '/connected/,/^$/p' "$work/train.txt"; echo
    for f in fly-scratch fly-scratch-bare fly-on fly-on-forgetting; do
        echo "## $f"; grep -E "flew|first|last" "$work/$f.txt"; echo
    done
} > "$work/tables.md"
echo "wrote $work/tables.md"
