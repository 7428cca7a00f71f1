#pragma once
/// @file views.hpp
/// @brief Non-owning views (raw pointers + counts) that kernels receive. The runtime owns the memory.
#include <cstddef>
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
/// Slabs: the balls are cut into consecutive index ranges of `slab_balls` (the last one shorter), wide
/// enough that every pair's owner and partner lie in the same or in neighbouring slabs (|owner − partner|
/// < slab_balls). The force pass runs over whole slabs and adds each contact's partner side into that
/// ball's load sum at once (PairResultView::ball_load), so the gather reads per-ball sums, not scattered
/// per-contact records.
struct PairListView {
  const std::uint32_t* row_begin = nullptr;
  const std::uint32_t* partner = nullptr;
  const std::uint32_t* owner = nullptr;  ///< owner of each contact (the row it sits in)
  std::uint32_t slab_balls = 0;          ///< balls per slab
};

/// |a − b| of two ball indices: a pair must have owner and partner closer than PairListView::slab_balls.
inline std::uint32_t index_distance(std::uint32_t a, std::uint32_t b) { return a > b ? a - b : b - a; }

/// Contact history columns (structure of arrays): shear force F_s (N) then rolling moment M_r (N·m).
struct HistoryView {
  double* column[6] = {};
};

inline ContactHistory load_history(const HistoryView& h, std::uint32_t c) {
  return {{h.column[0][c], h.column[1][c], h.column[2][c]}, {h.column[3][c], h.column[4][c], h.column[5][c]}};
}
inline void store_history(const HistoryView& h, std::uint32_t c, const ContactHistory& v) {
  h.column[0][c] = v.shear_force.x; h.column[1][c] = v.shear_force.y; h.column[2][c] = v.shear_force.z;
  h.column[3][c] = v.rolling_moment.x; h.column[4][c] = v.rolling_moment.y; h.column[5][c] = v.rolling_moment.z;
}

/// Lanes of PairResultView::ball_load, named by the slab whose force pass writes them, seen from the ball.
constexpr int kLowerSlab = 0, kOwnSlab = 1, kUpperSlab = 2;
constexpr std::size_t kLoadLanes = 3;

/// Per-step results of the ball–ball contacts. Per ball, three sums of the loads of its ball–ball contacts
/// (kLoadRecord doubles each: force (N), then moment (N·m)), one per slab whose force pass adds into it:
/// `ball_load[kOwnSlab]` (its own owner row, summed in row order, and the partner sides of the contacts of
/// owners in its own slab, in contact order), `ball_load[kLowerSlab]` and `ball_load[kUpperSlab]` (partner
/// sides of contacts owned in the slab below / above). Three sums, so that the slabs' passes never write
/// the same sum: all slabs run at once, and each sum is added in a fixed order whatever the thread count.
/// The force pass also writes the overlap of every contact and, where `partner_load` is not null, one record
/// per contact (force and moment on the partner) for diagnostics, outputs and checks; the step's gather
/// reads neither. Open contacts contribute zeros.
struct PairResultView {
  double* ball_load[kLoadLanes] = {};  ///< per ball, kLoadRecord doubles each (lanes kLowerSlab, kOwnSlab, kUpperSlab)
  double* partner_load = nullptr;  ///< per contact, kLoadRecord doubles: F_c on the partner (N), moment (N·m); may be null
  double* overlap = nullptr;       ///< per contact, m (−1 if open)
};

/// Doubles per load record (PairResultView::ball_load, ::partner_load): force x, y, z, then moment x, y, z.
constexpr std::uint32_t kLoadRecord = 6;

/// Force (N) and moment (N·m) of load record `r`: ball r of a ball_load lane, contact r of partner_load
/// (there, the load on the partner, piece 2).
inline Vec3 record_force(const double* records, std::size_t r) {
  const double* v = records + kLoadRecord * r;
  return {v[0], v[1], v[2]};
}
inline Vec3 record_moment(const double* records, std::size_t r) {
  const double* v = records + kLoadRecord * r + 3;
  return {v[0], v[1], v[2]};
}
inline void store_record(double* records, std::size_t r, const Vec3& force, const Vec3& moment) {
  double* v = records + kLoadRecord * r;
  v[0] = force.x; v[1] = force.y; v[2] = force.z;
  v[3] = moment.x; v[4] = moment.y; v[5] = moment.z;
}
inline void add_to_record(double* records, std::size_t r, const Vec3& force, const Vec3& moment) {
  double* v = records + kLoadRecord * r;
  v[0] += force.x; v[1] += force.y; v[2] += force.z;
  v[3] += moment.x; v[4] += moment.y; v[5] += moment.z;
}

inline Vec3 column3(double* const (&a)[3], std::uint32_t c) { return {a[0][c], a[1][c], a[2][c]}; }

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

/// Per-step results of the ball–wall contacts (structure of arrays; the ball is piece 1, the wall piece 2):
/// force on the wall F_c (N), moment on the ball (N·m), contact point x_c (m), overlap (m, −1 if open) and
/// the contact's normal stiffness kn (N/m, for servo gains).
struct WallResultView {
  double* force_on_wall[3] = {};
  double* moment_on_ball[3] = {};
  double* contact_point[3] = {};
  double* overlap = nullptr;
  double* kn = nullptr;
};

/// An infinite one-sided plane (docs/physics.md §3.3); the normal points into the sample.
struct PlaneWall {
  Vec3 point;
  Vec3 normal;
  Vec3 velocity;  ///< prescribed translational velocity, m/s
  std::uint32_t material = 0;
};

}  // namespace grainlab
