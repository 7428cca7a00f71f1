#!/usr/bin/env bash
# ThreadSanitizer run of the parallel kernels: builds the `tsan` preset (build/tsan) and runs the tests that
# drive the TBB loops with several threads ([determinism]: 1, 2 and 4 threads; [neighbor]: the parallel
# cell sort). Usage: scripts/tsan.sh [extra Catch2 test spec]
#
# Start-up (measured on this VM, kernel 6.18): with vm.mmap_rnd_bits = 32 every TSan binary (GCC 12 and
# clang 14) dies at start-up with "FATAL: ThreadSanitizer: unexpected memory mapping", with or without
# `setarch -R`; with vm.mmap_rnd_bits = 28 they run. Fix (root, not persistent across reboots):
#   sysctl -w vm.mmap_rnd_bits=28      (persist: echo vm.mmap_rnd_bits=28 > /etc/sysctl.d/90-tsan.conf)
# This script refuses to run with more than 28 bits.
#
# Limitation (measured): Debian's oneTBB (libtbb.so) is not instrumented, so TSan does not see the
# happens-before edges of TBB's task hand-off. A probe of runtime/parallel.hpp (parallel_for_blocks with
# per-index writes, deterministic_reduce) gives ~99 reports without any race, some at the probe's own
# per-index writes; suppressing TBB frames (race:oneapi/tbb/...) also hides a deliberate race, because
# every worker stack passes through TBB. Reports from this script are therefore only leads; a clean result
# needs a oneTBB built with -fsanitize=thread (not a Debian package). TSAN_OPTIONS below keeps going
# (halt_on_error=0) and writes the reports to build/tsan/tsan.log.*.
set -euo pipefail
cd "$(dirname "$0")/.."
bits=$(sysctl -n vm.mmap_rnd_bits 2>/dev/null || echo unknown)
if [[ "$bits" != unknown && "$bits" -gt 28 ]]; then
  echo "tsan.sh: vm.mmap_rnd_bits = $bits; TSan needs <= 28. As root: sysctl -w vm.mmap_rnd_bits=28" >&2
  exit 2
fi
cmake --preset tsan
cmake --build --preset tsan --target grainlab_tests
export TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=0:exitcode=0:log_path=build/tsan/tsan.log}"
spec="${1:-[determinism],[neighbor]}"
rm -f build/tsan/tsan.log.*
build/tsan/tests/grainlab_tests "$spec"
shopt -s nullglob
logs=(build/tsan/tsan.log.*)
echo "tsan.sh: ${#logs[@]} report file(s); $(cat /dev/null "${logs[@]}" | grep -c 'WARNING: ThreadSanitizer') report(s);" \
  "$(cat /dev/null "${logs[@]}" | grep -A3 'WARNING: ThreadSanitizer' | grep -c 'grainlab::') with a grainlab frame at the top"
