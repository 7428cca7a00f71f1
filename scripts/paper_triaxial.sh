#!/usr/bin/env bash
# The paper's four triaxial cases (dense/medium-dense × 150/300 kPa, ~10,000 grains each) in one command:
# runs the sweep assets/triaxial/paper_cases.toml (2 runs at once × 1 thread; rerun to resume or skip finished
# runs) and draws the four curves together in runs/paper_triaxial/compare_*.png. Extra arguments go to
# `grainlab sweep` (e.g. --jobs 4 --threads 2 on a bigger machine).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release --target grainlab
build/release/grainlab sweep assets/triaxial/paper_cases.toml "$@"
build/release/grainlab compare runs/paper_triaxial --out runs/paper_triaxial
