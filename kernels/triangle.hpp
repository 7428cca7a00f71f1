#pragma once
/// @file triangle.hpp
/// @brief Closest point on a triangle with its Voronoi feature (face, edge, vertex), and the ball–mesh
/// contact rule of docs/physics.md §3.5: ownership of shared edges and vertices, face precedence, and the
/// combination of the accepted hits of one (ball, wall) pair into one contact.
#include <cmath>
#include <cstdint>

#include "kernels/vec3.hpp"

namespace grainlab {

/// Voronoi region of the closest point. Edges are named by their local vertices: edge 0 = (0,1),
/// edge 1 = (1,2), edge 2 = (2,0).
enum FacetFeature : int { kFeatureFace = 0, kFeatureEdge0, kFeatureEdge1, kFeatureEdge2, kFeatureVertex0,
                          kFeatureVertex1, kFeatureVertex2 };

struct FacetHit {
  Vec3 point;   ///< closest point on the triangle, m
  int feature;  ///< FacetFeature
};

/// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection §5.1.5).
inline FacetHit closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, kFeatureVertex0};
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, kFeatureVertex1};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return {a + (d1 / (d1 - d3)) * ab, kFeatureEdge0};
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, kFeatureVertex2};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return {a + (d2 / (d2 - d6)) * ac, kFeatureEdge2};
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return {b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b), kFeatureEdge1};
  const double denom = 1.0 / (va + vb + vc);
  return {a + (vb * denom) * ab + (vc * denom) * ac, kFeatureFace};
}

/// Local vertex indices of an edge feature.
inline void edge_vertices(int feature, int& u, int& v) {
  u = feature - kFeatureEdge0;
  v = (u + 1) % 3;
}

/// One candidate facet of a ball: global vertex ids and the ownership bits (bit k: this facet owns edge k;
/// bit 3 + k: it owns vertex k), fixed at set-up so that every shared edge and vertex has one owner.
struct FacetRef {
  std::uint32_t vertex[3];
  std::uint32_t owner_mask;
};

inline bool facet_has_vertex(const FacetRef& f, std::uint32_t v) {
  return f.vertex[0] == v || f.vertex[1] == v || f.vertex[2] == v;
}

/// Combined contact of one ball with one mesh wall (docs/physics.md §3.5 rule 4: a wall that approximates one
/// smooth surface keeps one contact, keyed by (ball, wall)). Its overlap is the deepest accepted hit and its
/// normal the overlap-weighted mean of the accepted hit directions: both are continuous as the ball moves
/// over faces, edges and vertices, hits entering with zero weight, and a ball in a shallow concave junction
/// (inside a faceted cylinder) is not pushed twice. A sharp concave corner of two separate surfaces (the
/// inside corner of a box) should be built as two walls, each its own contact.
struct MeshContactGeometry {
  Vec3 normal;       ///< unit, from the ball towards the wall
  double overlap;    ///< δ ≥ 0 (−1 if no accepted hit)
  int hits;          ///< accepted hits
};

/// True when facet f bends towards the ball from the plane of facet g (g's normal oriented towards the ball
/// at x): some vertex of f lies in front of g's plane. Coplanar and convex junctions give false.
inline bool bends_towards(const FacetRef& f, const FacetRef& g, const Vec3* vertices, const Vec3& x, double tolerance) {
  const Vec3 g0 = vertices[g.vertex[0]];
  Vec3 n = cross(vertices[g.vertex[1]] - g0, vertices[g.vertex[2]] - g0);
  const double len = norm(n);
  if (!(len > 0.0)) return false;
  n = (dot(x - g0, n) >= 0.0 ? 1.0 / len : -1.0 / len) * n;
  for (int k = 0; k < 3; ++k)
    if (dot(vertices[f.vertex[k]] - g0, n) > tolerance) return true;
  return false;
}

inline bool facets_adjacent(const FacetRef& f, const FacetRef& g) {
  return facet_has_vertex(g, f.vertex[0]) || facet_has_vertex(g, f.vertex[1]) || facet_has_vertex(g, f.vertex[2]);
}

/// Evaluate the n candidate facets `ids[0..n)` (into `all_facets`, vertex positions in `vertices`) of one
/// wall for a ball at x with radius r and combine the accepted hits. Face hits are always kept (at a convex
/// edge two face hits blend into a rounded normal). An edge or vertex hit is accepted by the owning facet only
/// (rule 2), and dropped when a closer (or equally close, earlier) hit on an adjacent facet lies in a plane
/// its facet does not bend towards — the same surface seen again across a coplanar or convex junction
/// (rule 3); across a concave junction it is a second touching surface and is kept. `scratch_*` are
/// caller-provided arrays of at least n entries (no allocation here).
inline MeshContactGeometry combine_facet_hits(const Vec3& x, double r, const std::uint32_t* ids, std::uint32_t n,
                                              const FacetRef* all_facets, const Vec3* vertices,
                                              FacetHit* scratch_hit, double* scratch_dist) {
  for (std::uint32_t k = 0; k < n; ++k) {
    const FacetRef& f = all_facets[ids[k]];
    scratch_hit[k] = closest_point_on_triangle(x, vertices[f.vertex[0]], vertices[f.vertex[1]], vertices[f.vertex[2]]);
    scratch_dist[k] = norm(scratch_hit[k].point - x);
  }
  const double flat = 1e-9 * r;  // below this a junction counts as coplanar
  Vec3 weighted{};
  double deepest = -1.0;
  int hits = 0;
  for (std::uint32_t k = 0; k < n; ++k) {
    if (!(scratch_dist[k] < r)) continue;
    const int feature = scratch_hit[k].feature;
    const FacetRef& f = all_facets[ids[k]];
    bool accept = true;
    if (feature != kFeatureFace) {
      accept = feature <= kFeatureEdge2 ? ((f.owner_mask >> (feature - kFeatureEdge0)) & 1u)
                                        : ((f.owner_mask >> (3 + feature - kFeatureVertex0)) & 1u);
      for (std::uint32_t m = 0; accept && m < n; ++m) {
        if (m == k || !(scratch_dist[m] < r)) continue;
        const bool closer = scratch_dist[m] < scratch_dist[k] || (scratch_dist[m] == scratch_dist[k] && m < k);
        const FacetRef& g = all_facets[ids[m]];
        if (closer && facets_adjacent(f, g) && !bends_towards(f, g, vertices, x, flat)) accept = false;
      }
    }
    if (!accept) continue;
    const double d = scratch_dist[k];
    const Vec3 nk = d > 0.0 ? (1.0 / d) * (scratch_hit[k].point - x) : Vec3{0.0, 0.0, -1.0};
    weighted += (r - d) * nk;
    deepest = r - d > deepest ? r - d : deepest;
    ++hits;
  }
  MeshContactGeometry g{{0.0, 0.0, 1.0}, -1.0, hits};
  const double len = norm(weighted);
  if (hits > 0) {
    g.overlap = deepest;
    if (len > 0.0) g.normal = (1.0 / len) * weighted;
  }
  return g;
}

/// One triangle-mesh wall group, a kinematic rigid body (plain data shared by kernels and runtime).
struct MeshWall {
  std::uint32_t material = 0;
  Vec3 velocity;         ///< prescribed translational velocity, m/s
  Vec3 reference_point;  ///< moments are taken about it; moves with the group, m
  Vec3 axis_point;       ///< axis of radial motion (point, unit direction)
  Vec3 axis{0.0, 0.0, 1.0};
  double radial_rate = 0.0;  ///< Ṙ: every vertex moves along its radial direction at this speed, m/s
  double radius_change = 0.0;  ///< ∫ Ṙ dt since the wall was added, m (a cylinder's radius is R0 + this)
  bool fixed[3] = {false, false, false};  ///< translation blocked along x, y, z (e.g. rings: fixed in z)
  std::uint32_t first_facet = 0, facet_count = 0;
  std::uint32_t first_vertex = 0, vertex_count = 0;
};

/// Surface velocity of a mesh wall at point q: translation plus radial expansion Ṙ e_r, m/s.
inline Vec3 mesh_surface_velocity(const MeshWall& m, const Vec3& q) {
  const Vec3 rel = q - m.axis_point;
  const Vec3 radial = rel - dot(rel, m.axis) * m.axis;
  const double rho = norm(radial);
  return (m.radial_rate != 0.0 && rho > 0.0) ? m.velocity + (m.radial_rate / rho) * radial : m.velocity;
}

}  // namespace grainlab
