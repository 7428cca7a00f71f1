#pragma once
/// @file contact_store.hpp
/// @brief Persistent contact lists: CSR candidates with history, carried across rebuilds by merging
/// rows sorted by stable keys (no hash maps, no locks, no per-particle cap).
#include <array>
#include <cstdint>
#include <vector>

#include "kernels/views.hpp"

namespace grainlab {

/// Resize `v` to n entries. A buffer too small is replaced by one 5 % larger than needed, not doubled as
/// std::vector would grow it, and not exactly n either: contact counts creep up from rebuild to rebuild,
/// and every fresh buffer costs a page fault per 4 KiB the first time it is written (serial in the kernel;
/// measured cost in bench/README.md). Entries kept or added are unspecified.
void resize_with_headroom(std::vector<double>& v, std::size_t n);

/// History columns of a contact list (F_s x, y, z, then M_r x, y, z), one entry per contact, stored one
/// after the other in one buffer (column k starts at k × contacts). One buffer, so that a rebuild can
/// hand it on to another array of six doubles per contact instead of freeing and allocating (page faults).
struct HistoryColumns {
  std::vector<double> values;  ///< 6 × contacts
  std::size_t contacts = 0;

  /// Size for n contacts (entries unspecified: carry_history overwrites every one).
  void resize(std::size_t n) {
    resize_with_headroom(values, 6 * n);
    contacts = n;
  }
  void release() {
    std::vector<double>().swap(values);
    contacts = 0;
  }
  HistoryView view() const {
    HistoryView v;
    for (int k = 0; k < 6; ++k) v.column[k] = const_cast<double*>(values.data()) + k * contacts;
    return v;
  }
  ContactHistory at(std::uint32_t c) const { return load_history(view(), c); }
};

/// Ball–ball half list, its partner-side transpose, history and per-step results.
struct BallBallContacts {
  std::vector<std::uint32_t> row_begin;  ///< N + 1
  std::vector<std::uint32_t> partner;
  std::vector<std::uint32_t> owner;
  std::vector<std::uint32_t> partner_row_begin;  ///< N + 1
  std::vector<std::uint32_t> partner_contact;
  HistoryColumns history;
  /// Balls per slab (PairListView::slab_balls), set at each build from the pairs' index spread.
  std::uint32_t slab_balls = 0;
  /// Per ball, the three load sums of PairResultView::ball_load (lane k at k × kLoadRecord × balls()).
  std::vector<double> ball_load;
  std::vector<double> partner_load;  ///< per contact: force (3) and moment (3) on the partner
  std::vector<double> overlap;       ///< this step, m; −1 when open
  std::vector<double> staged;        ///< scratch of the two-stage force pass (runtime/phases.cpp), else empty

  std::uint32_t size() const { return static_cast<std::uint32_t>(partner.size()); }
  /// Balls the rows cover (0 before the first build).
  std::uint32_t balls() const { return row_begin.empty() ? 0u : static_cast<std::uint32_t>(row_begin.size() - 1); }
  PairListView pairs() const { return {row_begin.data(), partner.data(), owner.data(), slab_balls}; }
  PartnerListView partners() const { return {partner_row_begin.data(), partner_contact.data()}; }
  PairResultView results() const {
    PairResultView v;
    for (std::size_t lane = 0; lane < kLoadLanes; ++lane)
      v.ball_load[lane] = const_cast<double*>(ball_load.data()) + std::size_t{kLoadRecord} * balls() * lane;
    v.partner_load = const_cast<double*>(partner_load.data());
    v.overlap = const_cast<double*>(overlap.data());
    return v;
  }
  bool active(std::uint32_t c) const { return overlap[c] >= 0.0; }
  /// Force of contact c on its partner (piece 2), N.
  Vec3 force_on_partner(std::uint32_t c) const { return record_force(partner_load.data(), c); }
  /// Size the per-step result arrays after the rows changed (results zero, all contacts open) and set the
  /// slab width from the pairs.
  void resize_results();
};

/// Per-step result columns of a wall contact list: force on the wall (3), moment on the ball (3),
/// contact point (3), overlap (−1 when open), kn.
struct WallResultColumns {
  std::array<std::vector<double>, 11> column;

  WallResultView view() const {
    WallResultView v;
    for (int k = 0; k < 3; ++k) {
      v.force_on_wall[k] = const_cast<double*>(column[k].data());
      v.moment_on_ball[k] = const_cast<double*>(column[3 + k].data());
      v.contact_point[k] = const_cast<double*>(column[6 + k].data());
    }
    v.overlap = const_cast<double*>(column[9].data());
    v.kn = const_cast<double*>(column[10].data());
    return v;
  }
  /// Size for n contacts: zero results, every contact open.
  void resize(std::size_t n) {
    for (auto& c : column) c.assign(n, 0.0);
    column[9].assign(n, -1.0);
  }
  void release() { for (auto& c : column) std::vector<double>().swap(c); }
  bool active(std::uint32_t c) const { return column[9][c] >= 0.0; }
  Vec3 force_on_wall(std::uint32_t c) const { return {column[0][c], column[1][c], column[2][c]}; }
};

/// Ball–wall candidates in CSR by ball, with history and per-step results.
struct BallWallContacts {
  std::vector<std::uint32_t> row_begin;  ///< N + 1
  std::vector<std::uint32_t> ball;
  std::vector<std::uint32_t> wall;
  HistoryColumns history;
  WallResultColumns result;

  std::uint32_t size() const { return static_cast<std::uint32_t>(ball.size()); }
  WallListView view() const { return {row_begin.data(), ball.data(), wall.data()}; }
  WallResultView results() const { return result.view(); }
  bool active(std::uint32_t c) const { return result.active(c); }
  Vec3 force_on_wall(std::uint32_t c) const { return result.force_on_wall(c); }
};

/// Rows of an old contact list, sorted within each row by a stable key, as the history merge reads them.
struct KeyedRows {
  const std::uint32_t* row_begin = nullptr;
  const std::uint32_t* key = nullptr;
  HistoryView history;
};

/// Carry history from `old_rows` into a new list: new row r corresponds to old row `old_row_of[r]`
/// (nullptr: the same row). Within a row both key lists are ascending, so one linear merge per row
/// finds every surviving contact. New contacts start from zero history.
void carry_history(std::uint32_t rows, const std::uint32_t* new_row_begin, const std::uint32_t* new_key,
                   const std::uint32_t* old_row_of, const KeyedRows& old_rows, const HistoryView& new_history);

/// Build the partner-side transpose (contacts in ascending order per partner row), one task per range of
/// partners (runtime/contact_store.cpp).
void build_partner_rows(std::uint32_t n_particles, BallBallContacts& c);

}  // namespace grainlab
