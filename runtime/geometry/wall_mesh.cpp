/// @file wall_mesh.cpp
/// @brief The one CGAL translation unit (style.md §7 rule 11): wall meshes built as CGAL::Surface_mesh by
/// revolving a (ρ, h) profile about the z axis, checked with Polygon_mesh_processing, returned as plain arrays.
#include "runtime/geometry/wall_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <utility>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/compute_normal.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/shape_predicates.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>

#include "runtime/errors.hpp"

namespace grainlab {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

constexpr double kTwoPi = 6.283185307179586476925286766559005768;

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

[[noreturn]] void fail(const char* who, const std::string& what) { throw InputError(std::string(who) + ": " + what); }

void require_finite(const char* who, const char* name, double v) {
  if (!std::isfinite(v)) fail(who, std::string(name) + " = " + num(v) + " m, must be finite");
}

void require_positive(const char* who, const char* name, double v) {
  require_finite(who, name, v);
  if (!(v > 0.0)) fail(who, std::string(name) + " = " + num(v) + " m, must be > 0");
}

void require_base(const char* who, const Vec3& base) {
  require_finite(who, "base.x", base.x);
  require_finite(who, "base.y", base.y);
  require_finite(who, "base.z", base.z);
}

constexpr std::uint32_t kMaxDivisions = 1u << 20;

void require_divisions(const char* who, const char* name, std::uint32_t v, std::uint32_t min) {
  if (v < min || v > kMaxDivisions)
    fail(who, std::string(name) + " = " + std::to_string(v) + ", must be in [" + std::to_string(min) + ", " +
                  std::to_string(kMaxDivisions) + "]");
}

/// One straight piece of the meridian profile, from (ρ0, h0) to (ρ1, h1), split into `divisions` equal parts.
/// Its facets' normal is the profile tangent turned by +90° in the (ρ, h) plane: (−Δh, Δρ) (see revolve).
struct Segment {
  double rho0, h0, rho1, h1;
  std::uint32_t divisions;
  std::uint32_t piece;
};

/// Revolve the profile (consecutive segments share end points; `closed`: the last ends where the first starts)
/// about the z axis through `base` with `around` facets per turn.
///
/// Winding: the quad between profile nodes j, j+1 and angles k, k+1 is a = (j, k), b = (j+1, k),
/// c = (j+1, k+1), d = (j, k+1); a→b runs along the profile (ρ̂ Δρ + ẑ Δh), b→c along e_θ, so
/// (b − a) × (c − b) ∝ Δρ (e_r × e_θ) + Δh (e_z × e_θ) = Δρ e_z − Δh e_r. Triangles (a, b, c) and (a, c, d);
/// a node on the axis (ρ = 0) is one vertex and its quads degenerate to the single triangle that remains.
Mesh revolve(const char* who, const Vec3& base, const std::vector<Segment>& segments, bool closed,
             std::uint32_t around, std::vector<std::uint32_t>& face_piece) {
  struct Node {
    double rho, h;
    std::uint32_t piece;  // piece of the division from this node to the next
  };
  std::vector<Node> nodes;
  for (const Segment& s : segments) {
    for (std::uint32_t i = 0; i < s.divisions; ++i) {
      const double t = static_cast<double>(i) / static_cast<double>(s.divisions);
      nodes.push_back({i == 0 ? s.rho0 : s.rho0 + t * (s.rho1 - s.rho0), i == 0 ? s.h0 : s.h0 + t * (s.h1 - s.h0),
                       s.piece});
    }
  }
  if (!closed) nodes.push_back({segments.back().rho1, segments.back().h1, 0});

  std::uint64_t vertex_estimate = 0;
  for (const Node& n : nodes) vertex_estimate += n.rho == 0.0 ? 1 : around;
  if (vertex_estimate > std::numeric_limits<std::uint32_t>::max() / 2)
    fail(who, "resolution gives " + std::to_string(vertex_estimate) + " vertices, more than 32-bit indices allow");

  // Angles: cos/sin of 2πk/n, with the quarter turns exact so that coordinates are symmetric.
  std::vector<double> cs(around), sn(around);
  for (std::uint32_t k = 0; k < around; ++k) {
    const double theta = kTwoPi * static_cast<double>(k) / static_cast<double>(around);
    cs[k] = std::cos(theta);
    sn[k] = std::sin(theta);
    if (4 * k == around) cs[k] = 0.0, sn[k] = 1.0;
    if (2 * k == around) cs[k] = -1.0, sn[k] = 0.0;
    if (4 * k == 3 * around) cs[k] = 0.0, sn[k] = -1.0;
  }

  Mesh mesh;
  mesh.reserve(static_cast<Mesh::size_type>(vertex_estimate), 0, 0);
  std::vector<std::vector<Mesh::Vertex_index>> ring(nodes.size());
  for (std::size_t j = 0; j < nodes.size(); ++j) {
    const Node& n = nodes[j];
    if (n.rho == 0.0) {
      ring[j].assign(around, mesh.add_vertex(Point(base.x, base.y, base.z + n.h)));
    } else {
      ring[j].resize(around);
      for (std::uint32_t k = 0; k < around; ++k)
        ring[j][k] = mesh.add_vertex(Point(base.x + n.rho * cs[k], base.y + n.rho * sn[k], base.z + n.h));
    }
  }

  const std::size_t strips = closed ? nodes.size() : nodes.size() - 1;
  auto add = [&](Mesh::Vertex_index p, Mesh::Vertex_index q, Mesh::Vertex_index r, std::uint32_t piece) {
    if (mesh.add_face(p, q, r) == Mesh::null_face())
      throw std::logic_error(std::string(who) + ": CGAL rejected a facet (non-manifold or inconsistent winding)");
    face_piece.push_back(piece);
  };
  for (std::size_t j = 0; j < strips; ++j) {
    const std::size_t j1 = (j + 1) % nodes.size();
    const bool axis0 = nodes[j].rho == 0.0, axis1 = nodes[j1].rho == 0.0;
    if (axis0 && axis1) throw std::logic_error(std::string(who) + ": profile division lies on the axis");
    for (std::uint32_t k = 0; k < around; ++k) {
      const std::uint32_t k1 = (k + 1) % around;
      const auto a = ring[j][k], b = ring[j1][k], c = ring[j1][k1], d = ring[j][k1];
      if (!axis1) add(a, b, c, nodes[j].piece);
      if (!axis0) add(a, axis1 ? b : c, d, nodes[j].piece);
    }
  }
  return mesh;
}

/// The builders' own gate: what they hand out is a valid, non-degenerate triangle mesh, closed exactly when
/// expected and then outward oriented.
void verify_built(const char* who, const Mesh& mesh, bool expect_closed) {
  if (!CGAL::is_valid_polygon_mesh(mesh) || !CGAL::is_triangle_mesh(mesh))
    throw std::logic_error(std::string(who) + ": CGAL finds the generated mesh invalid");
  for (Mesh::Face_index f : mesh.faces())
    if (PMP::is_degenerate_triangle_face(f, mesh))
      fail(who, "a facet is degenerate in floating point (dimensions too small for this resolution)");
  if (CGAL::is_closed(mesh) != expect_closed)
    throw std::logic_error(std::string(who) + (expect_closed ? ": mesh is not closed" : ": mesh is unexpectedly closed"));
  if (expect_closed && !PMP::is_outward_oriented(mesh))
    throw std::logic_error(std::string(who) + ": closed mesh is not outward oriented");
}

TriangleMesh to_plain(const Mesh& mesh, std::vector<std::uint32_t> face_piece) {
  TriangleMesh out;
  out.vertices.reserve(mesh.number_of_vertices());
  for (Mesh::Vertex_index v : mesh.vertices()) {
    const Point& p = mesh.point(v);
    out.vertices.push_back({p.x(), p.y(), p.z()});
  }
  out.triangles.reserve(mesh.number_of_faces());
  out.normals.reserve(mesh.number_of_faces());
  for (Mesh::Face_index f : mesh.faces()) {
    std::array<std::uint32_t, 3> t{};
    std::size_t i = 0;
    for (Mesh::Vertex_index v : CGAL::vertices_around_face(mesh.halfedge(f), mesh))
      t[i++] = static_cast<std::uint32_t>(v.idx());
    out.triangles.push_back(t);
    const Kernel::Vector_3 n = PMP::compute_face_normal(f, mesh);
    out.normals.push_back({n.x(), n.y(), n.z()});
  }
  out.pieces = std::move(face_piece);
  return out;
}

TriangleMesh build(const char* who, const Vec3& base, const std::vector<Segment>& segments, bool closed,
                   std::uint32_t around) {
  std::vector<std::uint32_t> face_piece;
  const Mesh mesh = revolve(who, base, segments, closed, around, face_piece);
  verify_built(who, mesh, closed);
  return to_plain(mesh, std::move(face_piece));
}

Point to_point(const Vec3& v) { return Point(v.x, v.y, v.z); }

}  // namespace

TriangleMesh make_cylinder_mesh(const Vec3& base, double radius, double height, GrainSide grains,
                                std::uint32_t facets_around, std::uint32_t facets_high) {
  const char* who = "make_cylinder_mesh";
  require_base(who, base);
  require_positive(who, "radius", radius);
  require_positive(who, "height", height);
  require_divisions(who, "facets_around", facets_around, 3);
  require_divisions(who, "facets_high", facets_high, 1);
  // Upwards along the wall gives the normal −e_r (towards the axis).
  const Segment s = grains == GrainSide::inside ? Segment{radius, 0.0, radius, height, facets_high, 0}
                                                : Segment{radius, height, radius, 0.0, facets_high, 0};
  return build(who, base, {s}, false, facets_around);
}

TriangleMesh make_cone_mesh(const Vec3& base, double r0, double h0, double r1, double h1, GrainSide grains,
                            std::uint32_t facets_around, std::uint32_t facets_high) {
  const char* who = "make_cone_mesh";
  require_base(who, base);
  require_finite(who, "r0", r0);
  require_finite(who, "r1", r1);
  require_finite(who, "h0", h0);
  require_finite(who, "h1", h1);
  if (r0 < 0.0) fail(who, "r0 = " + num(r0) + " m, must be >= 0");
  if (r1 < 0.0) fail(who, "r1 = " + num(r1) + " m, must be >= 0");
  if (r0 == 0.0 && r1 == 0.0) fail(who, "r0 = r1 = 0 m, at least one radius must be > 0");
  if (h0 == h1) fail(who, "h0 = h1 = " + num(h0) + " m, must differ (use make_annulus_mesh for a flat ring)");
  require_divisions(who, "facets_around", facets_around, 3);
  require_divisions(who, "facets_high", facets_high, 1);
  // Upwards (Δh > 0) gives a negative radial normal component: the inside.
  Segment s = h1 > h0 ? Segment{r0, h0, r1, h1, facets_high, 0} : Segment{r1, h1, r0, h0, facets_high, 0};
  if (grains == GrainSide::outside) s = Segment{s.rho1, s.h1, s.rho0, s.h0, facets_high, 0};
  return build(who, base, {s}, false, facets_around);
}

TriangleMesh make_annulus_mesh(const Vec3& base, double r_in, double r_out, double h, Facing facing,
                               std::uint32_t facets_around, std::uint32_t facets_radial) {
  const char* who = "make_annulus_mesh";
  require_base(who, base);
  require_positive(who, "r_in", r_in);
  require_positive(who, "r_out", r_out);
  require_finite(who, "h", h);
  if (!(r_out > r_in)) fail(who, "r_out = " + num(r_out) + " m, must be > r_in = " + num(r_in) + " m");
  require_divisions(who, "facets_around", facets_around, 3);
  require_divisions(who, "facets_radial", facets_radial, 1);
  // Outwards along the radius (Δρ > 0) gives the normal +z.
  const Segment s = facing == Facing::up ? Segment{r_in, h, r_out, h, facets_radial, 0}
                                         : Segment{r_out, h, r_in, h, facets_radial, 0};
  return build(who, base, {s}, false, facets_around);
}

TriangleMesh make_disk_mesh(const Vec3& base, double radius, double h, Facing facing, std::uint32_t facets_around,
                            std::uint32_t facets_radial) {
  const char* who = "make_disk_mesh";
  require_base(who, base);
  require_positive(who, "radius", radius);
  require_finite(who, "h", h);
  require_divisions(who, "facets_around", facets_around, 3);
  require_divisions(who, "facets_radial", facets_radial, 1);
  const Segment s = facing == Facing::up ? Segment{0.0, h, radius, h, facets_radial, 0}
                                         : Segment{radius, h, 0.0, h, facets_radial, 0};
  return build(who, base, {s}, false, facets_around);
}

TriangleMesh make_shear_ring_mesh(const ShearRingSpec& spec) {
  const char* who = "make_shear_ring_mesh";
  require_base(who, spec.base);
  require_positive(who, "inner_radius", spec.inner_radius);
  require_positive(who, "width", spec.width);
  require_positive(who, "height", spec.height);
  require_divisions(who, "facets_around", spec.facets_around, 3);
  require_divisions(who, "facets_high", spec.facets_high, 1);
  require_divisions(who, "facets_radial", spec.facets_radial, 1);
  const double ri = spec.inner_radius, ro = spec.inner_radius + spec.width, hr = spec.height;
  if (!(ro > ri)) fail(who, "width = " + num(spec.width) + " m is lost in inner_radius = " + num(ri) + " m");
  // The ring's cross-section traversed clockwise in the (ρ, h) plane, so that (−Δh, Δρ) points out of the body.
  const std::vector<Segment> profile = {
      {ri, 0.0, ri, hr, spec.facets_high, kRingInnerFace},     // up the inner face: normal −e_r
      {ri, hr, ro, hr, spec.facets_radial, kRingTopFace},      // out along the top: normal +z
      {ro, hr, ro, 0.0, spec.facets_high, kRingOuterFace},     // down the outer face: normal +e_r
      {ro, 0.0, ri, 0.0, spec.facets_radial, kRingBottomFace}, // in along the bottom: normal −z
  };
  return build(who, spec.base, profile, true, spec.facets_around);
}

MeshCheck check_mesh(const TriangleMesh& mesh, const FacetFacesSample& faces_sample) {
  MeshCheck r;
  r.vertex_count = mesh.vertices.size();
  r.facet_count = mesh.triangles.size();
  const bool sizes_ok = (mesh.normals.empty() || mesh.normals.size() == mesh.triangles.size()) &&
                        (mesh.pieces.empty() || mesh.pieces.size() == mesh.triangles.size());
  bool indices_ok = true;
  for (const auto& t : mesh.triangles)
    for (std::uint32_t v : t) indices_ok = indices_ok && v < mesh.vertices.size();
  r.indices_valid = sizes_ok && indices_ok;
  if (!r.indices_valid) return r;

  std::vector<Point> points;
  points.reserve(mesh.vertices.size());
  for (const Vec3& v : mesh.vertices) points.push_back(to_point(v));

  // Per facet, on the soup: area, degeneracy, edge length, normals.
  r.min_facet_area = mesh.triangles.empty() ? 0.0 : std::numeric_limits<double>::infinity();
  r.normals_match_winding = mesh.normals.size() == mesh.triangles.size();
  r.sample_side_checked = static_cast<bool>(faces_sample);
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const auto& t = mesh.triangles[f];
    const Point &p = points[t[0]], &q = points[t[1]], &s = points[t[2]];
    const double a = std::sqrt(CGAL::squared_area(p, q, s));
    r.area += a;
    r.min_facet_area = std::min(r.min_facet_area, a);
    if (CGAL::collinear(p, q, s)) ++r.degenerate_facets;
    r.max_edge_length = std::max({r.max_edge_length, std::sqrt(CGAL::squared_distance(p, q)),
                                  std::sqrt(CGAL::squared_distance(q, s)), std::sqrt(CGAL::squared_distance(s, p))});
    const Vec3 &va = mesh.vertices[t[0]], &vb = mesh.vertices[t[1]], &vc = mesh.vertices[t[2]];
    const Vec3 w = cross(vb - va, vc - va);
    const double wn = norm(w);
    if (r.normals_match_winding) {
      const Vec3& n = mesh.normals[f];
      const bool unit = std::abs(norm(n) - 1.0) <= 1e-9;
      const bool along = wn > 0.0 && dot(n, w) >= (1.0 - 1e-9) * wn;
      r.normals_match_winding = unit && along;
    }
    if (faces_sample) {
      const Vec3 centroid = (1.0 / 3.0) * (va + vb + vc);
      const Vec3 n = mesh.normals.size() == mesh.triangles.size() ? mesh.normals[f]
                                                                  : (wn > 0.0 ? (1.0 / wn) * w : Vec3{});
      if (!faces_sample(centroid, n)) ++r.facets_not_facing_sample;
    }
  }
  r.normals_into_sample = r.sample_side_checked && r.facets_not_facing_sample == 0;

  // Exactly coincident vertices (an unwelded seam leaves the mesh open although it looks closed).
  {
    std::vector<std::tuple<double, double, double>> keys;
    keys.reserve(mesh.vertices.size());
    for (const Vec3& v : mesh.vertices) keys.emplace_back(v.x, v.y, v.z);
    std::sort(keys.begin(), keys.end());
    for (std::size_t i = 1; i < keys.size(); ++i)
      if (keys[i] == keys[i - 1]) ++r.duplicate_vertices;
  }

  // Orientation: a directed edge used twice means two neighbours are wound the same way (or three facets meet).
  {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> directed;
    directed.reserve(3 * mesh.triangles.size());
    for (const auto& t : mesh.triangles)
      for (int e = 0; e < 3; ++e) directed.emplace_back(t[e], t[(e + 1) % 3]);
    std::sort(directed.begin(), directed.end());
    r.consistently_oriented = std::adjacent_find(directed.begin(), directed.end()) == directed.end();
  }

  std::vector<std::array<std::size_t, 3>> polygons;
  polygons.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) polygons.push_back({t[0], t[1], t[2]});
  r.polygon_mesh = PMP::is_polygon_soup_a_polygon_mesh(polygons);
  if (!r.polygon_mesh) return r;

  Mesh sm;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, sm);
  r.closed = CGAL::is_closed(sm);
  for (Mesh::Halfedge_index h : sm.halfedges())
    if (sm.is_border(h)) ++r.border_edges;
  r.euler_characteristic = static_cast<long>(sm.number_of_vertices()) - static_cast<long>(sm.number_of_edges()) +
                           static_cast<long>(sm.number_of_faces());
  r.self_intersecting = PMP::does_self_intersect(sm);  // degenerate facets count as self-intersections
  if (r.closed && !r.self_intersecting) {  // is_outward_oriented's precondition
    r.outward_oriented = PMP::is_outward_oriented(sm);
    r.volume = PMP::volume(sm);
  }
  return r;
}

}  // namespace grainlab
