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
# Why the TSan build runs the parallel phases on std::threads (GRAINLAB_STD_THREAD_BACKEND, set by the preset):
# Debian's oneTBB (libtbb.so) is not instrumented, so TSan cannot see the happens-before edges of TBB's task
# hand-off; measured with the TBB backend, a probe of runtime/parallel.hpp without any race gave ~99 false
# reports, and suppressing TBB frames also hid a deliberate race. With the std::thread backend the kernels'
# loops, blocks and per-index writes are exactly those of the release build, only the scheduler differs
# (thread start and join are edges TSan knows), so a report is a real race in grainlab's code.
# The script first runs a hidden probe with a deliberate race ([tsan-probe]) and fails unless TSan reports it,
# then runs the parallel tests and fails on any report. TSAN_OPTIONS keeps going (halt_on_error=0) and writes
# the reports to build/tsan/tsan.log.*.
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
spec="${1:-[determinism],[neighbor],[physics],[mesh_contact],[diagnostics],[servo]}"
count_reports() { shopt -s nullglob; local logs=(build/tsan/tsan.log.*); cat /dev/null "${logs[@]}" | grep -c 'WARNING: ThreadSanitizer' || true; }

rm -f build/tsan/tsan.log.*
build/tsan/tests/grainlab_tests "[tsan-probe]" >/dev/null
probe=$(count_reports)
if [[ "$probe" -lt 1 ]]; then
  echo "tsan.sh: FAIL: the deliberate race of [tsan-probe] was not reported; TSan is not watching the parallel phases" >&2
  exit 1
fi
echo "tsan.sh: probe: the deliberate race was reported ($probe report(s)), as it must be"

rm -f build/tsan/tsan.log.*
build/tsan/tests/grainlab_tests "$spec"
reports=$(count_reports)
echo "tsan.sh: $reports ThreadSanitizer report(s) for $spec"
if [[ "$reports" -ne 0 ]]; then
  echo "tsan.sh: FAIL: see build/tsan/tsan.log.*" >&2
  exit 1
fi
