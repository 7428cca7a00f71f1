#pragma once
/// @file zones.hpp
/// @brief Zone void ratio along the height (docs/physics.md §7.5, Q17): n horizontal slabs of a cylindrical cell
/// of radius R, the solid of each grain split between slabs by exact spherical slices.
#include <cstdint>
#include <vector>

#include "runtime/analysis/snapshot.hpp"

namespace grainlab {

/// Volume of the part of a sphere (centre height zc, radius r) between the planes z = z_lo and z = z_hi, m³:
/// π [r² (u2 − u1) − (u2³ − u1³)/3] with u1 = max(z_lo, zc − r) − zc, u2 = min(z_hi, zc + r) − zc (0 if u2 ≤ u1).
double sphere_slab_volume(double zc, double r, double z_lo, double z_hi);

struct ZoneVoidRatio {
  double z_bottom = 0.0, z_top = 0.0;  ///< m
  double zone_volume = 0.0;   ///< π R² (z_top − z_bottom), m³
  double solid_volume = 0.0;  ///< Σ_p V_p ∩ slab, m³
  double void_ratio = 0.0;    ///< (V_zone − V_s)/V_s (infinite for an empty zone)
  double normalised_void_ratio = 0.0;  ///< void_ratio / e_tot
};

struct ZoneProfile {
  std::vector<ZoneVoidRatio> zones;  ///< bottom to top
  double total_volume = 0.0;         ///< π R² H, m³
  double total_solid_volume = 0.0;   ///< Σ 4/3 π r³ over all grains, m³
  double void_ratio = 0.0;           ///< e_tot
};

/// `zones` equal slabs between z_bottom and z_top in a cell of radius cell_radius (lens corrections are not
/// subtracted: δ/R ~ 1e-3). Throws InputError for zones = 0, z_top ≤ z_bottom or cell_radius ≤ 0.
ZoneProfile zone_void_ratios(const GrainState& grains, double z_bottom, double z_top, std::uint32_t zones,
                             double cell_radius);

}  // namespace grainlab
