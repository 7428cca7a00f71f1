#pragma once
/// @file contact_rolling_linear.hpp
/// @brief PFC `linear` and `rrlinear` contact laws (docs/physics.md §1.1–1.4) as stateless inline functions.
///
/// Conventions (docs/physics.md §0): piece 1 and piece 2 (ball–ball: owner and partner; ball–wall: ball is
/// piece 1, wall piece 2); the unit normal n points from piece 1 to piece 2; overlap δ ≥ 0 in compression;
/// the contact force F_c acts on piece 2 and −F_c on piece 1; the rolling moment M_r acts on piece 2 and
/// −M_r on piece 1. The `linear` model is `rrlinear` with μr = 0 (then M_r ≡ 0), so both share one code path.
///
/// History read and written: ContactHistory::shear_force (F_s, N) and ContactHistory::rolling_moment
/// (M_r, N·m), both vectors in the contact plane. Kernels never allocate, throw or lock.
#include <cmath>

#include "kernels/vec3.hpp"

namespace grainlab {

/// Dashpot modes of the PFC linear model (docs/physics.md §1.2).
enum DashpotMode : int {
  kDashpotFull = 0,          ///< both dashpots always act
  kDashpotNoTension = 1,     ///< total normal force clipped to ≥ 0
  kDashpotNoSlipShear = 2,   ///< shear dashpot off while the shear spring slips
  kDashpotNoTensionNoSlip = 3
};

/// Parameters of one contact, already resolved from the material pair and the two radii.
struct RollingLinearParams {
  double kn = 0.0;                ///< normal stiffness, N/m
  double ks = 0.0;                ///< shear stiffness, N/m
  double friction = 0.0;          ///< Coulomb friction coefficient μ
  double kr = 0.0;                ///< rolling stiffness ks R̄², N·m/rad
  double rolling_friction = 0.0;  ///< μr (0 gives the plain linear model)
  double rolling_radius = 0.0;    ///< effective radius R̄, m
  double normal_dashpot = 0.0;    ///< c_n = 2 βn sqrt(m_c kn), N·s/m (0 = off)
  double shear_dashpot = 0.0;     ///< c_s = 2 βs sqrt(m_c ks), N·s/m (0 = off)
  int dashpot_mode = kDashpotFull;
};

/// Geometry of an active contact at time t.
struct ContactGeometry {
  Vec3 normal;         ///< unit normal from piece 1 to piece 2
  double overlap;      ///< δ ≥ 0, m
  double arm1;         ///< |x_c − x_1| = R1 − δ/2, m (contact point on the normal line)
  double arm2;         ///< |x_c − x_2| = R2 − δ/2, m (0 for a wall: its moment is taken about the wall's own point)
};

/// Contact history: the stored spring vectors (contact plane).
struct ContactHistory {
  Vec3 shear_force;     ///< F_s, N (acts on piece 2)
  Vec3 rolling_moment;  ///< M_r, N·m (acts on piece 2)
};

/// What one contact update produces.
struct ContactForces {
  Vec3 force_on_2;   ///< total contact force F_c on piece 2, N
  Vec3 moment_on_1;  ///< (x_c − x_1) × (−F_c) − M_r, N·m
  Vec3 moment_on_2;  ///< (x_c − x_2) × F_c + M_r, N·m
  double normal_force_spring;  ///< F_n^l = kn δ, N
  bool slip;                   ///< shear spring at the Coulomb limit
  bool rolling_slip;           ///< rolling spring at its limit
};

/// Rotation vector that carries the contact frame over one step (docs/physics.md §1.1): the tilt of the
/// normal, n_old × n_new, plus the mean spin of the pair about the new normal, φ n.
inline Vec3 frame_rotation(const Vec3& normal, const Vec3& tilt, double twist) { return tilt + twist * normal; }

/// Rotate a stored contact-plane vector by the frame rotation b and re-project it onto the contact plane.
/// The rotation is expanded to second order, v + b×v + ½ b×(b×v), whose magnitude error is O(|b|⁴) per
/// step (1e-12 at |b| = 1e-3, while quasi-static steps have |b| ≲ 1e-6): a rigid rotation of a loaded pair
/// keeps |v| without a division, a square root or a branch, so the force pass vectorises.
inline void transport_to_contact_plane(Vec3& v, const Vec3& normal, const Vec3& rotation) {
  const Vec3 bv = cross(rotation, v);
  v += bv + 0.5 * cross(rotation, bv);
  v -= dot(v, normal) * normal;
}

/// Same, from the two parts of the frame rotation (normal tilt n_old × n_new, twist angle φ in rad).
inline void transport_to_contact_plane(Vec3& v, const Vec3& normal, const Vec3& tilt, double twist) {
  transport_to_contact_plane(v, normal, frame_rotation(normal, tilt, twist));
}

/// Relative velocity of piece 2 with respect to piece 1 at the contact point (docs/physics.md §1.1).
/// For a wall, pass its surface velocity at the contact point as `v2` and zero `w2`.
inline Vec3 contact_relative_velocity(const ContactGeometry& g, const Vec3& v1, const Vec3& w1, const Vec3& v2,
                                      const Vec3& w2) {
  // x_c − x_1 = arm1 n, x_c − x_2 = −arm2 n
  return (v2 - v1) - cross(g.arm2 * w2 + g.arm1 * w1, g.normal);
}

/// Coulomb-limited update of a spring vector: returns true when the trial value exceeded the limit.
/// Written as a select (no branch) so that loops over contacts vectorise.
inline bool limit_magnitude(Vec3& v, double limit) {
  const double m2 = norm2(v);
  const bool slip = m2 > limit * limit;
  v = (slip ? limit / std::sqrt(m2) : 1.0) * v;
  return slip;
}

/// rrlinear force–displacement update for one active contact (docs/physics.md §1.2, §1.4; order as in the
/// PFC-API plug-in: normal force → shear force with slip → rolling moment with the spring normal force →
/// dashpots). History must already be transported into the current contact plane.
/// @param rel_velocity  U̇ from contact_relative_velocity, m/s (half-step velocities)
/// @param rel_spin      ω2 − ω1, rad/s
/// @param dt            timestep, s
/// @tparam WithDashpots  false skips the dashpot terms (exactly zero when βn = βs = 0); the force pass
///                       picks it at setup so its vectorised loop carries no integer mode logic
template <bool WithDashpots = true>
inline ContactForces rolling_linear_update(const RollingLinearParams& p, const ContactGeometry& g,
                                           const Vec3& rel_velocity, const Vec3& rel_spin, ContactHistory& h,
                                           double dt) {
  ContactForces out{};
  const Vec3& n = g.normal;
  const double fn_spring = p.kn * g.overlap;
  const double un = dot(rel_velocity, n);  // > 0 separating
  const Vec3 us = rel_velocity - un * n;

  h.shear_force -= (p.ks * dt) * us;
  out.slip = limit_magnitude(h.shear_force, p.friction * fn_spring);

  // With μr = 0 the limit is 0 and the moment vanishes: the linear model needs no branch of its own.
  const Vec3 dtheta = dt * rel_spin;
  const Vec3 dtheta_bend = dtheta - dot(dtheta, n) * n;
  h.rolling_moment -= p.kr * dtheta_bend;
  out.rolling_slip =
      limit_magnitude(h.rolling_moment, p.rolling_friction * p.rolling_radius * fn_spring) && p.rolling_friction > 0.0;

  // Dashpots (docs/physics.md §1.2, modes 0–3) as selects, without branches.
  double fn_total = fn_spring;
  Vec3 fs_total = h.shear_force;
  if constexpr (WithDashpots) {
    fn_total -= p.normal_dashpot * un;
    fn_total = ((p.dashpot_mode & kDashpotNoTension) && fn_total < 0.0) ? 0.0 : fn_total;
    const bool shear_dashpot_on = !((p.dashpot_mode & kDashpotNoSlipShear) && out.slip);
    fs_total -= (shear_dashpot_on ? p.shear_dashpot : 0.0) * us;
  }

  out.normal_force_spring = fn_spring;
  out.force_on_2 = fn_total * n + fs_total;
  const Vec3 n_cross_f = cross(n, fs_total);  // the normal part has no lever arm
  out.moment_on_1 = -g.arm1 * n_cross_f - h.rolling_moment;
  out.moment_on_2 = -g.arm2 * n_cross_f + h.rolling_moment;
  return out;
}

}  // namespace grainlab
