#!/usr/bin/env bash
# Quick start (1): install what is missing, build the release preset, run the main job on its built-in
# default. Extra arguments go to `grainlab run` (e.g. --threads 2, --out DIR, --set key=value).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release --target grainlab
exec build/release/grainlab run "$@"
