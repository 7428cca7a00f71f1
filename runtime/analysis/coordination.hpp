#pragma once
/// @file coordination.hpp
/// @brief The four coordination numbers of docs/physics.md §7.4 (Q14), from counts (shared with
/// compute_diagnostics) or from a contact list, optionally for a subset of grains (a measurement sphere).
#include <cstdint>
#include <vector>

#include "runtime/analysis/snapshot.hpp"

namespace grainlab {

struct CoordinationNumbers {
  std::uint64_t grains = 0;             ///< N (grains counted)
  std::uint64_t ball_contact_ends = 0;  ///< Σ ball–ball contacts per grain (= 2C for the whole set)
  std::uint64_t wall_contacts = 0;      ///< C_w
  std::uint64_t without_contact = 0;    ///< N0 (ball–ball contacts)
  std::uint64_t with_one_contact = 0;   ///< N1 (ball–ball contacts)
  double coordination = 0.0;            ///< Z = 2C/N
  double coordination_with_walls = 0.0; ///< Z_w = (2C + C_w)/N (PFC measure definition)
  double mechanical_coordination = 0.0; ///< Z_m = (2C − N1)/(N − N0 − N1) (Thornton 2000), 0 if no grain has ≥ 2
  double contacts_per_grain = 0.0;      ///< C/N = Z/2
};

/// The four numbers from counts; all zero when grains = 0.
CoordinationNumbers coordination_from_counts(std::uint64_t grains, std::uint64_t ball_contact_ends,
                                             std::uint64_t wall_contacts, std::uint64_t without_contact,
                                             std::uint64_t with_one_contact);

/// Over grains whose `selected[k]` is non-zero (all grains when `selected` is empty); a grain's contacts
/// all count, whether or not the partner is selected. Throws InputError for a selection of the wrong size.
CoordinationNumbers coordination_numbers(std::uint32_t grain_count, const ContactList& contacts,
                                         const std::vector<char>& selected = {});

}  // namespace grainlab
