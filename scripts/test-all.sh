#!/usr/bin/env bash
# Every test suite: the Rust workspace, then the Python package built from
# this checkout into a fresh virtual environment (maturin, numpy,
# gymnasium, pettingzoo, pytest and ray from PyPI) and its tests, including
# the ones that compare it with the CLI.
#
#   scripts/test-all.sh            (VENV=DIR to choose where the environment goes)
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== Rust: cargo test --workspace"
cargo test --workspace

echo "== Python bindings: lint (their own cargo workspace)"
# In the main target directory: the dependencies the two workspaces build
# alike are checked once.
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}" cargo clippy --manifest-path crates/skyrelay-py/Cargo.toml --all-targets -q -- -D warnings

echo "== Python: build and install ./python into a fresh virtual environment"
venv="${VENV:-target/python-venv}"
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
"$venv/bin/python" -m pip install -q "./python[test,ray]"

echo "== Python: pytest"
# The CLI built by cargo test, for the tests that compare with it.
SKYRELAY_BIN="$PWD/target/debug/skyrelay" "$venv/bin/python" -m pytest python/tests -q
