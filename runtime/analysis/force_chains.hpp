#pragma once
/// @file force_chains.hpp
/// @brief Force-chain data (docs/physics.md §7.7): one centre-to-centre segment per selected ball–ball contact,
/// with its normal and shear force, for the VTP/PNG writers (this module draws nothing).
#include <cstdint>
#include <vector>

#include "runtime/analysis/snapshot.hpp"

namespace grainlab {

enum class ChainSelection {
  all,         ///< every active ball–ball contact
  above_mean,  ///< the strong network: F_n > ⟨F_n⟩
};

struct ForceChainSegment {
  std::uint32_t grain1 = 0, grain2 = 0;  ///< ids (piece 1, piece 2)
  Vec3 x1, x2;        ///< grain centres, m
  Vec3 point;         ///< contact point, m
  Vec3 normal;        ///< unit, from grain1 to grain2
  double normal_force = 0.0;  ///< F_n, N, compression positive
  double shear_force = 0.0;   ///< |F_s|, N
};

struct ForceChains {
  std::uint64_t contacts = 0;        ///< active ball–ball contacts considered
  double mean_normal_force = 0.0;    ///< ⟨F_n⟩ over them, N
  std::vector<ForceChainSegment> segments;  ///< the selected ones, in contact-list order
};

/// Throws InputError when a contact names a grain outside the state.
ForceChains force_chains(const GrainState& grains, const ContactList& contacts,
                         ChainSelection selection = ChainSelection::all);

}  // namespace grainlab
