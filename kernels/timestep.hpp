#pragma once
/// @file timestep.hpp
/// @brief PFC stiffness-based timestep estimate per body (docs/physics.md §2.3).
#include <cmath>
#include <cstdint>

#include "kernels/contact_stiffness.hpp"
#include "kernels/views.hpp"

namespace grainlab {

/// Summed contact stiffnesses of one body.
struct BodyStiffness {
  double translational = 0.0;  ///< Σ max(kn, ks)/corr(β)², N/m
  double rotational = 0.0;     ///< Σ (ks ℓ² + kr), N·m/rad
  std::uint32_t contacts = 0;
};

/// Dashpot correction of the effective stiffness, corr(β) = sqrt(1+β²) − β.
inline double dashpot_correction(const MaterialPair& m) {
  const double beta = m.normal_damping_ratio > m.shear_damping_ratio ? m.normal_damping_ratio : m.shear_damping_ratio;
  return std::sqrt(1.0 + beta * beta) - beta;
}

inline void add_contact_stiffness(BodyStiffness& s, const MaterialPair& m, const RollingLinearParams& c, double arm) {
  const double corr = dashpot_correction(m);
  s.translational += (c.kn > c.ks ? c.kn : c.ks) / (corr * corr);
  s.rotational += c.ks * arm * arm + c.kr;
  ++s.contacts;
}

/// Stiffness of ball i over its active ball–ball contacts (owner row and partner row).
inline BodyStiffness gather_body_stiffness(const ParticleView& p, std::uint32_t i, const PairListView& pairs,
                                           const PartnerListView& partners, const double* pair_overlap,
                                           const MaterialTableView& mat) {
  BodyStiffness s;
  const double ri = p.radius[i];
  auto add_pair = [&](std::uint32_t j, double overlap) {
    const MaterialPair& m = mat.ball_ball[p.material[i] * mat.ball_materials + p.material[j]];
    add_contact_stiffness(s, m, resolve_ball_ball(m, ri, p.radius[j], p.inv_mass[i], p.inv_mass[j]), ri - 0.5 * overlap);
  };
  for (std::uint32_t c = pairs.row_begin[i]; c < pairs.row_begin[i + 1]; ++c)
    if (pair_overlap[c] >= 0.0) add_pair(pairs.partner[c], pair_overlap[c]);
  for (std::uint32_t k = partners.row_begin[i]; k < partners.row_begin[i + 1]; ++k) {
    const std::uint32_t c = partners.contact[k];
    if (pair_overlap[c] < 0.0) continue;
    add_pair(pairs.owner[c], pair_overlap[c]);
  }
  return s;
}

/// Add the active wall contacts of ball i from one wall list; `wall_material[w]` is wall w's material.
inline void add_wall_stiffness(BodyStiffness& s, const ParticleView& p, std::uint32_t i, const WallListView& walls,
                               const double* wall_overlap, const std::uint32_t* wall_material,
                               const MaterialTableView& mat) {
  const double ri = p.radius[i];
  for (std::uint32_t c = walls.row_begin[i]; c < walls.row_begin[i + 1]; ++c) {
    if (wall_overlap[c] < 0.0) continue;
    const MaterialPair& m = mat.ball_wall[p.material[i] * mat.wall_materials + wall_material[walls.wall[c]]];
    add_contact_stiffness(s, m, resolve_ball_wall(m, ri, p.inv_mass[i]), ri - 0.5 * wall_overlap[c]);
  }
}

/// Critical timestep of one body, min(sqrt(m/k_tran), sqrt(I/k_rot)); +inf without contacts.
inline double body_critical_timestep(double mass, double inertia, const BodyStiffness& s) {
  if (s.contacts == 0) return INFINITY;
  double dt = std::sqrt(mass / s.translational);
  if (s.rotational > 0.0) {
    const double dt_rot = std::sqrt(inertia / s.rotational);
    if (dt_rot < dt) dt = dt_rot;
  }
  return dt;
}

}  // namespace grainlab
