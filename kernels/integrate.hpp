#pragma once
/// @file integrate.hpp
/// @brief Fixed-order gather of contact loads per particle, PFC local damping and the half-step
/// (leap-frog) update of docs/physics.md §2.1–2.2.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "kernels/prefetch.hpp"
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

/// Element k of the summed ball–ball load records of PairResultView::ball_load (record r = k / kLoadRecord):
/// own slab, then slab below, then slab above, in this order (the sum is bitwise fixed).
inline double ball_ball_load_element(const PairResultView& pair, std::size_t k) {
  return pair.ball_load[kOwnSlab][k] + pair.ball_load[kLowerSlab][k] + pair.ball_load[kUpperSlab][k];
}

/// Adds the loads of ball i's plane-wall row, then its mesh-wall row, to `load` (open wall contacts carry
/// zero results, so no branch); `WithMagnitudes` also sums |F_c| and counts the active contacts.
template <bool WithMagnitudes>
inline void add_wall_loads(std::uint32_t i, const WallListView& walls, const WallResultView& wall,
                           const WallListView& meshes, const WallResultView& mesh, BodyLoad& load) {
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
}

/// Gather the loads on ball i in a fixed order: its ball–ball load sums (ball_ball_load_element), then its
/// wall rows (add_wall_loads). The order is a function of the lists alone, so the sum is bitwise the same
/// for any thread count. `WithMagnitudes` also sums |F_c| over the ball's contacts (owner and partner rows,
/// from the per-contact records) and counts the active ones (diagnostics only).
template <bool WithMagnitudes = true>
inline BodyLoad gather_body_load(std::uint32_t i, const PairListView& pairs, const PartnerListView& partners,
                                 const PairResultView& pair, const WallListView& walls,
                                 const WallResultView& wall, const WallListView& meshes,
                                 const WallResultView& mesh) {
  BodyLoad load;
  const std::size_t k = std::size_t{kLoadRecord} * i;
  load.force = {ball_ball_load_element(pair, k), ball_ball_load_element(pair, k + 1),
                ball_ball_load_element(pair, k + 2)};
  load.moment = {ball_ball_load_element(pair, k + 3), ball_ball_load_element(pair, k + 4),
                 ball_ball_load_element(pair, k + 5)};
  if constexpr (WithMagnitudes) {
    auto add_contact = [&](std::uint32_t c) {
      load.force_magnitudes += norm(record_force(pair.partner_load, c));
      load.ball_contacts += pair.overlap[c] >= 0.0;
    };
    for (std::uint32_t c = pairs.row_begin[i]; c < pairs.row_begin[i + 1]; ++c) add_contact(c);
    for (std::uint32_t k = partners.row_begin[i]; k < partners.row_begin[i + 1]; ++k) add_contact(partners.contact[k]);
  }
  add_wall_loads<WithMagnitudes>(i, walls, wall, meshes, mesh, load);
  return load;
}

/// sign(v) with sign(0) = 0, branch-free.
inline double sign_or_zero(double v) { return static_cast<double>((v > 0.0) - (v < 0.0)); }

/// Cundall's local damping per degree of freedom: F_k − α |F_k| sign(v_k) (docs/physics.md §2.2).
inline Vec3 locally_damped(const Vec3& f, const Vec3& v, double alpha) {
  return {f.x - alpha * std::fabs(f.x) * sign_or_zero(v.x), f.y - alpha * std::fabs(f.y) * sign_or_zero(v.y),
          f.z - alpha * std::fabs(f.z) * sign_or_zero(v.z)};
}

struct IntegrationParams {
  double dt = 0.0;             ///< s
  double local_damping = 0.0;  ///< α, 0 ≤ α < 1
  Vec3 gravity;                ///< m/s² (acts on the gravitational mass)
  double max_step = 0.0;       ///< cap on |v| Δt, m (0: off)
  bool damping_predictor = false;  ///< damping opposes v + ½Δt a instead of the half-step v (docs/physics.md §2.2)
};

/// Gather + damping + velocity and position update for balls [begin, end).
/// Returns the largest squared displacement since the last neighbour build in the range (m²).
/// Three loops per chunk of balls, so that the two dense ones vectorise: the ball–ball load sums (contiguous
/// records), the wall rows (few balls have any; scalar), then damping and the half-step update over the
/// chunk. Every ball sees the same operations in the same order as gather_body_load, so the results are
/// bitwise those of a ball-by-ball loop.
inline double gather_and_integrate(const ParticleView& p, const PairResultView& pair, const WallListView& walls,
                                   const WallResultView& wall, const WallListView& meshes,
                                   const WallResultView& mesh, const IntegrationParams& ip, std::uint32_t begin,
                                   std::uint32_t end) {
  double* __restrict__ x = p.x; double* __restrict__ y = p.y; double* __restrict__ z = p.z;
  double* __restrict__ vx = p.vx; double* __restrict__ vy = p.vy; double* __restrict__ vz = p.vz;
  double* __restrict__ wx = p.wx; double* __restrict__ wy = p.wy; double* __restrict__ wz = p.wz;
  const double* __restrict__ mass = p.mass;
  const double* __restrict__ inv_mass = p.inv_mass;
  const double* __restrict__ inv_inertia = p.inv_inertia;
  const double* __restrict__ ref_x = p.ref_x; const double* __restrict__ ref_y = p.ref_y;
  const double* __restrict__ ref_z = p.ref_z;
  const double dt = ip.dt, alpha = ip.local_damping, max_step = ip.max_step;
  const Vec3 gravity = ip.gravity;  // a local: loaded through `ip` it might alias the stores, and nothing vectorises
  // The velocity whose sign the damping opposes: v(t−Δt/2), or the predictor v(t) ≈ v(t−Δt/2) + ½Δt a(t).
  const double half = ip.damping_predictor ? 0.5 * dt : 0.0;
  constexpr std::size_t kChunk = 64;
  // Per ball of the chunk: force (N) and moment (N·m), three doubles each (groups of three vectorise, groups
  // of six do not).
  double force_sum[3 * kChunk], moment_sum[3 * kChunk];
  double disp2[kChunk];
  double max_disp2 = 0.0;
  for (std::size_t chunk = begin; chunk < end; chunk += kChunk) {
    const std::size_t count = end - chunk < kChunk ? end - chunk : kChunk;
    // The load sums of the chunk after next: three streams of six doubles per ball, which the hardware
    // prefetchers follow too late next to the other fifteen columns (measured: bench/README.md).
    if (const std::size_t ahead = chunk + 2 * kChunk; ahead + kChunk <= end)
      for (const double* lane : pair.ball_load)
        for (std::size_t k = 0; k < kLoadRecord * kChunk; k += kDoublesPerCacheLine)
          GRAINLAB_PREFETCH(lane + kLoadRecord * ahead + k);
    for (std::size_t k = 0; k < count; ++k)
      for (std::size_t d = 0; d < 3; ++d) {
        force_sum[3 * k + d] = ball_ball_load_element(pair, kLoadRecord * (chunk + k) + d);
        moment_sum[3 * k + d] = ball_ball_load_element(pair, kLoadRecord * (chunk + k) + 3 + d);
      }
    for (std::size_t k = 0; k < count; ++k) {
      const auto i = static_cast<std::uint32_t>(chunk + k);
      if (walls.row_begin[i] == walls.row_begin[i + 1] && meshes.row_begin[i] == meshes.row_begin[i + 1]) continue;
      BodyLoad b;
      b.force = {force_sum[3 * k], force_sum[3 * k + 1], force_sum[3 * k + 2]};
      b.moment = {moment_sum[3 * k], moment_sum[3 * k + 1], moment_sum[3 * k + 2]};
      add_wall_loads<false>(i, walls, wall, meshes, mesh, b);
      force_sum[3 * k] = b.force.x; force_sum[3 * k + 1] = b.force.y; force_sum[3 * k + 2] = b.force.z;
      moment_sum[3 * k] = b.moment.x; moment_sum[3 * k + 1] = b.moment.y; moment_sum[3 * k + 2] = b.moment.z;
    }
    for (std::size_t k = 0; k < count; ++k) {
      const std::size_t i = chunk + k;
      const Vec3 force = Vec3{force_sum[3 * k], force_sum[3 * k + 1], force_sum[3 * k + 2]} + mass[i] * gravity;
      const Vec3 moment{moment_sum[3 * k], moment_sum[3 * k + 1], moment_sum[3 * k + 2]};
      Vec3 v{vx[i], vy[i], vz[i]}, w{wx[i], wy[i], wz[i]};
      const Vec3 v_sign = v + (half * inv_mass[i]) * force, w_sign = w + (half * inv_inertia[i]) * moment;
      v += (dt * inv_mass[i]) * locally_damped(force, v_sign, alpha);
      w += (dt * inv_inertia[i]) * locally_damped(moment, w_sign, alpha);
      // Explosion guard while overlapping clouds relax (docs/physics.md §5.2); a select, so the loop vectorises.
      const double step = dt * norm(v);
      v = (max_step > 0.0 && step > max_step ? max_step / step : 1.0) * v;
      vx[i] = v.x; vy[i] = v.y; vz[i] = v.z;
      wx[i] = w.x; wy[i] = w.y; wz[i] = w.z;
      x[i] += dt * v.x;
      y[i] += dt * v.y;
      z[i] += dt * v.z;
      const double dx = x[i] - ref_x[i], dy = y[i] - ref_y[i], dz = z[i] - ref_z[i];
      disp2[k] = dx * dx + dy * dy + dz * dz;
    }
    for (std::size_t k = 0; k < count; ++k) max_disp2 = disp2[k] > max_disp2 ? disp2[k] : max_disp2;
  }
  return max_disp2;
}

}  // namespace grainlab
