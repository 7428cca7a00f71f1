#pragma once
/// @file contact_passes.hpp
/// @brief Force passes over index ranges: one result per contact, no atomics (gathered later).
#include <cmath>
#include <cstdint>

#include "kernels/contact_rolling_linear.hpp"
#include "kernels/contact_stiffness.hpp"
#include "kernels/views.hpp"

namespace grainlab {

/// Ball–ball force pass for owners [begin, end): geometry (§1.1), history transport, rrlinear update.
/// Writes overlap[c] (−1 for an open contact) and the contact's load into the owner's and the partner's
/// load slots. Open contacts (δ < 0) get their history reset (physics.md Q23) and zero loads.
inline void ball_ball_force_pass(const ParticleView& p, const PairListView& pairs, const MaterialTableView& mat,
                                 ContactHistory* history, double* overlap_out, ContactLoad* load, double dt,
                                 std::uint32_t begin, std::uint32_t end) {
  for (std::uint32_t i = begin; i < end; ++i) {
    const Vec3 xi = position(p, i);
    const double ri = p.radius[i];
    const MaterialPair* row_materials = mat.ball_ball + p.material[i] * mat.ball_materials;
    const std::uint32_t row = pairs.row_begin[i];
    ContactLoad* owner_load = load + pairs.load_begin[i] - row;
    for (std::uint32_t c = row; c < pairs.row_begin[i + 1]; ++c) {
      const std::uint32_t j = pairs.partner[c];
      const Vec3 d = position(p, j) - xi;
      const double rj = p.radius[j];
      const double rsum = ri + rj;
      const double dist2 = norm2(d);
      if (dist2 >= rsum * rsum) {
        history[c] = ContactHistory{};
        overlap_out[c] = -1.0;
        owner_load[c] = ContactLoad{};
        load[pairs.partner_slot[c]] = ContactLoad{};
        continue;
      }
      const double dist = std::sqrt(dist2);
      const double inv_dist = dist > 0.0 ? 1.0 / dist : 0.0;
      const Vec3 n = dist > 0.0 ? inv_dist * d : Vec3{0.0, 0.0, 1.0};
      const double overlap = rsum - dist;
      const ContactGeometry g{n, overlap, ri - 0.5 * overlap, rj - 0.5 * overlap};
      const RollingLinearParams params =
          resolve_ball_ball(row_materials[p.material[j]], ri, rj, p.inv_mass[i], p.inv_mass[j]);
      const Vec3 vi = velocity(p, i), vj = velocity(p, j);
      const Vec3 wi = spin(p, i), wj = spin(p, j);
      // Normal tilt over the last step from the relative centre displacement (first order, §1.1).
      const Vec3 rotation =
          frame_rotation(n, (dt * inv_dist) * cross(n, vj - vi), 0.5 * dt * dot(wi + wj, n));
      ContactHistory& h = history[c];
      transport_to_contact_plane(h.shear_force, n, rotation);
      transport_to_contact_plane(h.rolling_moment, n, rotation);
      const ContactForces f =
          rolling_linear_update(params, g, contact_relative_velocity(g, vi, wi, vj, wj), wj - wi, h, dt);
      overlap_out[c] = overlap;
      owner_load[c] = ContactLoad{-f.force_on_2, f.moment_on_1};
      load[pairs.partner_slot[c]] = ContactLoad{f.force_on_2, f.moment_on_2};
    }
  }
}

/// Ball–plane force pass for wall contacts [begin, end) (physics.md §3.3, §3.6): the same contact law
/// with the wall as piece 2 (arm2 = 0, no spin; a plane only translates, so its normal never tilts).
inline void ball_plane_force_pass(const ParticleView& p, const WallListView& walls, const PlaneWall* planes,
                                  const MaterialTableView& mat, ContactHistory* history, WallContactResult* result,
                                  double dt, std::uint32_t begin, std::uint32_t end) {
  for (std::uint32_t c = begin; c < end; ++c) {
    const std::uint32_t b = walls.ball[c];
    const PlaneWall& w = planes[walls.wall[c]];
    const Vec3 xb = position(p, b);
    const double r = p.radius[b];
    const double s = dot(xb - w.point, w.normal);
    const double overlap = r - s;
    if (overlap < 0.0) {
      history[c] = ContactHistory{};
      result[c].overlap = -1.0;
      continue;
    }
    const Vec3 n = -w.normal;
    const ContactGeometry g{n, overlap, r - 0.5 * overlap, 0.0};
    const RollingLinearParams params =
        resolve_ball_wall(mat.ball_wall[p.material[b] * mat.wall_materials + w.material], r, p.inv_mass[b]);
    const Vec3 vb = velocity(p, b), wb = spin(p, b);
    ContactHistory& h = history[c];
    const Vec3 rotation = frame_rotation(n, Vec3{}, 0.5 * dt * dot(wb, n));
    transport_to_contact_plane(h.shear_force, n, rotation);
    transport_to_contact_plane(h.rolling_moment, n, rotation);
    const ContactForces f =
        rolling_linear_update(params, g, contact_relative_velocity(g, vb, wb, w.velocity, Vec3{}), -wb, h, dt);
    result[c] = WallContactResult{f.force_on_2, f.moment_on_1, xb + g.arm1 * n, overlap, params.kn};
  }
}

}  // namespace grainlab
