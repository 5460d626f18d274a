#!/usr/bin/env bash
# Draws every image that docs/figures.md, docs/lspi.md and the README show,
# from runs made here, into docs/figures/:
#   paper-{top,view3d,reward,distances}.png   the paper run's four figures
#   column-{top,distances}.png                the same, --layout column
#   overlay-{top,reward,distances}.png        three routers on the paper scenario
#   paper-animation.gif                       `skyrelay animate` (5 fps, 2x)
#   trap-pocket-guided-top.png                a trap with roadmap guidance
#   network-occluded-{top,distances}.png      two routers relaying round a wall
#                                             under line of sight (docs/network.md)
#   compare.png, sweep.png                    `compare` and `sweep` figures
#   lspi-learning-curve.png                   the shipped policy's training
#                                             (scripts/train-policy.sh's run,
#                                             repeated here without touching
#                                             policies/)
#   replay.png                                the replay in headless Chromium,
#                                             when chromium and node are installed
#
#   scripts/figures-gallery.sh [WORK_DIR]     (default: runs/gallery; about 2 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-runs/gallery}"
fig=docs/figures
cargo build --release -q -p skyrelay-cli
bin=target/release/skyrelay
mkdir -p "$work" "$fig"

for router in potential mec lspi; do
  "$bin" run scenarios/paper.toml --router "$router" --out "$work/paper-$router" --force -q
done
"$bin" plot "$work/paper-potential" --force -q
for f in top view3d reward distances; do cp "$work/paper-potential/$f.png" "$fig/paper-$f.png"; done
"$bin" plot "$work/paper-potential" --at 60 --layout column --out "$work/column" --force -q
for f in top distances; do cp "$work/column/$f.png" "$fig/column-$f.png"; done
"$bin" plot "$work/paper-potential" "$work/paper-mec" "$work/paper-lspi" --out "$work/overlay" --force -q
for f in top reward distances; do cp "$work/overlay/$f.png" "$fig/overlay-$f.png"; done
"$bin" animate "$work/paper-potential" --out "$fig/paper-animation.gif" --fps 5 --speed 2 --force -q

"$bin" run scenarios/trap-pocket.toml --set sensors.guidance=roadmap --out "$work/trap-guided" --force --plot -q
cp "$work/trap-guided/top.png" "$fig/trap-pocket-guided-top.png"

"$bin" run scenarios/occluded.toml --out "$work/occluded" --force -q
"$bin" plot "$work/occluded" --at 3,30 --force -q
for f in top distances; do cp "$work/occluded/$f.png" "$fig/network-occluded-$f.png"; done

"$bin" generate --count 20 --seed 2 --out "$work/generated" --force -q
"$bin" compare "$work/generated" --router potential --router mec --router lspi --out "$work/compare" --force -q
cp "$work/compare/compare.png" "$fig/compare.png"
"$bin" sweep sweeps/coverage-radius.toml --out "$work/sweep" --force -q
cp "$work/sweep/sweep.png" "$fig/sweep.png"

mkdir -p "$work/policy"
"$bin" generate --count 200 --seed 1 --out "$work/train" --force -q
"$bin" train "$work/train" --episodes 200 --seed 1 --out "$work/policy/lspi-router.json" --force -q
cp "$work/policy/lspi-router.learning-curve.png" "$fig/lspi-learning-curve.png"

if command -v chromium >/dev/null 2>&1 && command -v node >/dev/null 2>&1; then
  "$bin" view "$work/paper-potential" --force -q
  (cd tests/browser && npm ci --no-audit --no-fund --loglevel=error)
  node tests/browser/replay.test.mjs "$work/paper-potential/replay.html" "$work" > /dev/null
  cp "$work/replay-moved.png" "$fig/replay.png"
else
  echo "chromium or node missing: docs/figures/replay.png not redrawn" >&2
fi
echo "wrote $fig/"
