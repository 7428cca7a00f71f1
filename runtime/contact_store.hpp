#pragma once
/// @file contact_store.hpp
/// @brief Persistent contact lists: CSR candidates with history, carried across rebuilds by merging
/// rows sorted by stable keys (no hash maps, no locks, no per-particle cap).
#include <cstdint>
#include <vector>

#include "kernels/views.hpp"

namespace grainlab {

/// Ball–ball half list, its partner-side transpose, load slots, history and per-step results.
struct BallBallContacts {
  std::vector<std::uint32_t> row_begin;  ///< N + 1
  std::vector<std::uint32_t> partner;
  std::vector<std::uint32_t> owner;
  std::vector<std::uint32_t> partner_row_begin;  ///< N + 1
  std::vector<std::uint32_t> partner_contact;
  std::vector<std::uint32_t> load_begin;     ///< N + 1 (see PairListView)
  std::vector<std::uint32_t> partner_slot;   ///< per contact
  std::vector<ContactHistory> history;       ///< per contact
  std::vector<double> overlap;               ///< per contact, this step; −1 when open, m
  std::vector<ContactLoad> load;             ///< 2 per contact: owner's and partner's slot

  std::uint32_t size() const { return static_cast<std::uint32_t>(partner.size()); }
  PairListView pairs() const {
    return {row_begin.data(), partner.data(), owner.data(), load_begin.data(), partner_slot.data()};
  }
  /// Force of contact c on its partner (piece 2), N: read from the owner's slot.
  Vec3 force_on_partner(std::uint32_t c) const { return -load[partner_row_begin[owner[c]] + c].force; }
  PartnerListView partners() const { return {partner_row_begin.data(), partner_contact.data()}; }
};

/// Ball–wall candidates in CSR by ball, with history and per-step results.
struct BallWallContacts {
  std::vector<std::uint32_t> row_begin;  ///< N + 1
  std::vector<std::uint32_t> ball;
  std::vector<std::uint32_t> wall;
  std::vector<ContactHistory> history;
  std::vector<WallContactResult> result;

  std::uint32_t size() const { return static_cast<std::uint32_t>(ball.size()); }
  WallListView view() const { return {row_begin.data(), ball.data(), wall.data()}; }
};

/// Rows of an old contact list, sorted within each row by a stable key, as the history merge reads them.
struct KeyedRows {
  const std::uint32_t* row_begin = nullptr;
  const std::uint32_t* key = nullptr;
  const ContactHistory* history = nullptr;
};

/// Carry history from `old_rows` into a new list: new row r corresponds to old row `old_row_of[r]`
/// (nullptr: the same row). Within a row both key lists are ascending, so one linear merge per row
/// finds every surviving contact. New contacts start from zero history.
void carry_history(std::uint32_t rows, const std::uint32_t* new_row_begin, const std::uint32_t* new_key,
                   const std::uint32_t* old_row_of, const KeyedRows& old_rows, ContactHistory* new_history);

/// Build the partner-side transpose (counting sort by partner, contacts in ascending order per row) and
/// the load slots: owner slot of contact c = partner_row_begin[owner] + c, partner slot = row_begin[j+1] + k
/// for the k-th entry of the partner rows.
void build_partner_rows(std::uint32_t n_particles, BallBallContacts& c);

}  // namespace grainlab
