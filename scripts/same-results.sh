#!/usr/bin/env bash
# Checks that two builds of `skyrelay` give the same results, byte for byte:
# every shipped scenario with each integrator, generated scenarios, an LSPI
# run, figures, replay pages and a comparison of routers. Only the measured
# wall time (and steps per second) may differ.
#
# Usage: scripts/same-results.sh OLD_BINARY NEW_BINARY
#   e.g. git worktree add /tmp/old HEAD~1 && (cd /tmp/old && cargo build --release -p skyrelay-cli)
#        scripts/same-results.sh /tmp/old/target/release/skyrelay target/release/skyrelay
set -euo pipefail
cd "$(dirname "$0")/.."
old="$1"
new="$2"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

# Writes everything one binary produces into $2.
produce() {
    local bin="$1" out="$2"
    mkdir -p "$out"
    sed 's/controller = "potential"/controller = "lspi"/' scenarios/paper.toml > "$work/paper-lspi.toml"
    local files=(scenarios/*.toml "$work/paper-lspi.toml")
    # Generated scenarios are drawn by the new binary for both, so that a
    # change in how files are written does not hide a change in results.
    "$NEW_BINARY" generate --count 6 --seed 3 --obstacles 8..14 --out "$work/gen" -q --force
    files+=("$work"/gen/*.toml)
    for f in "${files[@]}"; do
        local n
        n="$(basename "$f" .toml)"
        "$bin" run "$f" --out "$out/$n" -q --plot
        "$bin" view "$out/$n" -q
        for m in rk4 dopri5; do
            "$bin" run "$f" --out "$out/$n-$m" --integrator "$m" -q
        done
    done
    "$bin" compare scenarios/paper.toml --router potential --router lspi --router lspi-online --out "$out/compare" -q
    # What is measured, not computed.
    find "$out" -name summary.json -exec sed -i '/"wall_time"\|"steps_per_second"/d' {} +
    find "$out" -name replay.html -exec sed -i 's/"wall_time":[^,]*,"steps_per_second":[^,}]*//' {} +
}

NEW_BINARY="$new"
produce "$old" "$work/old"
produce "$new" "$work/new"
if diff -r -q "$work/old" "$work/new"; then
    echo "same results: $(find "$work/new" -type f | wc -l) files identical (wall time aside)"
else
    echo "results differ (the files above)" >&2
    exit 1
fi
