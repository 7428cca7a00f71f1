#pragma once
/// @file integrate.hpp
/// @brief Fixed-order gather of contact loads per particle, PFC local damping and the half-step
/// (leap-frog) update of physics.md §2.1–2.2.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "kernels/views.hpp"

namespace grainlab {

/// Sum of contact loads on one ball, plus the sum of their magnitudes (for equilibrium ratios).
struct BodyLoad {
  Vec3 force;                 ///< Σ contact forces, N
  Vec3 moment;                ///< Σ contact moments, N·m
  double force_magnitudes = 0.0;  ///< Σ |F_c|, N
  std::uint32_t ball_contacts = 0;  ///< active ball–ball contacts
  std::uint32_t wall_contacts = 0;  ///< active ball–wall contacts
};

/// Gather the loads on ball i in a fixed order: its ball–ball load sums (own slab, slab below, slab above:
/// PairResultView), then its wall row. The order is a function of the lists alone, so the sum is bitwise
/// the same for any thread count. Open contacts carry zero results, so the sums need no branch.
/// `WithMagnitudes` also sums |F_c| over the ball's contacts (owner and partner rows, from the per-contact
/// records) and counts the active ones (diagnostics only).
template <bool WithMagnitudes = true>
inline BodyLoad gather_body_load(std::uint32_t i, const PairListView& pairs, const PartnerListView& partners,
                                 const PairResultView& pair, const WallListView& walls,
                                 const WallResultView& wall, const WallListView& meshes,
                                 const WallResultView& mesh) {
  BodyLoad load;
  load.force = record_force(pair.ball_load[kOwnSlab], i);
  load.moment = record_moment(pair.ball_load[kOwnSlab], i);
  for (const int lane : {kLowerSlab, kUpperSlab}) {  // in this order: the sum is bitwise fixed
    load.force += record_force(pair.ball_load[lane], i);
    load.moment += record_moment(pair.ball_load[lane], i);
  }
  if constexpr (WithMagnitudes) {
    for (std::uint32_t c = pairs.row_begin[i]; c < pairs.row_begin[i + 1]; ++c) {
      load.force_magnitudes += norm(record_force(pair.partner_load, c));
      load.ball_contacts += pair.overlap[c] >= 0.0;
    }
    for (std::uint32_t k = partners.row_begin[i]; k < partners.row_begin[i + 1]; ++k) {
      const std::uint32_t c = partners.contact[k];
      load.force_magnitudes += norm(record_force(pair.partner_load, c));
      load.ball_contacts += pair.overlap[c] >= 0.0;
    }
  }
  // Plane walls, then mesh walls: open wall contacts carry zero results as well.
  const WallListView* lists[2] = {&walls, &meshes};
  const WallResultView* results[2] = {&wall, &mesh};
  for (int kind = 0; kind < 2; ++kind) {
    const WallListView& l = *lists[kind];
    const WallResultView& r = *results[kind];
    for (std::uint32_t c = l.row_begin[i]; c < l.row_begin[i + 1]; ++c) {
      const Vec3 f = column3(r.force_on_wall, c);
      load.force -= f;
      load.moment += column3(r.moment_on_ball, c);
      if constexpr (WithMagnitudes) {
        load.force_magnitudes += norm(f);
        load.wall_contacts += r.overlap[c] >= 0.0;
      }
    }
  }
  return load;
}

/// sign(v) with sign(0) = 0, branch-free.
inline double sign_or_zero(double v) { return static_cast<double>((v > 0.0) - (v < 0.0)); }

/// Cundall's local damping per degree of freedom: F_k − α |F_k| sign(v_k) (physics.md §2.2).
inline Vec3 locally_damped(const Vec3& f, const Vec3& v, double alpha) {
  return {f.x - alpha * std::fabs(f.x) * sign_or_zero(v.x), f.y - alpha * std::fabs(f.y) * sign_or_zero(v.y),
          f.z - alpha * std::fabs(f.z) * sign_or_zero(v.z)};
}

struct IntegrationParams {
  double dt = 0.0;             ///< s
  double local_damping = 0.0;  ///< α, 0 ≤ α < 1
  Vec3 gravity;                ///< m/s² (acts on the gravitational mass)
  double max_step = 0.0;       ///< cap on |v| Δt, m (0: off)
  bool damping_predictor = false;  ///< damping opposes v + ½Δt a instead of the half-step v (physics.md §2.2)
};

/// Gather + damping + velocity and position update for balls [begin, end).
/// Returns the largest squared displacement since the last neighbour build in the range (m²).
inline double gather_and_integrate(const ParticleView& p, const PairListView& pairs, const PartnerListView& partners,
                                   const PairResultView& pair, const WallListView& walls,
                                   const WallResultView& wall, const WallListView& meshes,
                                   const WallResultView& mesh, const IntegrationParams& ip,
                                   std::uint32_t begin, std::uint32_t end) {
  double max_disp2 = 0.0;
  for (std::uint32_t i = begin; i < end; ++i) {
    const BodyLoad load = gather_body_load<false>(i, pairs, partners, pair, walls, wall, meshes, mesh);
    const Vec3 force = load.force + p.mass[i] * ip.gravity;
    Vec3 v = velocity(p, i), w = spin(p, i);
    // The velocity whose sign the damping opposes: v(t−Δt/2), or the predictor v(t) ≈ v(t−Δt/2) + ½Δt a(t).
    const double half = ip.damping_predictor ? 0.5 * ip.dt : 0.0;
    const Vec3 v_sign = v + (half * p.inv_mass[i]) * force, w_sign = w + (half * p.inv_inertia[i]) * load.moment;
    v += (ip.dt * p.inv_mass[i]) * locally_damped(force, v_sign, ip.local_damping);
    w += (ip.dt * p.inv_inertia[i]) * locally_damped(load.moment, w_sign, ip.local_damping);
    if (ip.max_step > 0.0) {  // explosion guard while overlapping clouds relax (physics.md §5.2)
      const double step = ip.dt * norm(v);
      if (step > ip.max_step) v = (ip.max_step / step) * v;
    }
    p.vx[i] = v.x; p.vy[i] = v.y; p.vz[i] = v.z;
    p.wx[i] = w.x; p.wy[i] = w.y; p.wz[i] = w.z;
    p.x[i] += ip.dt * v.x;
    p.y[i] += ip.dt * v.y;
    p.z[i] += ip.dt * v.z;
    const double dx = p.x[i] - p.ref_x[i], dy = p.y[i] - p.ref_y[i], dz = p.z[i] - p.ref_z[i];
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 > max_disp2) max_disp2 = d2;
  }
  return max_disp2;
}

}  // namespace grainlab
