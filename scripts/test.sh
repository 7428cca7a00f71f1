#!/usr/bin/env bash
# Quick start (2): install what is missing, build the release preset and run the whole test suite.
# `scripts/test.sh asan` does the same under AddressSanitizer + UndefinedBehaviorSanitizer.
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"
scripts/install-deps.sh
cmake --preset "$preset"
cmake --build --preset "$preset"
ctest --preset "$preset"
