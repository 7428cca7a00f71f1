#pragma once
/// @file prefetch.hpp
/// @brief Cache prefetch hints for the kernels' scattered and many-stream loads. No effect on results; a
/// no-op where the compiler has no prefetch builtin (a stdpar GPU build may define them away).
#include <cstddef>

#if defined(__GNUC__)
#define GRAINLAB_PREFETCH(address) __builtin_prefetch((address), 0, 3)
#define GRAINLAB_PREFETCH_FOR_WRITE(address) __builtin_prefetch((address), 1, 3)
#else
#define GRAINLAB_PREFETCH(address) ((void)(address))
#define GRAINLAB_PREFETCH_FOR_WRITE(address) ((void)(address))
#endif

namespace grainlab {
/// Doubles per 64-byte cache line: the stride of a prefetch sweep over a contiguous range.
constexpr std::size_t kDoublesPerCacheLine = 8;
}  // namespace grainlab
