#pragma once
/// @file parallel.hpp
/// @brief The one place that chooses how phases run in parallel: C++17 parallel algorithms
/// (std::execution, oneTBB backend in libstdc++) over blocks of an index range, and deterministic
/// reductions over a fixed block decomposition (the result never depends on the thread count).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <execution>
#include <iterator>
#include <vector>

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

/// Run f(begin, end) over [0, n) in blocks of `block`, in parallel.
template <class F>
void parallel_for_blocks(std::size_t n, F&& f, std::size_t block = kBlock) {
  const std::size_t blocks = (n + block - 1) / block;
  std::for_each(std::execution::par, IndexIterator(0), IndexIterator(blocks), [&](std::size_t b) {
    const std::size_t begin = b * block;
    f(begin, std::min(n, begin + block));
  });
}

/// Deterministic reduction: partial(begin, end) over fixed blocks, combined left to right in block order.
template <class T, class Partial, class Combine>
T deterministic_reduce(std::size_t n, T identity, Partial&& partial, Combine&& combine,
                       std::size_t block = kReduceBlock) {
  const std::size_t blocks = (n + block - 1) / block;
  std::vector<T> parts(blocks, identity);
  std::for_each(std::execution::par, IndexIterator(0), IndexIterator(blocks), [&](std::size_t b) {
    const std::size_t begin = b * block;
    parts[b] = partial(begin, std::min(n, begin + block));
  });
  T total = identity;
  for (const T& v : parts) total = combine(total, v);
  return total;
}

/// Exclusive prefix sum of counts into offsets (offsets.size() == counts.size() + 1). Serial: it runs
/// once per neighbour rebuild over N entries, a negligible cost next to the search itself.
inline void exclusive_scan_counts(const std::vector<std::uint32_t>& counts, std::vector<std::uint32_t>& offsets) {
  offsets.resize(counts.size() + 1);
  std::uint64_t acc = 0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    offsets[i] = static_cast<std::uint32_t>(acc);
    acc += counts[i];
  }
  offsets[counts.size()] = static_cast<std::uint32_t>(acc);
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

}  // namespace grainlab
