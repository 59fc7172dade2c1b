#!/usr/bin/env bash
# Runs every test: the Rust core (cargo test) and the Python suite (pytest) against
# the installed package. Usage: bash tests/run.sh [pytest args...]
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install -q -r tests/requirements.txt
echo "== cargo test (Rust core)"
cargo test --release
echo "== pytest (Python package, CLI, real data in ../shared/data)"
python3 -m pytest tests "$@"
