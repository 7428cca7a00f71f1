#pragma once
/// @file wall_mesh.hpp
/// @brief Triangle meshes of the curved walls (docs/physics.md §3.5, §6.3): cylinder, cone frustum, annulus, disk
/// and the closed shear ring, built with CGAL::Surface_mesh and checked with CGAL Polygon_mesh_processing in
/// wall_mesh.cpp, the one translation unit that includes CGAL (style.md §7 rule 11). This header is CGAL-free:
/// a mesh is plain arrays that a kernel can read. VTP and ASCII STL writers live in mesh_io.cpp.
///
/// Geometry conventions (all lengths in m):
/// * Every builder revolves a profile about the vertical axis through `base` (direction +z, docs/physics.md §0).
///   Heights h are measured along the axis from `base` (a vertex sits at base + (ρ cos θ, ρ sin θ, h)), and
///   facet k around spans θ ∈ [2πk/n, 2π(k+1)/n], the first vertex at θ = 0 (+x).
/// * Vertices lie ON the circles (the polygon is inscribed): an n-facet cylinder of radius R and height H has
///   area n·2R sin(π/n)·H, which is 2πRH (1 − π²/(6n²) + O(n⁻⁴)).
/// * Orientation: each triangle (a, b, c) is wound counter-clockwise seen from the side its normal points to,
///   normals[t] = unit (b − a) × (c − a). Builders wind every facet so that this normal points INTO THE SAMPLE
///   (towards the grains). For the closed shear ring the normals point out of the ring's solid body: into the
///   sample on the inner cylinder face, away from the axis on the outer face, up on the top annulus and down on
///   the bottom annulus (CGAL `is_outward_oriented` holds).
/// * Resolution: `facets_around` ≥ 3 facets per turn; `facets_high` ≥ 1 divisions along a cylinder or cone
///   generator, `facets_radial` ≥ 1 divisions of an annulus or disk along the radius. Every division around ×
///   along is a planar quad split into two triangles along the same diagonal; a division touching the axis (disk
///   centre, cone apex) is a fan of single triangles.
///
/// Builders throw InputError (runtime/errors.hpp) for bad dimensions or resolutions, naming the parameter, the
/// value, the unit and the allowed range.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "kernels/vec3.hpp"

namespace grainlab {

/// A triangulated wall surface in plain arrays.
struct TriangleMesh {
  std::vector<Vec3> vertices;                           ///< positions, m
  std::vector<std::array<std::uint32_t, 3>> triangles;  ///< vertex indices, wound as in the file comment
  std::vector<Vec3> normals;                            ///< one unit normal per triangle, into the sample
  std::vector<std::uint32_t> pieces;                    ///< per triangle: which piece of the wall (0 for one-piece meshes)
};

/// Piece tags (TriangleMesh::pieces) of a shear ring.
constexpr std::uint32_t kRingInnerFace = 0;   ///< inner cylinder, R_in: the face the grains touch
constexpr std::uint32_t kRingTopFace = 1;     ///< top annulus, R_in … R_out
constexpr std::uint32_t kRingOuterFace = 2;   ///< outer cylinder, R_out
constexpr std::uint32_t kRingBottomFace = 3;  ///< bottom annulus, R_out … R_in

/// Which side of a cylinder or cone the grains are on.
enum class GrainSide {
  inside,   ///< on the axis side: normals have a negative radial component (inner face of a cell or ring)
  outside,  ///< away from the axis: normals have a positive radial component (outer face of a core)
};

/// Which way an annulus or disk faces the grains.
enum class Facing {
  up,    ///< normal +z (grains above: bottom plate)
  down,  ///< normal −z (grains below: top cap)
};

/// Lateral face of a cylinder of `radius` from h = 0 to h = `height` above `base`; 2·around·high triangles,
/// around·(high + 1) vertices, open (two border circles).
TriangleMesh make_cylinder_mesh(const Vec3& base, double radius, double height, GrainSide grains,
                                std::uint32_t facets_around, std::uint32_t facets_high);

/// Cone frustum from radius r0 at height h0 to radius r1 at height h1 above `base` (h0 ≠ h1; one radius may
/// be 0, an apex); r0 = r1 is a cylinder. "Inside" is the axis side: the normal's radial component is negative
/// and its axial component has the sign of (r1 − r0)·(h1 − h0) (a funnel opening upwards faces up-and-in).
/// 2·around·high triangles, or around·(2·high − 1) with an apex.
TriangleMesh make_cone_mesh(const Vec3& base, double r0, double h0, double r1, double h1, GrainSide grains,
                            std::uint32_t facets_around, std::uint32_t facets_high);

/// Flat ring r_in ≤ ρ ≤ r_out (0 < r_in < r_out) at height h above `base`; 2·around·radial triangles.
TriangleMesh make_annulus_mesh(const Vec3& base, double r_in, double r_out, double h, Facing facing,
                               std::uint32_t facets_around, std::uint32_t facets_radial);

/// Disk ρ ≤ radius at height h above `base`: a centre vertex, fan of `around` triangles, then rings;
/// around·(2·radial − 1) triangles, 1 + around·radial vertices.
TriangleMesh make_disk_mesh(const Vec3& base, double radius, double h, Facing facing, std::uint32_t facets_around,
                            std::uint32_t facets_radial);

/// One ring of the stacked-ring simple shear cell (docs/physics.md §6.3): a closed rigid wall group.
struct ShearRingSpec {
  Vec3 base;                        ///< point on the axis at the ring's bottom face, m
  double inner_radius = 0.035;      ///< R_in = sample radius, m
  double width = 0.005;             ///< w: R_out = R_in + w, m
  double height = 0.00286;          ///< h_r, m (rings stack without gaps)
  std::uint32_t facets_around = 64;
  std::uint32_t facets_high = 1;    ///< divisions of each cylinder face
  std::uint32_t facets_radial = 1;  ///< divisions of each annulus
};

/// Closed, consistently and outward oriented ring surface (a torus topologically: Euler characteristic 0):
/// inner cylinder, top annulus, outer cylinder, bottom annulus sharing their rim vertices, tagged with the
/// kRing*Face pieces. 4·around·(high + radial) triangles, 2·around·(high + radial) vertices.
TriangleMesh make_shear_ring_mesh(const ShearRingSpec& spec);

/// Predicate for check_mesh: true when a facet with this centroid and unit normal faces the sample.
using FacetFacesSample = std::function<bool(const Vec3& centroid, const Vec3& normal)>;

/// What check_mesh found. The per-facet fields (degenerate_facets, area, normals, sample side) are computed on the
/// triangle soup; the fields computed on CGAL's Surface_mesh (closed … volume) only when `polygon_mesh` holds,
/// else they keep their defaults.
struct MeshCheck {
  std::size_t vertex_count = 0;
  std::size_t facet_count = 0;
  bool indices_valid = false;          ///< every index < vertex_count, sizes of normals/pieces match (or are empty); nothing else is checked if false
  bool consistently_oriented = false;  ///< no directed edge is used by two facets (neighbours traverse a shared edge in opposite directions)
  bool polygon_mesh = false;           ///< CGAL PMP::is_polygon_soup_a_polygon_mesh: oriented 2-manifold, no repeated vertex in a facet
  std::size_t degenerate_facets = 0;   ///< CGAL PMP::is_degenerate_triangle_face (exact collinearity)
  std::size_t duplicate_vertices = 0;  ///< vertices at exactly the position of an earlier one (an unwelded seam)
  bool closed = false;                 ///< CGAL::is_closed: no border edge
  std::size_t border_edges = 0;        ///< border halfedges (2·around for an open cylinder)
  long euler_characteristic = 0;       ///< V − E + F of the Surface_mesh (0 for a cylinder or ring, 1 for a disk)
  bool self_intersecting = false;      ///< CGAL PMP::does_self_intersect (degenerate facets count as self-intersections)
  bool outward_oriented = false;       ///< closed, not self-intersecting meshes: CGAL PMP::is_outward_oriented
  double volume = 0.0;                 ///< closed, not self-intersecting meshes: CGAL PMP::volume (> 0 when outward oriented), m³
  double area = 0.0;                   ///< Σ facet areas (CGAL squared_area per facet), m²
  double min_facet_area = 0.0;         ///< m²
  double max_edge_length = 0.0;        ///< m (for the neighbour-search cell size)
  bool normals_match_winding = false;  ///< stored normals are unit and equal the winding normal (within 1e-9)
  bool sample_side_checked = false;    ///< a FacetFacesSample predicate was given
  std::size_t facets_not_facing_sample = 0;  ///< facets for which the predicate is false
  bool normals_into_sample = false;    ///< sample_side_checked and facets_not_facing_sample == 0
};

/// Check any mesh (built here or read from a file) with CGAL; never throws for a bad mesh, it reports it.
MeshCheck check_mesh(const TriangleMesh& mesh, const FacetFacesSample& faces_sample = {});

/// Normal of triangle f: the stored one, or the unit winding normal (b − a) × (c − a) when none are stored.
Vec3 facet_normal(const TriangleMesh& mesh, std::size_t f);

/// ASCII STL, one `facet normal` per triangle (the stored normal, or the winding normal if none are stored).
/// Throws std::invalid_argument for a mesh with out-of-range indices and for a solid name with whitespace.
/// (ParaView's VTP of a mesh: vtk::write_mesh_vtp in runtime/output/vtk.hpp.)
std::string stl_text(const TriangleMesh& mesh, const std::string& solid_name = "grainlab_wall");
/// stl_text written by write_file_atomically (defined in runtime/output/vtk.cpp: the geometry library does no
/// file output); std::runtime_error (DiskFullError for a full disk) if the file cannot be written.
void write_stl(const std::string& path, const TriangleMesh& mesh, const std::string& solid_name = "grainlab_wall");

}  // namespace grainlab
