#include "runtime/contact_store.hpp"

#include "runtime/parallel.hpp"

namespace grainlab {

void BallBallContacts::resize_results() {
  for (auto& r : owner_load) r.assign(balls(), 0.0);
  partner_load.assign(std::size_t{kPartnerLoad} * size(), 0.0);
  overlap.assign(size(), -1.0);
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
  std::vector<std::uint32_t> counts(n, 0);
  for (std::uint32_t j : c.partner) ++counts[j];
  exclusive_scan_counts(counts, c.partner_row_begin);
  c.partner_contact.resize(c.partner.size());
  std::vector<std::uint32_t> cursor(c.partner_row_begin.begin(), c.partner_row_begin.end() - 1);
  for (std::uint32_t k = 0; k < c.size(); ++k) c.partner_contact[cursor[c.partner[k]]++] = k;
}

}  // namespace grainlab
