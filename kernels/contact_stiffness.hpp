#pragma once
/// @file contact_stiffness.hpp
/// @brief Per-material-pair contact properties and their resolution into per-contact parameters:
/// stiffness given directly (kn, ks) or from PFC's deformability method (E*, κ*; docs/physics.md §1.3).
#include <cmath>

#include "kernels/contact_rolling_linear.hpp"

namespace grainlab {

/// Contact properties of one material pair (ball–ball or ball–wall), as read from the config.
struct MaterialPair {
  double kn = 0.0;            ///< fixed normal stiffness, N/m (used when emod == 0)
  double ks = 0.0;            ///< fixed shear stiffness, N/m (used when emod == 0)
  double emod = 0.0;          ///< effective modulus E*, Pa (> 0 selects the deformability method)
  double kratio = 1.0;        ///< κ* = kn/ks for the deformability method
  double friction = 0.0;      ///< μ
  double rolling_friction = 0.0;  ///< μr (0: linear model)
  double normal_damping_ratio = 0.0;  ///< βn
  double shear_damping_ratio = 0.0;   ///< βs
  int dashpot_mode = kDashpotFull;
};

constexpr double kPi = 3.14159265358979323846;

/// Ball–ball: kn = π E* r̄²/L with r̄ = min(R1,R2), L = R1+R2; R̄ = R1R2/(R1+R2); kr = ks R̄².
/// Masses enter only through the dashpots (m_c = m1 m2/(m1+m2)); `WithDashpots = false` skips them (the
/// force pass picks it at setup when no material pair has a dashpot, saving two square roots per contact).
template <bool WithDashpots = true>
inline RollingLinearParams resolve_ball_ball(const MaterialPair& m, double r1, double r2, double inv_mass1,
                                             double inv_mass2) {
  RollingLinearParams p;
  const double inv_sum = 1.0 / (r1 + r2);  // one division serves R̄ and kn
  p.rolling_radius = r1 * r2 * inv_sum;
  const double rmin = r1 < r2 ? r1 : r2;
  const double kn_deformability = kPi * m.emod * rmin * rmin * inv_sum;
  // Selects, not branches: the force pass vectorises over contacts.
  p.kn = m.emod > 0.0 ? kn_deformability : m.kn;
  p.ks = m.emod > 0.0 ? kn_deformability / m.kratio : m.ks;
  p.friction = m.friction;
  p.rolling_friction = m.rolling_friction;
  p.kr = p.ks * p.rolling_radius * p.rolling_radius;
  p.dashpot_mode = m.dashpot_mode;
  if constexpr (WithDashpots) {
    const double reduced_mass = 1.0 / (inv_mass1 + inv_mass2);
    p.normal_dashpot = 2.0 * m.normal_damping_ratio * std::sqrt(reduced_mass * p.kn);
    p.shear_dashpot = 2.0 * m.shear_damping_ratio * std::sqrt(reduced_mass * p.ks);
  } else {
    (void)inv_mass1;
    (void)inv_mass2;
  }
  return p;
}

/// Ball–wall: the wall has no radius, so r̄ = L = R and kn = π E* R; R̄ = R; m_c = m_ball.
template <bool WithDashpots = true>
inline RollingLinearParams resolve_ball_wall(const MaterialPair& m, double r, double inv_mass) {
  RollingLinearParams p;
  p.rolling_radius = r;
  const double kn_deformability = kPi * m.emod * r;
  p.kn = m.emod > 0.0 ? kn_deformability : m.kn;
  p.ks = m.emod > 0.0 ? kn_deformability / m.kratio : m.ks;
  p.friction = m.friction;
  p.rolling_friction = m.rolling_friction;
  p.kr = p.ks * r * r;
  p.dashpot_mode = m.dashpot_mode;
  if constexpr (WithDashpots) {
    const double mass = 1.0 / inv_mass;
    p.normal_dashpot = 2.0 * m.normal_damping_ratio * std::sqrt(mass * p.kn);
    p.shear_dashpot = 2.0 * m.shear_damping_ratio * std::sqrt(mass * p.ks);
  } else {
    (void)inv_mass;
  }
  return p;
}

}  // namespace grainlab
