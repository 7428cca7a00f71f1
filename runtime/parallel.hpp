#pragma once
/// @file parallel.hpp
/// @brief The one place that chooses how phases run in parallel: C++17 parallel algorithms
/// (std::execution, oneTBB backend in libstdc++) over blocks of an index range, and deterministic
/// reductions over a fixed block decomposition (the result never depends on the thread count).
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <execution>
#include <functional>
#include <iterator>
#include <vector>

#include "runtime/work_span.hpp"

namespace grainlab {

/// Random-access iterator over integers (C++17 has no std::views::iota).
class IndexIterator {
 public:
  using iterator_category = std::random_access_iterator_tag;
  using value_type = std::size_t;
  using difference_type = std::ptrdiff_t;
  using pointer = const std::size_t*;
  using reference = std::size_t;

  IndexIterator() = default;
  explicit IndexIterator(std::size_t v) : v_(v) {}
  reference operator*() const { return v_; }
  reference operator[](difference_type n) const { return v_ + static_cast<std::size_t>(n); }
  IndexIterator& operator++() { ++v_; return *this; }
  IndexIterator operator++(int) { IndexIterator t = *this; ++v_; return t; }
  IndexIterator& operator--() { --v_; return *this; }
  IndexIterator operator--(int) { IndexIterator t = *this; --v_; return t; }
  IndexIterator& operator+=(difference_type n) { v_ += static_cast<std::size_t>(n); return *this; }
  IndexIterator& operator-=(difference_type n) { v_ -= static_cast<std::size_t>(n); return *this; }
  friend IndexIterator operator+(IndexIterator a, difference_type n) { return a += n; }
  friend IndexIterator operator+(difference_type n, IndexIterator a) { return a += n; }
  friend IndexIterator operator-(IndexIterator a, difference_type n) { return a -= n; }
  friend difference_type operator-(IndexIterator a, IndexIterator b) {
    return static_cast<difference_type>(a.v_) - static_cast<difference_type>(b.v_);
  }
  friend bool operator==(IndexIterator a, IndexIterator b) { return a.v_ == b.v_; }
  friend bool operator!=(IndexIterator a, IndexIterator b) { return a.v_ != b.v_; }
  friend bool operator<(IndexIterator a, IndexIterator b) { return a.v_ < b.v_; }
  friend bool operator>(IndexIterator a, IndexIterator b) { return a.v_ > b.v_; }
  friend bool operator<=(IndexIterator a, IndexIterator b) { return a.v_ <= b.v_; }
  friend bool operator>=(IndexIterator a, IndexIterator b) { return a.v_ >= b.v_; }

 private:
  std::size_t v_ = 0;
};

/// Block size of per-particle and per-contact phases. Writes are per index, so it affects speed only.
constexpr std::size_t kBlock = 256;
/// Block size of reductions: fixed, so the summation tree never depends on the thread count.
constexpr std::size_t kReduceBlock = 2048;

#if GRAINLAB_STD_THREAD_BACKEND
namespace detail {
/// body(b) for every b in [0, blocks) on available_threads() std::threads (block b on thread b mod T), joined
/// before returning. Only the ThreadSanitizer build uses it: Debian's oneTBB is not instrumented, so TSan cannot
/// see TBB's task hand-off, while thread start and join are edges it knows — races in the kernels stay visible,
/// false reports from TBB's scheduler go away.
void run_blocks_on_threads(std::size_t blocks, const std::function<void(std::size_t)>& body);
}  // namespace detail
#endif

namespace detail {
template <class Body>
void run_blocks(std::size_t blocks, Body& body) {
#if GRAINLAB_STD_THREAD_BACKEND
  run_blocks_on_threads(blocks, body);
#else
  std::for_each(std::execution::par, IndexIterator(0), IndexIterator(blocks), body);
#endif
}

/// Counted units of a block when the call site names none: one.
struct OneUnit {
  double operator()(std::size_t) const { return 1.0; }
};

/// for_each_block with a WorkSpanLog installed: each task's time into its own slot, then its units. Tasks
/// are timed by the steady clock (tens of ns a call; the thread CPU clock costs about 1.4 µs here, too much
/// next to a task of a few µs); a task preempted on a busy machine is rare and falls out of the median
/// over repeats.
template <class Body, class Units>
void run_blocks_logged(WorkSpanLog& log, std::size_t blocks, Body& body, Units& units) {
  WorkSpanLog::Region& region = log.open_region(blocks);
  double* seconds = region.seconds.data();
  auto timed = [&](std::size_t b) {
    const auto start = std::chrono::steady_clock::now();
    body(b);
    seconds[b] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  run_blocks(blocks, timed);
  for (std::size_t b = 0; b < blocks; ++b) region.units[b] = units(b);
}
}  // namespace detail

/// body(b) for every block index b in [0, blocks), in parallel, in any order. `units(b)`, evaluated after
/// every task has run and only while work/span is recorded (work_span.hpp), is block b's cost in counted
/// units (contacts, balls, ...).
template <class Body, class Units = detail::OneUnit>
void for_each_block(std::size_t blocks, Body&& body, Units units = Units{}) {
  if (detail::work_span_log != nullptr) {
    detail::run_blocks_logged(*detail::work_span_log, blocks, body, units);
    return;
  }
  detail::run_blocks(blocks, body);
}

/// Counted units of a block of parallel_for_blocks when the call site names none: its elements.
struct ElementUnits {
  double operator()(std::size_t begin, std::size_t end) const { return static_cast<double>(end - begin); }
};

/// Run f(begin, end) over [0, n) in blocks of `block`, in parallel; `units(begin, end)`: see for_each_block.
template <class F, class Units = ElementUnits>
void parallel_for_blocks(std::size_t n, F&& f, std::size_t block = kBlock, Units units = Units{}) {
  const std::size_t blocks = (n + block - 1) / block;
  for_each_block(
      blocks,
      [&](std::size_t b) {
        const std::size_t begin = b * block;
        f(begin, std::min(n, begin + block));
      },
      [&](std::size_t b) { return units(b * block, std::min(n, b * block + block)); });
}

/// Sort 64-bit keys ascending in parallel: runs of kSortRun keys sorted by one task each, then rounds of
/// pairwise merges, each round split into tasks of kSortRun output keys placed by co-rank (binary search),
/// all through for_each_block, so every part of the sort is a task that work/span sees. Keys are unique, so
/// the result is the one sorted order whatever the thread count.
void parallel_sort_keys(std::vector<std::uint64_t>& keys);

/// Deterministic reduction: partial(begin, end) over fixed blocks, combined left to right in block order.
template <class T, class Partial, class Combine>
T deterministic_reduce(std::size_t n, T identity, Partial&& partial, Combine&& combine,
                       std::size_t block = kReduceBlock) {
  const std::size_t blocks = (n + block - 1) / block;
  std::vector<T> parts(blocks, identity);
  for_each_block(
      blocks,
      [&](std::size_t b) {
        const std::size_t begin = b * block;
        parts[b] = partial(begin, std::min(n, begin + block));
      },
      [&](std::size_t b) { return ElementUnits{}(b * block, std::min(n, b * block + block)); });
  T total = identity;
  for (const T& v : parts) total = combine(total, v);
  return total;
}

/// Exclusive prefix sum of counts into offsets (offsets.size() == counts.size() + 1), in parallel: block sums,
/// their prefix (one per kReduceBlock entries), then each block's offsets. Integer sums, so exact.
inline void exclusive_scan_counts(const std::vector<std::uint32_t>& counts, std::vector<std::uint32_t>& offsets) {
  const std::size_t n = counts.size();
  offsets.resize(n + 1);
  const std::size_t blocks = (n + kReduceBlock - 1) / kReduceBlock;
  std::vector<std::uint64_t> start(blocks + 1, 0);
  const auto block_end = [&](std::size_t b) { return std::min(n, (b + 1) * kReduceBlock); };
  for_each_block(blocks, [&](std::size_t b) {
    std::uint64_t sum = 0;
    for (std::size_t i = b * kReduceBlock; i < block_end(b); ++i) sum += counts[i];
    start[b + 1] = sum;
  });
  for (std::size_t b = 0; b < blocks; ++b) start[b + 1] += start[b];
  for_each_block(blocks, [&](std::size_t b) {
    std::uint64_t acc = start[b];
    for (std::size_t i = b * kReduceBlock; i < block_end(b); ++i) {
      offsets[i] = static_cast<std::uint32_t>(acc);
      acc += counts[i];
    }
  });
  offsets[n] = static_cast<std::uint32_t>(start[blocks]);
}

/// Limits the worker threads of every parallel phase for the lifetime of the object (oneTBB global control).
class ThreadLimit {
 public:
  explicit ThreadLimit(std::size_t threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  void* control_;
};

/// Threads the parallel phases may use now (respects the CPU affinity mask and any ThreadLimit).
std::size_t available_threads();

/// Threads a phase chooses its decomposition for: available_threads(), or, while work/span is recorded,
/// WorkSpanLog::planned_threads where set (the bound of the decomposition that many threads would run).
std::size_t planned_threads();

}  // namespace grainlab
