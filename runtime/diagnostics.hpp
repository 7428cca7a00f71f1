#pragma once
/// @file diagnostics.hpp
/// @brief State measures: energies, equilibrium ratios (docs/physics.md §5.5), coordination numbers (§7.4),
/// solid volume and void ratio (§5.6), overlap ratios. Read-only; computed from the last force pass.
#include <cstdint>

#include "runtime/simulation.hpp"

namespace grainlab {

struct Diagnostics {
  double kinetic_energy = 0.0;      ///< ½ Σ (m v² + I ω²) with the true masses, J
  double ratio_average = 0.0;       ///< R_avg = Σ F_u / Σ F_a (PFC 5 `ratio-average`)
  double ratio_maximum = 0.0;       ///< R_max = max F_u / mean F_a
  double ratio_local = 0.0;         ///< R_loc = max (F_u / F_a)
  double ratio_pfc4 = 0.0;          ///< R4 = mean F_u over balls / mean |F_c| over active contacts
  std::uint64_t ball_contacts = 0;  ///< C: active ball–ball contacts
  std::uint64_t wall_contacts = 0;  ///< C_w: active ball–wall contacts
  std::uint64_t balls_without_contact = 0;  ///< N0 (ball–ball contacts)
  std::uint64_t balls_with_one_contact = 0;  ///< N1 (ball–ball contacts)
  double coordination = 0.0;            ///< Z = 2C/N
  double coordination_with_walls = 0.0; ///< Z_w = (2C + C_w)/N
  double mechanical_coordination = 0.0; ///< Z_m = (2C − N1)/(N − N0 − N1) (Thornton 2000)
  double contacts_per_particle = 0.0;   ///< C/N
  double solid_volume = 0.0;            ///< Σ 4/3 π R³, m³
  double lens_volume = 0.0;             ///< Σ overlap lens volumes of active ball–ball contacts, m³
  double max_overlap_ratio = 0.0;       ///< max δ / min(R1, R2) over active ball–ball contacts
  double mean_overlap_ratio = 0.0;
};

Diagnostics compute_diagnostics(const Simulation& sim);

/// Lens volume of two spheres overlapping at centre distance d (docs/physics.md §5.6), m³.
double lens_volume(double r1, double r2, double d);

/// e = (V_cell − V_s)/V_s.
inline double void_ratio(double cell_volume, double solid_volume) { return (cell_volume - solid_volume) / solid_volume; }

}  // namespace grainlab
