#pragma once
/// @file snapshot.hpp
/// @brief Plain inputs of the micro-mechanical analyses (docs/physics.md §7): grains in stable-id order and the
/// active contacts, built by hand in tests or copied from a Simulation by the adapters below.
#include <cstdint>
#include <vector>

#include "kernels/vec3.hpp"

namespace grainlab {

class Simulation;

/// Grains in stable-id order: entry k is the grain with id k, so two snapshots of one run line up
/// (displacement increments, particle columns) whatever the engine's cell-order permutation did.
struct GrainState {
  std::vector<Vec3> position;  ///< m
  std::vector<Vec3> velocity;  ///< m/s (may be empty when no analysis needs it)
  std::vector<double> radius;  ///< m

  std::uint32_t size() const { return static_cast<std::uint32_t>(position.size()); }
};

/// One active ball–ball contact (docs/physics.md §0): grain1 is piece 1, grain2 piece 2 (indices into GrainState).
struct BallContact {
  std::uint32_t grain1 = 0, grain2 = 0;
  Vec3 point;   ///< contact point x_c = x1 + (R1 − δ/2) n, m
  Vec3 normal;  ///< unit normal from piece 1 towards piece 2
  Vec3 force;   ///< F_c, the force on piece 2 (−F_c acts on piece 1), N
  double overlap = 0.0;  ///< δ ≥ 0, m

  /// F_n = F_c · n, N; positive in compression.
  double normal_force() const { return dot(force, normal); }
  /// Shear part F_c − F_n n, N.
  Vec3 shear_force() const { return force - normal_force() * normal; }
};

/// One active ball–wall contact: the grain is piece 1, the wall piece 2.
struct WallContact {
  std::uint32_t grain = 0;
  std::uint32_t wall = 0;  ///< plane index, or mesh wall group index when `mesh`
  bool mesh = false;
  Vec3 point;  ///< contact point x_c, m
  Vec3 force;  ///< F_c, the force on the wall (−F_c acts on the grain), N
  double overlap = 0.0;  ///< m
};

/// Active contacts of one state, ball–ball sorted by (grain1, grain2), ball–wall by (grain, mesh, wall).
struct ContactList {
  std::vector<BallContact> ball_ball;
  std::vector<WallContact> ball_wall;
};

/// Positions, velocities and radii of the simulation's grains in id order.
GrainState grain_state(const Simulation& sim);

/// Active ball–ball, ball–plane and ball–mesh contacts of the last force pass, with grains named by id.
ContactList contact_list(const Simulation& sim);

/// Number of active contacts (ball–ball ends and wall contacts) of each grain.
struct GrainContactCounts {
  std::vector<std::uint32_t> ball;  ///< ball–ball contacts of grain k
  std::vector<std::uint32_t> wall;  ///< ball–wall contacts of grain k
};
/// Throws InputError if a contact names a grain ≥ grain_count.
GrainContactCounts grain_contact_counts(std::uint32_t grain_count, const ContactList& contacts);

}  // namespace grainlab
