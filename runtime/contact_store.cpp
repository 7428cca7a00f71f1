#include "runtime/contact_store.hpp"

#include <algorithm>

#include "runtime/parallel.hpp"

namespace grainlab {

void resize_with_headroom(std::vector<double>& v, std::size_t n) {
  if (n > v.capacity()) {
    std::vector<double>().swap(v);  // nothing to keep: no copy into the new buffer
    v.reserve(n + n / 20);
  }
  v.resize(n);
}

namespace {
constexpr std::size_t kFillBlock = std::size_t{1} << 16;  // 512 KiB of doubles per task

void fill_parallel(std::vector<double>& v, double value) {
  parallel_for_blocks(v.size(), [&](std::size_t b, std::size_t e) { std::fill(v.begin() + b, v.begin() + e, value); },
                      kFillBlock);
}

// Up to this many threads the partner transpose is one serial counting sort: the parallel one scans each
// contact about three times twice over (6–9× the work at one thread, bench_neighbor), which pays from about
// ten threads. Both give the same rows.
constexpr std::size_t kSerialTransposeThreads = 8;

// The largest |owner − partner| index distance of the pairs.
std::uint32_t owner_partner_spread(const BallBallContacts& c) {
  return deterministic_reduce(
      c.partner.size(), std::uint32_t{0},
      [&](std::size_t b, std::size_t e) {
        std::uint32_t m = 0;
        for (std::size_t k = b; k < e; ++k) m = std::max(m, index_distance(c.owner[k], c.partner[k]));
        return m;
      },
      [](std::uint32_t a, std::uint32_t b) { return std::max(a, b); });
}

// Balls per slab: more than the largest |owner − partner| index distance of the pairs.
std::uint32_t slab_width(const BallBallContacts& c) {
  const std::uint32_t spread = owner_partner_spread(c);
  // At least kBlock balls, so that slabs stay tasks worth scheduling when the pairs are very local; then
  // widened to an even number of equal slabs where there are two or more (two or four threads share
  // them evenly). From the pairs alone, so the same for every thread count.
  const std::size_t n = c.balls();
  const std::size_t narrowest = std::max<std::size_t>(spread + 1, kBlock);
  std::size_t slabs = n / narrowest;
  if (slabs >= 2) slabs -= slabs % 2;
  if (slabs < 2) return static_cast<std::uint32_t>(std::max<std::size_t>(narrowest, 1));
  return static_cast<std::uint32_t>((n + slabs - 1) / slabs);
}
}  // namespace

void BallBallContacts::resize_results() {
  slab_balls = slab_width(*this);
  // Same size from build to build: re-used, not re-allocated (see resize_with_headroom).
  resize_with_headroom(ball_load, kLoadLanes * kLoadRecord * balls());
  fill_parallel(ball_load, 0.0);
  // These buffers are the previous history's and overlaps': re-used, not re-allocated (see resize_with_headroom).
  resize_with_headroom(partner_load, std::size_t{kLoadRecord} * size());
  fill_parallel(partner_load, 0.0);
  resize_with_headroom(overlap, size());
  fill_parallel(overlap, -1.0);
}

void carry_history(std::uint32_t rows, const std::uint32_t* new_row_begin, const std::uint32_t* new_key,
                   const std::uint32_t* old_row_of, const KeyedRows& old_rows, const HistoryView& new_history) {
  parallel_for_blocks(rows, [&](std::size_t rb, std::size_t re) {
    for (std::size_t r = rb; r < re; ++r) {
      const std::uint32_t o = old_row_of ? old_row_of[r] : static_cast<std::uint32_t>(r);
      std::uint32_t a = old_rows.row_begin[o];
      const std::uint32_t a_end = old_rows.row_begin[o + 1];
      for (std::uint32_t c = new_row_begin[r]; c < new_row_begin[r + 1]; ++c) {
        while (a < a_end && old_rows.key[a] < new_key[c]) ++a;
        const bool survived = a < a_end && old_rows.key[a] == new_key[c];
        store_history(new_history, c, survived ? load_history(old_rows.history, a) : ContactHistory{});
      }
    }
  });
}

void build_partner_rows(std::uint32_t n, BallBallContacts& c) {
  if (planned_threads() <= kSerialTransposeThreads) {
    // Counting sort by partner: ≈ 2 ns a contact, cheaper than the parallel version below on few threads.
    std::vector<std::uint32_t> counts(n, 0);
    for (std::uint32_t j : c.partner) ++counts[j];
    exclusive_scan_counts(counts, c.partner_row_begin);
    c.partner_contact.resize(c.partner.size());
    std::vector<std::uint32_t> cursor(c.partner_row_begin.begin(), c.partner_row_begin.end() - 1);
    for (std::uint32_t k = 0; k < c.size(); ++k) c.partner_contact[cursor[c.partner[k]]++] = k;
    return;
  }
  // One task per range of `width` partners: their contacts are owned by balls at most `spread` indices
  // away, and rows are in owner order, so they lie in one contiguous range of contacts, which the task
  // scans twice (count, then fill in contact order). No two tasks write the same partner row.
  const std::size_t spread = owner_partner_spread(c);
  const std::size_t width = std::max<std::size_t>(spread + 1, kBlock);
  const std::uint32_t* partner = c.partner.data();
  const std::uint32_t* row_begin = c.row_begin.data();
  const auto contacts_of = [&](std::size_t jb, std::size_t je) {
    const std::size_t lo = jb > spread ? jb - spread : 0, hi = std::min<std::size_t>(n, je + spread);
    return std::pair<std::uint32_t, std::uint32_t>{row_begin[lo], row_begin[hi]};
  };
  const auto scanned = [&](std::size_t jb, std::size_t je) {
    const auto [cb, ce] = contacts_of(jb, je);
    return static_cast<double>(ce - cb);
  };
  std::vector<std::uint32_t> counts(n, 0);
  parallel_for_blocks(
      n,
      [&](std::size_t jb, std::size_t je) {
        const auto [cb, ce] = contacts_of(jb, je);
        for (std::uint32_t k = cb; k < ce; ++k)
          if (partner[k] >= jb && partner[k] < je) ++counts[partner[k]];
      },
      width, scanned);
  exclusive_scan_counts(counts, c.partner_row_begin);
  c.partner_contact.resize(c.partner.size());
  parallel_for_blocks(
      n,
      [&](std::size_t jb, std::size_t je) {
        const auto [cb, ce] = contacts_of(jb, je);
        std::uint32_t* cursor = counts.data();  // this task's rows: reused as their fill cursors
        for (std::size_t j = jb; j < je; ++j) cursor[j] = c.partner_row_begin[j];
        for (std::uint32_t k = cb; k < ce; ++k)
          if (partner[k] >= jb && partner[k] < je) c.partner_contact[cursor[partner[k]]++] = k;
      },
      width, scanned);
}

}  // namespace grainlab
