#pragma once
/// @file particle_store.hpp
/// @brief Owning structure-of-arrays storage of spheres with stable ids (HOOMD tags / reverse tags).
#include <cstdint>
#include <vector>

#include "kernels/views.hpp"

namespace grainlab {

/// SoA sphere storage. Index order may change (cell-order permutation); `id` never does, and
/// `index_of_id[id]` always gives the current index.
class ParticleStore {
 public:
  /// Append a sphere at rest; returns its id. radius in m, density in kg/m³.
  std::uint32_t add(const Vec3& position, double radius, double density, std::uint32_t material = 0);

  std::uint32_t size() const { return static_cast<std::uint32_t>(x.size()); }
  ParticleView view();
  /// Read-only use of the same view (kernels never write through it on a const store).
  ParticleView view() const { return const_cast<ParticleStore*>(this)->view(); }

  /// Reorder every per-particle array so that new index k holds old index new_to_old[k].
  void permute(const std::vector<std::uint32_t>& new_to_old);

  /// Inertial mass and moment of inertia of index i, kg and kg m² (may be scaled, docs/physics.md §2.4).
  void set_inertial_mass(std::uint32_t i, double inertial_mass);

  double moment_of_inertia(std::uint32_t i) const { return 0.4 * mass[i] * radius[i] * radius[i]; }

  std::vector<double> x, y, z, vx, vy, vz, wx, wy, wz;
  std::vector<double> radius, mass, inv_mass, inv_inertia;
  std::vector<double> ref_x, ref_y, ref_z;
  std::vector<std::uint32_t> id, material, index_of_id;
};

}  // namespace grainlab
