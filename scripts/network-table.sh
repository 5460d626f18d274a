#!/usr/bin/env bash
# docs/network.md's table: every controller on the shipped network scenarios
# and on relay-chain variants (the base's reach and the targets moved),
# through `skyrelay compare`, which flies every router with the router
# named; then 20 generated networks per link model (means). Release build;
# about two minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p skyrelay-cli
bin=target/release/skyrelay
out=${1:-runs/network-table}
mkdir -p "$out"
routers=(--router potential --router centroid --router mec --router lambda2 --router lspi)
row() { # label, then compare's arguments
    local label=$1
    shift
    "$bin" compare "$@" "${routers[@]}" --out "$out/$label" --force -q
    python3 - "$out/$label/compare.csv" "$label" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
cells = [f"{float(r['connected_fraction_mean']):.3f} / {float(r['reward_mean']):.2f}" for r in rows]
print(f"| {sys.argv[2]} | " + " | ".join(cells) + " |")
PY
}
echo "| scenario | potential | centroid | mec | lambda2 | lspi |"
echo "|---|---|---|---|---|---|"
row relay-chain scenarios/relay-chain.toml
row relay-chain-base-2.2m scenarios/relay-chain.toml --set comms.base_range=2.2
row relay-chain-base-3m scenarios/relay-chain.toml --set comms.base_range=3.0
row relay-chain-target-east scenarios/relay-chain.toml --set 'target.1.center=[1.4, 0.3]'
row two-groups scenarios/two-groups.toml
row occluded scenarios/occluded.toml
# Generated networks: 20 scenarios each, 2-3 routers, 1-2 groups.
for comms in los path_loss; do
    "$bin" generate --count 20 --seed 5 --routers 2..3 --groups 1..2 --comms "$comms" --out "$out/gen-$comms" --force -q
    row "generated-$comms" "$out/gen-$comms"
done
