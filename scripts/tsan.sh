#!/usr/bin/env bash
# ThreadSanitizer run of the parallel kernels: builds the `tsan` preset (build/tsan) and runs the tests that
# drive the TBB loops with several threads ([determinism]: 1, 2 and 4 threads; [neighbor]: the parallel
# cell sort). Usage: scripts/tsan.sh [extra Catch2 test spec]
#
# Start-up: TSan needs its fixed shadow-memory layout. With a kernel whose mmap randomisation uses more
# than 28 bits (vm.mmap_rnd_bits = 32 on recent kernels), TSan binaries of GCC 12 / clang 14 segfault or
# abort at start-up ("FATAL: ThreadSanitizer: unexpected memory mapping"), and `setarch -R` does not
# help under every container runtime. Fix (root): sysctl -w vm.mmap_rnd_bits=28. This script checks it.
#
# oneTBB itself is not instrumented: TSan sees its scheduler's hand-offs only through the atomics and
# futexes it intercepts, so a report whose stack is entirely inside libtbb is a false positive; a report
# with a grainlab frame is a real race. TSAN_OPTIONS below stops at the first report.
set -euo pipefail
cd "$(dirname "$0")/.."
bits=$(sysctl -n vm.mmap_rnd_bits 2>/dev/null || echo unknown)
if [[ "$bits" != unknown && "$bits" -gt 28 ]]; then
  echo "tsan.sh: vm.mmap_rnd_bits = $bits; TSan needs <= 28. As root: sysctl -w vm.mmap_rnd_bits=28" >&2
  exit 2
fi
cmake --preset tsan
cmake --build --preset tsan --target grainlab_tests
export TSAN_OPTIONS="${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1}"
spec="${1:-[determinism],[neighbor]}"
build/tsan/tests/grainlab_tests "$spec"
