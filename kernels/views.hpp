#pragma once
/// @file views.hpp
/// @brief Non-owning views (raw pointers + counts) that kernels receive. The runtime owns the memory.
#include <cstdint>

#include "kernels/contact_rolling_linear.hpp"
#include "kernels/contact_stiffness.hpp"
#include "kernels/vec3.hpp"

namespace grainlab {

/// Structure-of-arrays particle state. Positions m, velocities m/s, spins rad/s.
struct ParticleView {
  std::uint32_t count = 0;
  double *x = nullptr, *y = nullptr, *z = nullptr;
  double *vx = nullptr, *vy = nullptr, *vz = nullptr;
  double *wx = nullptr, *wy = nullptr, *wz = nullptr;
  const double* radius = nullptr;       ///< m
  const double* mass = nullptr;         ///< gravitational (true) mass, kg
  const double* inv_mass = nullptr;     ///< 1 / inertial mass (density scaling may raise the inertial mass), 1/kg
  const double* inv_inertia = nullptr;  ///< 1 / inertial moment of inertia, 1/(kg m²)
  const std::uint32_t* id = nullptr;        ///< stable particle id
  const std::uint32_t* material = nullptr;  ///< ball material index
  double *ref_x = nullptr, *ref_y = nullptr, *ref_z = nullptr;  ///< positions at the last neighbour build
};

inline Vec3 position(const ParticleView& p, std::uint32_t i) { return {p.x[i], p.y[i], p.z[i]}; }
inline Vec3 velocity(const ParticleView& p, std::uint32_t i) { return {p.vx[i], p.vy[i], p.vz[i]}; }
inline Vec3 spin(const ParticleView& p, std::uint32_t i) { return {p.wx[i], p.wy[i], p.wz[i]}; }

/// Ball–ball half pair list in CSR form. Row i holds the partners of owner i (partners rank below the
/// owner by (radius, id)), sorted by partner id. `row_begin` has count + 1 entries.
///
/// Load slots: every ball b owns the contiguous slots [load_begin[b], load_begin[b+1]) — first one per
/// contact of its owner row (in row order), then one per contact where it is the partner. The force pass
/// writes each contact's load on both balls into their slots (a unique slot each: no atomics), so the
/// gather reads one contiguous range per ball.
struct PairListView {
  const std::uint32_t* row_begin = nullptr;
  const std::uint32_t* partner = nullptr;
  const std::uint32_t* owner = nullptr;         ///< owner of each contact (the row it sits in)
  const std::uint32_t* load_begin = nullptr;    ///< count + 1
  const std::uint32_t* partner_slot = nullptr;  ///< slot of each contact's load on its partner
};

/// Load of one contact on one ball: force (N) and moment about the ball centre (N·m).
struct ContactLoad {
  Vec3 force;
  Vec3 moment;
};

/// The same pairs seen from the partner side: row j lists the contact indices where j is the partner.
struct PartnerListView {
  const std::uint32_t* row_begin = nullptr;
  const std::uint32_t* contact = nullptr;
};

/// Ball–wall candidates in CSR form by ball; `wall[c]` is the wall index, sorted within each row.
struct WallListView {
  const std::uint32_t* row_begin = nullptr;
  const std::uint32_t* ball = nullptr;
  const std::uint32_t* wall = nullptr;
};

/// Per-material-pair property tables resolved at setup (no per-contact branching on model type).
struct MaterialTableView {
  const MaterialPair* ball_ball = nullptr;  ///< [a * ball_materials + b]
  const MaterialPair* ball_wall = nullptr;  ///< [a * wall_materials + w]
  std::uint32_t ball_materials = 0;
  std::uint32_t wall_materials = 0;
};

/// Result of one ball–wall contact for the current step (the ball is piece 1, the wall piece 2).
struct WallContactResult {
  Vec3 force_on_wall;   ///< F_c, N
  Vec3 moment_on_ball;  ///< N·m
  Vec3 contact_point;   ///< x_c, m
  double overlap = -1.0;
  double kn = 0.0;      ///< normal stiffness of this contact, N/m (servo gain)
};

/// An infinite one-sided plane (physics.md §3.3); the normal points into the sample.
struct PlaneWall {
  Vec3 point;
  Vec3 normal;
  Vec3 velocity;  ///< prescribed translational velocity, m/s
  std::uint32_t material = 0;
};

}  // namespace grainlab
