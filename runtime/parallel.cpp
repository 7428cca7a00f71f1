#include "runtime/parallel.hpp"

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <algorithm>
#include <thread>

namespace grainlab {

ThreadLimit::ThreadLimit(std::size_t threads)
    : control_(new tbb::global_control(tbb::global_control::max_allowed_parallelism, threads)) {}

ThreadLimit::~ThreadLimit() { delete static_cast<tbb::global_control*>(control_); }

std::size_t available_threads() {
  return tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
}

std::size_t planned_threads() {
  const WorkSpanLog* log = detail::work_span_log;
  return log != nullptr && log->planned_threads > 0 ? log->planned_threads : available_threads();
}

namespace {
constexpr std::size_t kSortRun = 1024;  // keys per task of the sort

/// How many of the first k keys of merge(a, b) come from a (unique keys): the co-rank of k.
std::size_t merge_corank(std::size_t k, const std::uint64_t* a, std::size_t na, const std::uint64_t* b,
                         std::size_t nb) {
  std::size_t lo = k > nb ? k - nb : 0, hi = std::min(k, na);
  while (lo < hi) {
    const std::size_t i = lo + (hi - lo) / 2;  // i from a, k − i from b
    if (a[i] < b[k - i - 1]) lo = i + 1;       // a[i] belongs among the first k too
    else hi = i;
  }
  return lo;
}
}  // namespace

void parallel_sort_keys(std::vector<std::uint64_t>& keys) {
  const std::size_t n = keys.size();
  if (n <= kSortRun) {
    std::sort(keys.begin(), keys.end());
    return;
  }
  parallel_for_blocks(n, [&](std::size_t b, std::size_t e) { std::sort(keys.begin() + b, keys.begin() + e); },
                      kSortRun);
  std::vector<std::uint64_t> buffer(n);
  std::uint64_t* from = keys.data();
  std::uint64_t* to = buffer.data();
  // Runs of `width` keys merged in pairs; 2 width is a multiple of kSortRun, so no task straddles two pairs.
  for (std::size_t width = kSortRun; width < n; width *= 2) {
    parallel_for_blocks(
        n,
        [&](std::size_t out_begin, std::size_t out_end) {
          const std::size_t lo = out_begin / (2 * width) * (2 * width);
          const std::size_t mid = std::min(n, lo + width), hi = std::min(n, lo + 2 * width);
          const std::uint64_t* a = from + lo;
          const std::uint64_t* b = from + mid;
          const std::size_t na = mid - lo, nb = hi - mid;
          std::size_t i = merge_corank(out_begin - lo, a, na, b, nb);
          std::size_t j = out_begin - lo - i;
          for (std::size_t k = out_begin; k < out_end; ++k)
            to[k] = (j >= nb || (i < na && a[i] < b[j])) ? a[i++] : b[j++];
        },
        kSortRun);
    std::swap(from, to);
  }
  if (from != keys.data()) keys.swap(buffer);  // the sorted keys are in the buffer: take it, no serial copy
}

#if GRAINLAB_STD_THREAD_BACKEND
namespace detail {
void run_blocks_on_threads(std::size_t blocks, const std::function<void(std::size_t)>& body) {
  const std::size_t threads = std::min(available_threads(), blocks);
  auto share = [&](std::size_t t) {
    for (std::size_t b = t; b < blocks; b += threads) body(b);
  };
  if (threads <= 1) {
    for (std::size_t b = 0; b < blocks; ++b) body(b);
    return;
  }
  std::vector<std::thread> workers;
  for (std::size_t t = 1; t < threads; ++t) workers.emplace_back(share, t);
  share(0);
  for (std::thread& w : workers) w.join();
}
}  // namespace detail
#endif

}  // namespace grainlab
