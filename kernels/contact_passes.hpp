#pragma once
/// @file contact_passes.hpp
/// @brief Force passes over index ranges: one result per contact, no atomics (gathered later).
#include <cmath>
#include <cstdint>

#include "kernels/contact_rolling_linear.hpp"
#include "kernels/contact_stiffness.hpp"
#include "kernels/triangle.hpp"
#include "kernels/views.hpp"

namespace grainlab {

/// The loop of ball_ball_force_pass. Every written column is a restrict-qualified parameter: GCC then
/// knows the columns never alias and vectorises the loop across contacts (particle data are gathered).
template <bool SingleMaterial, bool WithDashpots>
inline void ball_ball_force_loop(const ParticleView& p, const PairListView& pairs, const MaterialTableView& mat,
                                 double* __restrict__ h0, double* __restrict__ h1, double* __restrict__ h2,
                                 double* __restrict__ h3, double* __restrict__ h4, double* __restrict__ h5,
                                 double* __restrict__ fx, double* __restrict__ fy, double* __restrict__ fz,
                                 double* __restrict__ m1x, double* __restrict__ m1y, double* __restrict__ m1z,
                                 double* __restrict__ m2x, double* __restrict__ m2y, double* __restrict__ m2z,
                                 double* __restrict__ overlap_out, double dt, std::uint32_t begin, std::uint32_t end) {
  const double* __restrict__ x = p.x; const double* __restrict__ y = p.y; const double* __restrict__ z = p.z;
  const double* __restrict__ vx = p.vx; const double* __restrict__ vy = p.vy; const double* __restrict__ vz = p.vz;
  const double* __restrict__ wx = p.wx; const double* __restrict__ wy = p.wy; const double* __restrict__ wz = p.wz;
  const double* __restrict__ radius = p.radius;
  const double* __restrict__ inv_mass = p.inv_mass;
  const std::uint32_t* __restrict__ material = p.material;
  const std::uint32_t* __restrict__ owner = pairs.owner;
  const std::uint32_t* __restrict__ partner = pairs.partner;
  const MaterialPair* __restrict__ table = mat.ball_ball;
  const std::uint32_t n_materials = mat.ball_materials;

  for (std::uint32_t c = begin; c < end; ++c) {
    const std::uint32_t i = owner[c], j = partner[c];
    const Vec3 d{x[j] - x[i], y[j] - y[i], z[j] - z[i]};
    const double ri = radius[i], rj = radius[j];
    const double rsum = ri + rj;
    const double dist2 = norm2(d);
    const bool active = dist2 < rsum * rsum;
    const double dist = std::sqrt(dist2);
    const double inv_dist = 1.0 / (dist > 0.0 ? dist : rsum);
    const Vec3 n = dist > 0.0 ? inv_dist * d : Vec3{0.0, 0.0, 1.0};
    const double overlap = rsum - dist;
    const ContactGeometry g{n, overlap, ri - 0.5 * overlap, rj - 0.5 * overlap};
    const MaterialPair& m = SingleMaterial ? table[0] : table[material[i] * n_materials + material[j]];
    const RollingLinearParams params = resolve_ball_ball<WithDashpots>(m, ri, rj, inv_mass[i], inv_mass[j]);
    const Vec3 vi{vx[i], vy[i], vz[i]}, vj{vx[j], vy[j], vz[j]};
    const Vec3 wi{wx[i], wy[i], wz[i]}, wj{wx[j], wy[j], wz[j]};
    // Normal tilt over the last step from the relative centre displacement (first order, §1.1).
    const Vec3 rotation = frame_rotation(n, (dt * inv_dist) * cross(n, vj - vi), 0.5 * dt * dot(wi + wj, n));
    ContactHistory h{{h0[c], h1[c], h2[c]}, {h3[c], h4[c], h5[c]}};
    transport_to_contact_plane(h.shear_force, n, rotation);
    transport_to_contact_plane(h.rolling_moment, n, rotation);
    const ContactForces f =
        rolling_linear_update<WithDashpots>(params, g, contact_relative_velocity(g, vi, wi, vj, wj), wj - wi, h, dt);
    const double keep = active ? 1.0 : 0.0;  // open contacts: zero history and results (a select, not a branch)
    h0[c] = keep * h.shear_force.x; h1[c] = keep * h.shear_force.y; h2[c] = keep * h.shear_force.z;
    h3[c] = keep * h.rolling_moment.x; h4[c] = keep * h.rolling_moment.y; h5[c] = keep * h.rolling_moment.z;
    fx[c] = keep * f.force_on_2.x; fy[c] = keep * f.force_on_2.y; fz[c] = keep * f.force_on_2.z;
    m1x[c] = keep * f.moment_on_1.x; m1y[c] = keep * f.moment_on_1.y; m1z[c] = keep * f.moment_on_1.z;
    m2x[c] = keep * f.moment_on_2.x; m2y[c] = keep * f.moment_on_2.y; m2z[c] = keep * f.moment_on_2.z;
    overlap_out[c] = active ? overlap : -1.0;
  }
}

/// Ball–ball force pass over contacts [begin, end) of the half list: geometry (§1.1), history transport,
/// rrlinear update, straight-line code over structure-of-arrays columns. Open contacts (δ < 0) get their
/// history reset (physics.md Q23), zero results and overlap −1.
/// @tparam SingleMaterial  every ball has material 0 (the property table is then one entry, broadcast)
/// @tparam WithDashpots    some material pair has βn or βs > 0
template <bool SingleMaterial, bool WithDashpots>
inline void ball_ball_force_pass(const ParticleView& p, const PairListView& pairs, const MaterialTableView& mat,
                                 const HistoryView& history, const PairResultView& result, double dt,
                                 std::uint32_t begin, std::uint32_t end) {
  const HistoryView& h = history;
  const PairResultView& r = result;
  ball_ball_force_loop<SingleMaterial, WithDashpots>(
      p, pairs, mat, h.column[0], h.column[1], h.column[2], h.column[3], h.column[4], h.column[5], r.force[0],
      r.force[1], r.force[2], r.moment_on_owner[0], r.moment_on_owner[1], r.moment_on_owner[2],
      r.moment_on_partner[0], r.moment_on_partner[1], r.moment_on_partner[2], r.overlap, dt, begin, end);
}

/// The loop of ball_plane_force_pass; written columns are restrict-qualified parameters (see
/// ball_ball_force_loop), so it vectorises across wall contacts.
template <bool WithDashpots>
inline void ball_plane_force_loop(const ParticleView& p, const WallListView& walls, const PlaneWall* planes,
                                  const MaterialTableView& mat, double* __restrict__ h0, double* __restrict__ h1,
                                  double* __restrict__ h2, double* __restrict__ h3, double* __restrict__ h4,
                                  double* __restrict__ h5, double* __restrict__ fx, double* __restrict__ fy,
                                  double* __restrict__ fz, double* __restrict__ mx, double* __restrict__ my,
                                  double* __restrict__ mz, double* __restrict__ qx, double* __restrict__ qy,
                                  double* __restrict__ qz, double* __restrict__ overlap_out,
                                  double* __restrict__ kn_out, double dt, std::uint32_t begin, std::uint32_t end) {
  const std::uint32_t* __restrict__ ball = walls.ball;
  const std::uint32_t* __restrict__ wall = walls.wall;
  const double* __restrict__ radius = p.radius;
  const double* __restrict__ inv_mass = p.inv_mass;
  const std::uint32_t* __restrict__ material = p.material;
  for (std::uint32_t c = begin; c < end; ++c) {
    const std::uint32_t b = ball[c];
    const PlaneWall& w = planes[wall[c]];
    const Vec3 xb = position(p, b);
    const double r = radius[b];
    const double overlap = r - dot(xb - w.point, w.normal);
    const bool active = overlap >= 0.0;
    const Vec3 n = -w.normal;
    const ContactGeometry g{n, overlap, r - 0.5 * overlap, 0.0};
    const RollingLinearParams params = resolve_ball_wall<WithDashpots>(
        mat.ball_wall[material[b] * mat.wall_materials + w.material], r, inv_mass[b]);
    const Vec3 vb = velocity(p, b), wb = spin(p, b);
    ContactHistory h{{h0[c], h1[c], h2[c]}, {h3[c], h4[c], h5[c]}};
    const Vec3 rotation = frame_rotation(n, Vec3{}, 0.5 * dt * dot(wb, n));
    transport_to_contact_plane(h.shear_force, n, rotation);
    transport_to_contact_plane(h.rolling_moment, n, rotation);
    const ContactForces f = rolling_linear_update<WithDashpots>(
        params, g, contact_relative_velocity(g, vb, wb, w.velocity, Vec3{}), -wb, h, dt);
    const double keep = active ? 1.0 : 0.0;  // open contacts: zero history and results
    const Vec3 q = xb + g.arm1 * n;
    h0[c] = keep * h.shear_force.x; h1[c] = keep * h.shear_force.y; h2[c] = keep * h.shear_force.z;
    h3[c] = keep * h.rolling_moment.x; h4[c] = keep * h.rolling_moment.y; h5[c] = keep * h.rolling_moment.z;
    fx[c] = keep * f.force_on_2.x; fy[c] = keep * f.force_on_2.y; fz[c] = keep * f.force_on_2.z;
    mx[c] = keep * f.moment_on_1.x; my[c] = keep * f.moment_on_1.y; mz[c] = keep * f.moment_on_1.z;
    qx[c] = q.x; qy[c] = q.y; qz[c] = q.z;
    overlap_out[c] = active ? overlap : -1.0;
    kn_out[c] = keep * params.kn;
  }
}

/// Ball–plane force pass for wall contacts [begin, end) (physics.md §3.3, §3.6): the same contact law
/// with the wall as piece 2 (arm2 = 0, no spin; a plane only translates, so its normal never tilts).
template <bool WithDashpots>
inline void ball_plane_force_pass(const ParticleView& p, const WallListView& walls, const PlaneWall* planes,
                                  const MaterialTableView& mat, const HistoryView& history,
                                  const WallResultView& result, double dt, std::uint32_t begin, std::uint32_t end) {
  const HistoryView& h = history;
  const WallResultView& r = result;
  ball_plane_force_loop<WithDashpots>(p, walls, planes, mat, h.column[0], h.column[1], h.column[2], h.column[3],
                                      h.column[4], h.column[5], r.force_on_wall[0], r.force_on_wall[1],
                                      r.force_on_wall[2], r.moment_on_ball[0], r.moment_on_ball[1],
                                      r.moment_on_ball[2], r.contact_point[0], r.contact_point[1],
                                      r.contact_point[2], r.overlap, r.kn, dt, begin, end);
}

/// Candidate facets of the ball–mesh contacts and the mesh data they refer to.
struct MeshListView {
  const std::uint32_t* facet_begin = nullptr;  ///< contacts + 1
  const std::uint32_t* facet = nullptr;
  const FacetRef* facets = nullptr;
  const Vec3* vertices = nullptr;
  const MeshWall* walls = nullptr;
};

/// Ball–mesh force pass over contacts [begin, end), one per (ball, mesh wall): the accepted facet hits are
/// combined into one contact (triangle.hpp), the history is rotated from the previous contact normal to the
/// new one (exact tilt n_old × n_new: the contact may have moved to another facet) and the same contact law
/// as for every other contact applies. Scalar: mesh contacts are few next to ball–ball contacts.
inline void ball_mesh_force_pass(const ParticleView& p, const WallListView& contacts, const MeshListView& mesh,
                                 const MaterialTableView& mat, const HistoryView& history,
                                 const HistoryView& previous_normal, const WallResultView& result,
                                 FacetHit* scratch_hit, double* scratch_dist, double dt, std::uint32_t begin,
                                 std::uint32_t end) {
  for (std::uint32_t c = begin; c < end; ++c) {
    const std::uint32_t b = contacts.ball[c];
    const MeshWall& w = mesh.walls[contacts.wall[c]];
    const Vec3 xb = position(p, b);
    const double r = p.radius[b];
    const std::uint32_t f0 = mesh.facet_begin[c];
    const MeshContactGeometry mg = combine_facet_hits(xb, r, mesh.facet + f0, mesh.facet_begin[c + 1] - f0,
                                                      mesh.facets, mesh.vertices, scratch_hit + f0, scratch_dist + f0);
    if (mg.hits == 0) {
      store_history(history, c, ContactHistory{});
      store_history(previous_normal, c, ContactHistory{});
      for (int k = 0; k < 3; ++k) {
        result.force_on_wall[k][c] = 0.0;
        result.moment_on_ball[k][c] = 0.0;
        result.contact_point[k][c] = 0.0;
      }
      result.overlap[c] = -1.0;
      result.kn[c] = 0.0;
      continue;
    }
    const Vec3 n = mg.normal;
    const ContactGeometry g{n, mg.overlap, r - 0.5 * mg.overlap, 0.0};
    const Vec3 q = xb + g.arm1 * n;
    const RollingLinearParams params =
        resolve_ball_wall(mat.ball_wall[p.material[b] * mat.wall_materials + w.material], r, p.inv_mass[b]);
    const Vec3 vb = velocity(p, b), wb = spin(p, b);
    ContactHistory h = load_history(history, c);
    const Vec3 n_old = load_history(previous_normal, c).shear_force;
    const Vec3 rotation = frame_rotation(n, cross(n_old, n), 0.5 * dt * dot(wb, n));
    transport_to_contact_plane(h.shear_force, n, rotation);
    transport_to_contact_plane(h.rolling_moment, n, rotation);
    const ContactForces f =
        rolling_linear_update(params, g, contact_relative_velocity(g, vb, wb, mesh_surface_velocity(w, q), Vec3{}),
                              -wb, h, dt);
    store_history(history, c, h);
    store_history(previous_normal, c, ContactHistory{n, Vec3{}});
    const Vec3* out[3] = {&f.force_on_2, &f.moment_on_1, &q};
    double* const* columns[3] = {result.force_on_wall, result.moment_on_ball, result.contact_point};
    for (int k = 0; k < 3; ++k) {
      columns[k][0][c] = out[k]->x;
      columns[k][1][c] = out[k]->y;
      columns[k][2][c] = out[k]->z;
    }
    result.overlap[c] = mg.overlap;
    result.kn[c] = params.kn;
  }
}

}  // namespace grainlab
