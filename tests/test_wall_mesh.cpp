// Wall meshes (runtime/geometry): facet counts, areas and volumes against the inscribed-polygon closed forms,
// orientation (normals into the sample), CGAL checks of every builder, the checker on broken meshes, and the
// VTP/STL writers read back.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <tuple>

#include "runtime/errors.hpp"
#include "runtime/geometry/wall_mesh.hpp"
#include "tests/test_files.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;
using grainlab::testing::read_text;
using grainlab::testing::TempDir;

namespace {

namespace fs = std::filesystem;

constexpr double kPiMesh = 3.14159265358979323846;

/// Radial component of v at the point p, for the axis through `base` along z.
double radial(const Vec3& base, const Vec3& p, const Vec3& v) {
  const double dx = p.x - base.x, dy = p.y - base.y;
  return (v.x * dx + v.y * dy) / std::hypot(dx, dy);
}

Vec3 centroid(const TriangleMesh& m, std::size_t f) {
  const auto& t = m.triangles[f];
  return (1.0 / 3.0) * (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]);
}

/// Area of the n-gon inscribed in a circle of radius r.
double polygon_area(std::uint32_t n, double r) { return 0.5 * n * std::sin(2.0 * kPiMesh / n) * r * r; }

/// Lateral area of the n-facet frustum inscribed in the cone r0@h0 → r1@h1: n isosceles trapezoids with
/// parallel sides 2 r sin(π/n) and height = distance between the chords' midpoints.
double frustum_area(std::uint32_t n, double r0, double h0, double r1, double h1) {
  const double c = std::cos(kPiMesh / n), s = std::sin(kPiMesh / n);
  const double slant = std::hypot((r1 - r0) * c, h1 - h0);
  return n * (r0 + r1) * s * slant;
}

}  // namespace

TEST_CASE("inner cylinder: exact counts, inscribed-polygon area, normals towards the axis", "[mesh]") {
  const Vec3 base{0.01, -0.02, 0.003};
  const double R = 0.035, H = 0.0286;
  for (std::uint32_t n : {3u, 8u, 64u, 257u}) {
    for (std::uint32_t m : {1u, 3u}) {
      const TriangleMesh mesh = make_cylinder_mesh(base, R, H, GrainSide::inside, n, m);
      REQUIRE(mesh.triangles.size() == 2u * n * m);
      REQUIRE(mesh.vertices.size() == n * (m + 1u));
      REQUIRE(mesh.normals.size() == mesh.triangles.size());
      REQUIRE(mesh.pieces.size() == mesh.triangles.size());

      const MeshCheck c = check_mesh(mesh, [&](const Vec3& p, const Vec3& nrm) { return radial(base, p, nrm) < 0.0; });
      REQUIRE(c.indices_valid);
      REQUIRE(c.polygon_mesh);
      REQUIRE(c.consistently_oriented);
      REQUIRE(c.degenerate_facets == 0);
      REQUIRE(c.duplicate_vertices == 0);
      REQUIRE_FALSE(c.closed);
      REQUIRE(c.border_edges == 2u * n);
      REQUIRE(c.euler_characteristic == 0);
      REQUIRE_FALSE(c.self_intersecting);
      REQUIRE(c.normals_match_winding);
      REQUIRE(c.normals_into_sample);
      REQUIRE(c.facet_count == 2u * n * m);

      // Inscribed polygon: exact up to rounding; the circle's area within its discretisation bound π²/(6n²).
      const double polygonal = n * 2.0 * R * std::sin(kPiMesh / n) * H;
      const double smooth = 2.0 * kPiMesh * R * H;
      REQUIRE(c.area == Approx(polygonal).epsilon(1e-12));
      REQUIRE(c.area < smooth);
      REQUIRE(smooth - c.area <= smooth * kPiMesh * kPiMesh / (6.0 * n * n));
    }
  }
  // Vertices on the circle and within the height; normals horizontal and exactly inward at facet centres.
  const std::uint32_t n = 64;
  const TriangleMesh mesh = make_cylinder_mesh(base, R, H, GrainSide::inside, n, 2);
  for (const Vec3& v : mesh.vertices) {
    REQUIRE(std::hypot(v.x - base.x, v.y - base.y) == Approx(R).epsilon(1e-14));
    REQUIRE(v.z - base.z >= -1e-18);
    REQUIRE(v.z - base.z <= H * (1 + 1e-15));
  }
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Vec3& nrm = mesh.normals[f];
    REQUIRE(norm(nrm) == Approx(1.0).epsilon(1e-14));
    REQUIRE(std::abs(nrm.z) < 1e-12);
    // At a triangle's centroid the facet's inward normal is within π/n of −e_r.
    REQUIRE(radial(base, centroid(mesh, f), nrm) <= -std::cos(kPiMesh / n) + 1e-12);
  }
}

TEST_CASE("outer cylinder face: normals away from the axis", "[mesh]") {
  const Vec3 base{};
  const TriangleMesh mesh = make_cylinder_mesh(base, 0.02, 0.05, GrainSide::outside, 48, 2);
  REQUIRE(mesh.triangles.size() == 2u * 48 * 2);
  const MeshCheck c = check_mesh(mesh, [&](const Vec3& p, const Vec3& nrm) { return radial(base, p, nrm) > 0.0; });
  REQUIRE(c.polygon_mesh);
  REQUIRE(c.normals_match_winding);
  REQUIRE(c.normals_into_sample);
  REQUIRE(c.area == Approx(48 * 2 * 0.02 * std::sin(kPiMesh / 48) * 0.05).epsilon(1e-12));
}

TEST_CASE("cone frustum: counts, trapezoid area, normal direction; apex makes a fan", "[mesh]") {
  const Vec3 base{0.0, 0.0, 0.1};
  const std::uint32_t n = 60, m = 4;
  SECTION("funnel opening upwards, grains inside: normals face in and up") {
    const double r0 = 0.01, h0 = 0.0, r1 = 0.03, h1 = 0.02;
    const TriangleMesh mesh = make_cone_mesh(base, r0, h0, r1, h1, GrainSide::inside, n, m);
    REQUIRE(mesh.triangles.size() == 2u * n * m);
    const MeshCheck c = check_mesh(mesh, [&](const Vec3& p, const Vec3& nrm) {
      return radial(base, p, nrm) < 0.0 && nrm.z > 0.0;
    });
    REQUIRE(c.polygon_mesh);
    REQUIRE(c.degenerate_facets == 0);
    REQUIRE(c.normals_match_winding);
    REQUIRE(c.normals_into_sample);
    REQUIRE(c.area == Approx(frustum_area(n, r0, h0, r1, h1)).epsilon(1e-12));
    // Smooth cone: the chords lose sin(π/n)/(π/n) ≥ 1 − π²/(6n²), the slant at most a factor cos(π/n).
    const double smooth = kPiMesh * (r0 + r1) * std::hypot(r1 - r0, h1 - h0);
    REQUIRE(c.area < smooth);
    REQUIRE(smooth - c.area <= smooth * 2.0 * kPiMesh * kPiMesh / (3.0 * n * n));
    // Smooth-cone normal at the mid-height ring: (−Δh e_r + Δr e_z)/L, met by the facet normals up to π/n.
    const double L = std::hypot(r1 - r0, h1 - h0);
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f)
      REQUIRE(mesh.normals[f].z == Approx((r1 - r0) / L * std::cos(kPiMesh / n) /
                                          std::hypot((r1 - r0) / L * std::cos(kPiMesh / n), (h1 - h0) / L))
                                       .epsilon(1e-12));
  }
  SECTION("heights given top first and grains outside: normals face out") {
    const TriangleMesh mesh = make_cone_mesh(base, 0.03, 0.02, 0.01, 0.0, GrainSide::outside, n, m);
    const MeshCheck c = check_mesh(mesh, [&](const Vec3& p, const Vec3& nrm) {
      return radial(base, p, nrm) > 0.0 && nrm.z < 0.0;
    });
    REQUIRE(c.normals_into_sample);
    REQUIRE(c.area == Approx(frustum_area(n, 0.01, 0.0, 0.03, 0.02)).epsilon(1e-12));
  }
  SECTION("cone to an apex") {
    const TriangleMesh mesh = make_cone_mesh(base, 0.02, 0.0, 0.0, 0.03, GrainSide::inside, n, m);
    REQUIRE(mesh.triangles.size() == n * (2u * m - 1u));
    REQUIRE(mesh.vertices.size() == n * m + 1u);
    const MeshCheck c = check_mesh(mesh, [&](const Vec3& p, const Vec3& nrm) { return radial(base, p, nrm) < 0.0; });
    REQUIRE(c.polygon_mesh);
    REQUIRE(c.degenerate_facets == 0);
    REQUIRE(c.border_edges == n);
    REQUIRE(c.euler_characteristic == 1);
    REQUIRE(c.normals_into_sample);
    REQUIRE(c.area == Approx(frustum_area(n, 0.02, 0.0, 0.0, 0.03)).epsilon(1e-12));
  }
  SECTION("equal radii is a cylinder") {
    const TriangleMesh cone = make_cone_mesh(base, 0.02, 0.0, 0.02, 0.05, GrainSide::inside, n, m);
    const TriangleMesh cyl = make_cylinder_mesh(base, 0.02, 0.05, GrainSide::inside, n, m);
    REQUIRE(check_mesh(cone).area == Approx(check_mesh(cyl).area).epsilon(1e-13));
  }
}

TEST_CASE("annulus and disk: counts, polygon areas, normals up or down", "[mesh]") {
  const Vec3 base{0.5, 0.25, -0.125};
  const std::uint32_t n = 72, m = 3;
  const double ri = 0.035, ro = 0.040, h = 0.01;
  for (Facing facing : {Facing::up, Facing::down}) {
    const double sign = facing == Facing::up ? 1.0 : -1.0;
    const TriangleMesh ring = make_annulus_mesh(base, ri, ro, h, facing, n, m);
    REQUIRE(ring.triangles.size() == 2u * n * m);
    REQUIRE(ring.vertices.size() == n * (m + 1u));
    const MeshCheck c = check_mesh(ring, [&](const Vec3&, const Vec3& nrm) { return sign * nrm.z > 0.0; });
    REQUIRE(c.polygon_mesh);
    REQUIRE(c.degenerate_facets == 0);
    REQUIRE(c.euler_characteristic == 0);
    REQUIRE(c.border_edges == 2u * n);
    REQUIRE(c.normals_into_sample);
    REQUIRE(c.area == Approx(polygon_area(n, ro) - polygon_area(n, ri)).epsilon(1e-12));
    for (const Vec3& nrm : ring.normals) REQUIRE(nrm.z == Approx(sign).epsilon(1e-15));
    for (const Vec3& v : ring.vertices) REQUIRE(v.z == base.z + h);

    const TriangleMesh disk = make_disk_mesh(base, ro, h, facing, n, m);
    REQUIRE(disk.triangles.size() == n * (2u * m - 1u));
    REQUIRE(disk.vertices.size() == 1u + n * m);
    const MeshCheck d = check_mesh(disk, [&](const Vec3&, const Vec3& nrm) { return sign * nrm.z > 0.0; });
    REQUIRE(d.polygon_mesh);
    REQUIRE(d.degenerate_facets == 0);
    REQUIRE(d.euler_characteristic == 1);
    REQUIRE(d.border_edges == n);
    REQUIRE(d.normals_into_sample);
    REQUIRE(d.area == Approx(polygon_area(n, ro)).epsilon(1e-12));
    REQUIRE(kPiMesh * ro * ro - d.area <= kPiMesh * ro * ro * 2.0 * kPiMesh * kPiMesh / (3.0 * n * n));
  }
}

TEST_CASE("shear ring: closed, consistently and outward oriented, polygonal annulus volume", "[mesh]") {
  // Paper geometry (docs/physics.md §6.3): R_in = 35 mm, w = 5 mm, h_r = H/10 = 2.86 mm.
  ShearRingSpec spec;
  spec.base = {0.001, 0.002, 0.0143};
  spec.inner_radius = 0.035;
  spec.width = 0.005;
  spec.height = 0.00286;
  for (std::uint32_t n : {16u, 128u}) {
    for (std::uint32_t mh : {1u, 2u}) {
      for (std::uint32_t mr : {1u, 3u}) {
        spec.facets_around = n;
        spec.facets_high = mh;
        spec.facets_radial = mr;
        const TriangleMesh mesh = make_shear_ring_mesh(spec);
        REQUIRE(mesh.triangles.size() == 4u * n * (mh + mr));
        REQUIRE(mesh.vertices.size() == 2u * n * (mh + mr));

        const double ri = spec.inner_radius, ro = ri + spec.width, hr = spec.height;
        // Out of the ring body, judged by where the facet is: up on the top annulus, down on the bottom one,
        // towards the axis on the inner face (the sample), away on the outer face.
        const MeshCheck c = check_mesh(mesh, [&](const Vec3& p, const Vec3& nrm) {
          const double rho = std::hypot(p.x - spec.base.x, p.y - spec.base.y), h = p.z - spec.base.z;
          if (std::abs(h - hr) < 1e-12) return nrm.z > 0.0;
          if (std::abs(h) < 1e-12) return nrm.z < 0.0;
          if (rho < ri) return radial(spec.base, p, nrm) < 0.0;
          return rho < ro && radial(spec.base, p, nrm) > 0.0;
        });
        REQUIRE(c.polygon_mesh);
        REQUIRE(c.consistently_oriented);
        REQUIRE(c.closed);
        REQUIRE(c.border_edges == 0);
        REQUIRE(c.euler_characteristic == 0);  // a torus
        REQUIRE(c.outward_oriented);
        REQUIRE_FALSE(c.self_intersecting);
        REQUIRE(c.degenerate_facets == 0);
        REQUIRE(c.duplicate_vertices == 0);
        REQUIRE(c.normals_match_winding);
        REQUIRE(c.normals_into_sample);

        const double chord = 2.0 * std::sin(kPiMesh / n);
        const double area = n * chord * (ri + ro) * hr + 2.0 * (polygon_area(n, ro) - polygon_area(n, ri));
        REQUIRE(c.area == Approx(area).epsilon(1e-12));
        const double volume = (polygon_area(n, ro) - polygon_area(n, ri)) * hr;
        REQUIRE(c.volume == Approx(volume).epsilon(1e-10));
        const double smooth = kPiMesh * (ro * ro - ri * ri) * hr;
        REQUIRE(c.volume < smooth);
        REQUIRE(smooth - c.volume <= smooth * 2.0 * kPiMesh * kPiMesh / (3.0 * n * n));
      }
    }
  }
  // Piece tags and the normal of each piece.
  spec.facets_around = 64;
  spec.facets_high = 2;
  spec.facets_radial = 2;
  const TriangleMesh mesh = make_shear_ring_mesh(spec);
  std::array<std::size_t, 4> count{};
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Vec3 p = centroid(mesh, f), nrm = mesh.normals[f];
    switch (mesh.pieces[f]) {
      case kRingInnerFace: REQUIRE(radial(spec.base, p, nrm) <= -std::cos(kPiMesh / 64) + 1e-12); break;
      case kRingOuterFace: REQUIRE(radial(spec.base, p, nrm) >= std::cos(kPiMesh / 64) - 1e-12); break;
      case kRingTopFace:
        REQUIRE(nrm.z == Approx(1.0).epsilon(1e-15));
        REQUIRE(p.z == Approx(spec.base.z + spec.height).epsilon(1e-15));
        break;
      case kRingBottomFace:
        REQUIRE(nrm.z == Approx(-1.0).epsilon(1e-15));
        REQUIRE(p.z == Approx(spec.base.z).epsilon(1e-15));
        break;
      default: FAIL("unknown piece tag " << mesh.pieces[f]);
    }
    ++count[mesh.pieces[f]];
  }
  for (std::size_t k = 0; k < 4; ++k) REQUIRE(count[k] == 2u * 64u * 2u);
}

TEST_CASE("check_mesh reports broken meshes", "[mesh]") {
  ShearRingSpec spec;
  spec.facets_around = 24;
  const TriangleMesh ring = make_shear_ring_mesh(spec);

  SECTION("one facet wound the wrong way") {
    TriangleMesh m = ring;
    std::swap(m.triangles[5][1], m.triangles[5][2]);
    const MeshCheck c = check_mesh(m);
    REQUIRE(c.indices_valid);
    REQUIRE_FALSE(c.consistently_oriented);
    REQUIRE_FALSE(c.polygon_mesh);
    REQUIRE_FALSE(c.normals_match_winding);  // the stored normal no longer matches
  }
  SECTION("every facet flipped: closed but inward") {
    TriangleMesh m = ring;
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
    for (auto& nrm : m.normals) nrm = -nrm;
    const MeshCheck c = check_mesh(m);
    REQUIRE(c.consistently_oriented);
    REQUIRE(c.closed);
    REQUIRE(c.normals_match_winding);
    REQUIRE_FALSE(c.outward_oriented);
    REQUIRE(c.volume < 0.0);
  }
  SECTION("a missing facet opens the ring") {
    TriangleMesh m = ring;
    m.triangles.pop_back();
    m.normals.pop_back();
    m.pieces.pop_back();
    const MeshCheck c = check_mesh(m);
    REQUIRE(c.polygon_mesh);
    REQUIRE_FALSE(c.closed);
    REQUIRE(c.border_edges == 3);
    REQUIRE(c.volume == 0.0);
  }
  SECTION("an unwelded seam: duplicate vertices, open") {
    TriangleMesh m = make_cylinder_mesh({}, 0.01, 0.01, GrainSide::inside, 8, 1);
    const std::uint32_t copy = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.push_back(m.vertices[m.triangles[0][0]]);
    m.triangles[0][0] = copy;
    const MeshCheck c = check_mesh(m);
    REQUIRE(c.duplicate_vertices == 1);
  }
  SECTION("degenerate facet, bad index, side predicate") {
    TriangleMesh m = ring;  // plus a separate zero-area facet (exactly collinear vertices)
    m.vertices.push_back({0, 0, 0});
    m.vertices.push_back({1, 0, 0});
    m.vertices.push_back({2, 0, 0});
    const std::uint32_t v0 = static_cast<std::uint32_t>(m.vertices.size() - 3);
    m.triangles.push_back({v0, v0 + 1, v0 + 2});
    m.normals.push_back({0, 0, 1});
    m.pieces.push_back(0);
    const MeshCheck c = check_mesh(m);
    REQUIRE(c.degenerate_facets == 1);
    REQUIRE(c.self_intersecting);
    REQUIRE_FALSE(c.normals_match_winding);

    TriangleMesh bad = ring;
    bad.triangles[0][1] = 1000000;
    REQUIRE_FALSE(check_mesh(bad).indices_valid);

    const MeshCheck up = check_mesh(ring, [](const Vec3&, const Vec3& nrm) { return nrm.z > 0.5; });
    REQUIRE(up.sample_side_checked);
    REQUIRE(up.facets_not_facing_sample == ring.triangles.size() * 3 / 4);  // all but the top annulus
    REQUIRE_FALSE(up.normals_into_sample);
    REQUIRE_FALSE(check_mesh(ring).sample_side_checked);
  }
}

TEST_CASE("builders reject bad dimensions and resolutions", "[mesh]") {
  const Vec3 o{};
  REQUIRE_THROWS_AS(make_cylinder_mesh(o, 0.0, 1.0, GrainSide::inside, 8, 1), InputError);
  REQUIRE_THROWS_AS(make_cylinder_mesh(o, 1.0, -1.0, GrainSide::inside, 8, 1), InputError);
  REQUIRE_THROWS_AS(make_cylinder_mesh(o, 1.0, 1.0, GrainSide::inside, 2, 1), InputError);
  REQUIRE_THROWS_AS(make_cylinder_mesh(o, 1.0, 1.0, GrainSide::inside, 8, 0), InputError);
  REQUIRE_THROWS_AS(make_cylinder_mesh({std::nan(""), 0, 0}, 1.0, 1.0, GrainSide::inside, 8, 1), InputError);
  REQUIRE_THROWS_AS(make_cone_mesh(o, 1.0, 0.5, 2.0, 0.5, GrainSide::inside, 8, 1), InputError);
  REQUIRE_THROWS_AS(make_cone_mesh(o, 0.0, 0.0, 0.0, 1.0, GrainSide::inside, 8, 1), InputError);
  REQUIRE_THROWS_AS(make_cone_mesh(o, -1.0, 0.0, 1.0, 1.0, GrainSide::inside, 8, 1), InputError);
  REQUIRE_THROWS_AS(make_annulus_mesh(o, 2.0, 1.0, 0.0, Facing::up, 8, 1), InputError);
  REQUIRE_THROWS_AS(make_annulus_mesh(o, 0.0, 1.0, 0.0, Facing::up, 8, 1), InputError);
  REQUIRE_THROWS_AS(make_disk_mesh(o, 1.0, 0.0, Facing::up, 8, 0), InputError);
  ShearRingSpec spec;
  spec.width = 0.0;
  REQUIRE_THROWS_AS(make_shear_ring_mesh(spec), InputError);
  spec = ShearRingSpec{};
  spec.facets_around = 1u << 21;
  REQUIRE_THROWS_AS(make_shear_ring_mesh(spec), InputError);
  try {
    make_cylinder_mesh(o, -0.5, 1.0, GrainSide::inside, 8, 1);
    FAIL("no throw");
  } catch (const InputError& e) {
    const std::string what = e.what();
    REQUIRE(what.find("radius") != std::string::npos);
    REQUIRE(what.find("-0.5") != std::string::npos);
    REQUIRE(what.find("> 0") != std::string::npos);
  }
}

TEST_CASE("STL files are written and read back (VTP: test_vtk.cpp)", "[mesh]") {
  TempDir dir("mesh");
  ShearRingSpec spec;
  spec.facets_around = 32;
  spec.facets_high = 2;
  const TriangleMesh mesh = make_shear_ring_mesh(spec);
  const std::size_t nf = mesh.triangles.size(), nv = mesh.vertices.size();

  SECTION("STL") {
    const std::string path = dir.file("ring.stl");
    write_stl(path, mesh, "ring_1");
    std::ifstream in(path);
    std::string word, first;
    in >> first >> word;
    REQUIRE(first == "solid");
    REQUIRE(word == "ring_1");
    std::size_t facets = 0, vertices = 0, endfacets = 0, loops = 0;
    bool endsolid = false;
    std::set<std::tuple<double, double, double>> seen;
    while (in >> word) {
      if (word == "facet") {
        std::string tag;
        double nx, ny, nz;
        in >> tag >> nx >> ny >> nz;
        REQUIRE(tag == "normal");
        REQUIRE(nx == mesh.normals[facets].x);
        REQUIRE(ny == mesh.normals[facets].y);
        REQUIRE(nz == mesh.normals[facets].z);
        ++facets;
      } else if (word == "vertex") {
        double x, y, z;
        in >> x >> y >> z;
        const Vec3& expect = mesh.vertices[mesh.triangles[vertices / 3][vertices % 3]];
        REQUIRE(x == expect.x);
        REQUIRE(y == expect.y);
        REQUIRE(z == expect.z);
        seen.emplace(x, y, z);
        ++vertices;
      } else if (word == "endloop") {
        ++loops;
      } else if (word == "endfacet") {
        ++endfacets;
      } else if (word == "endsolid") {
        endsolid = true;
      }
    }
    REQUIRE(endsolid);
    REQUIRE(facets == nf);
    REQUIRE(endfacets == nf);
    REQUIRE(loops == nf);
    REQUIRE(vertices == 3 * nf);
    REQUIRE(seen.size() == nv);  // every vertex is used, none twice at different positions
  }
  SECTION("errors") {
    TriangleMesh bad = mesh;
    bad.triangles[0][0] = static_cast<std::uint32_t>(nv);
    REQUIRE_THROWS_AS(write_stl(dir.file("bad.stl"), bad), std::invalid_argument);
    REQUIRE_THROWS_AS(write_stl(dir.file("x.stl"), mesh, "two words"), std::invalid_argument);
    REQUIRE_THROWS_AS(write_stl(dir.file("no/such/dir/ring.stl"), mesh), std::runtime_error);
  }
}
