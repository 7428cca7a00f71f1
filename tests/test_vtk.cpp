// VTK XML writers: files parse back (tests/vtk_reader.hpp, written from the file format) with the right counts,
// balanced tags and the data arrays ParaView needs, doubles bit for bit, zlib-compressed.
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "runtime/mesh_walls.hpp"
#include "runtime/output/vtk.hpp"
#include "runtime/particle_store.hpp"
#include "runtime/geometry/wall_mesh.hpp"
#include "tests/test_files.hpp"
#include "tests/vtk_reader.hpp"

using namespace grainlab;
using grainlab::testing::contains;
using grainlab::testing::read_text;
using grainlab::testing::TempDir;

namespace {

/// Every element closed in order (`<a>…</a>`, `<b/>`); the XML declaration is skipped.
bool balanced(const std::string& xml) {
  std::vector<std::string> open;
  for (std::size_t at = xml.find('<'); at != std::string::npos; at = xml.find('<', at + 1)) {
    const std::size_t end = xml.find('>', at);
    if (end == std::string::npos) return false;
    const std::string tag = xml.substr(at + 1, end - at - 1);
    if (tag.empty() || tag[0] == '?') continue;
    const std::string name = tag.substr(tag[0] == '/' ? 1 : 0, tag.find_first_of(" />", 1) - (tag[0] == '/' ? 1 : 0));
    if (tag[0] == '/') {
      if (open.empty() || open.back() != name) return false;
      open.pop_back();
    } else if (tag.back() != '/') {
      open.push_back(name);
    }
  }
  return open.empty();
}

/// The XML part (before the appended binary block, which may hold any byte) plus the closing tags after it.
std::string xml_part(const std::string& file) {
  const std::size_t at = file.find("<AppendedData");
  if (at == std::string::npos) return file;
  const std::size_t end = file.rfind("</AppendedData>");
  REQUIRE(end != std::string::npos);
  return file.substr(0, at) + file.substr(end + std::string("</AppendedData>").size());
}

std::vector<double> values(const testing::VtpFile& f, const std::string& name) {
  const auto it = f.arrays.find(name);
  REQUIRE(it != f.arrays.end());
  return it->second.values;
}

}  // namespace

TEST_CASE("vtk: particles as points with radius, id and velocity", "[vtk]") {
  ParticleStore p;
  p.add({0.1, 0.2, 0.3}, 1e-3, 2650.0);
  p.add({-1.0, 0.0, 1.0 / 3.0}, 2e-3, 2650.0);
  p.add({5.0, 6.0, 7.0}, 3e-3, 2650.0);
  p.vx[1] = 0.5;
  p.vz[2] = -2.0;
  TempDir dir("vtk");
  vtk::write_particles_vtp(dir.file("p.vtp"), p);
  const std::string text = read_text(dir.file("p.vtp"));
  CHECK(balanced(xml_part(text)));
  const testing::VtpFile f = testing::read_vtp(text);
  CHECK(f.compressed);
  CHECK(f.piece.at("NumberOfPoints") == 3);
  CHECK(f.piece.at("NumberOfVerts") == 3);
  const std::vector<double> pos = values(f, "position");
  REQUIRE(pos.size() == 9);
  CHECK(pos[5] == 1.0 / 3.0);  // binary: doubles exact
  CHECK(pos[3] == -1.0);
  CHECK(values(f, "radius") == std::vector<double>{1e-3, 2e-3, 3e-3});
  CHECK(values(f, "id") == std::vector<double>{0, 1, 2});
  CHECK(f.arrays.at("id").type == "UInt32");
  const std::vector<double> vel = values(f, "velocity");
  REQUIRE(vel.size() == 9);
  CHECK(f.arrays.at("velocity").components == 3);
  CHECK(vel[3] == 0.5);
  CHECK(vel[8] == -2.0);
  CHECK(values(f, "connectivity") == std::vector<double>{0, 1, 2});
  CHECK(values(f, "offsets") == std::vector<double>{1, 2, 3});
}

TEST_CASE("vtk: contacts as line cells with force data", "[vtk]") {
  vtk::ContactSegments c;
  c.from = {{0, 0, 0}, {1, 1, 1}};
  c.to = {{1, 0, 0}, {1, 2, 1}};
  c.normal_force = {10.0, 2.5};
  c.force = {{10.0, 0.1, 0}, {0, 2.5, -0.3}};
  c.ids = {{{0, 1}}, {{1, 2}}};
  TempDir dir("vtk");
  vtk::write_contacts_vtp(dir.file("c.vtp"), c);
  const std::string text = read_text(dir.file("c.vtp"));
  CHECK(balanced(xml_part(text)));
  const testing::VtpFile f = testing::read_vtp(text);
  CHECK(f.piece.at("NumberOfPoints") == 4);
  CHECK(f.piece.at("NumberOfLines") == 2);
  CHECK(values(f, "position") == std::vector<double>{0, 0, 0, 1, 0, 0, 1, 1, 1, 1, 2, 1});
  CHECK(values(f, "normal_force") == std::vector<double>{10.0, 2.5});
  CHECK(values(f, "force") == std::vector<double>{10.0, 0.1, 0, 0, 2.5, -0.3});
  CHECK(values(f, "ids") == std::vector<double>{0, 1, 1, 2});
  CHECK(values(f, "connectivity") == std::vector<double>{0, 1, 2, 3});
  CHECK(values(f, "offsets") == std::vector<double>{2, 4});
  // No contacts is a valid, empty file.
  vtk::write_contacts_vtp(dir.file("none.vtp"), {});
  const testing::VtpFile none = testing::read_vtp(read_text(dir.file("none.vtp")));
  CHECK(none.piece.at("NumberOfLines") == 0);
  CHECK(values(none, "normal_force").empty());
  c.force.pop_back();
  CHECK_THROWS_WITH(vtk::write_contacts_vtp(dir.file("bad.vtp"), c), Catch::Contains("different lengths"));
}

TEST_CASE("vtk: mesh walls at their current position, and a pvd collection", "[vtk]") {
  MeshWalls walls;
  walls.add({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}, {{{0, 1, 2}}, {{1, 3, 2}}}, 0, {0, 0, 1});
  walls.add({{0, 0, 2}, {1, 0, 2}, {0, 1, 2}}, {{{0, 2, 1}}}, 0, {0, 0, 1});
  TempDir dir("vtk");
  vtk::write_walls_vtp(dir.file("w.vtp"), walls);
  const std::string text = read_text(dir.file("w.vtp"));
  CHECK(balanced(xml_part(text)));
  const testing::VtpFile f = testing::read_vtp(text);
  CHECK(f.piece.at("NumberOfPoints") == 7);
  CHECK(f.piece.at("NumberOfPolys") == 3);
  CHECK(values(f, "piece") == std::vector<double>{0, 0, 1});
  CHECK(values(f, "connectivity") == std::vector<double>{0, 1, 2, 1, 3, 2, 4, 6, 5});
  CHECK(values(f, "offsets") == std::vector<double>{3, 6, 9});

  vtk::write_pvd(dir.file("run.pvd"), {{0.0, "p_0.vtp", 0}, {0.0, "c_0.vtp", 1}, {1.5e-3, "p_1 & more.vtp", 0}});
  const std::string pvd = read_text(dir.file("run.pvd"));
  CHECK(balanced(pvd));
  CHECK(contains(pvd, "type=\"Collection\""));
  std::size_t sets = 0;
  for (std::size_t at = pvd.find("<DataSet"); at != std::string::npos; at = pvd.find("<DataSet", at + 1)) ++sets;
  CHECK(sets == 3);
  CHECK(contains(pvd, "timestep=\"0.0015\""));
  CHECK(contains(pvd, "part=\"1\" file=\"c_0.vtp\""));
  CHECK(contains(pvd, "file=\"p_1 &amp; more.vtp\""));
}

TEST_CASE("vtk: a large particle file is compressed, several zlib blocks, and reads back exactly", "[vtk]") {
  ParticleStore p;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 20000; ++i) {  // 20,000 × 3 doubles = 480 kB of positions: eight 64 kB blocks
    const Vec3 x{u(rng), u(rng), u(rng)};
    p.add(x, 1e-4 * (1.0 + u(rng)), 2650.0);
  }
  TempDir dir("vtk");
  vtk::write_particles_vtp(dir.file("big.vtp"), p);
  const std::string text = read_text(dir.file("big.vtp"));
  const testing::VtpFile f = testing::read_vtp(text);
  const std::vector<double> pos = values(f, "position");
  REQUIRE(pos.size() == 3 * p.size());
  bool exact = true;
  for (std::size_t i = 0; i < p.size(); ++i)
    exact = exact && pos[3 * i] == p.x[i] && pos[3 * i + 1] == p.y[i] && pos[3 * i + 2] == p.z[i];
  CHECK(exact);
  CHECK(values(f, "radius") == p.radius);
  // ASCII at 17 digits would take ≈ 4 × 18 + 9 bytes a particle for position and radius alone.
  CHECK(text.size() < 40 * p.size());
}

TEST_CASE("vtk: a triangle mesh with its normals and pieces; bad indices throw", "[vtk][mesh]") {
  ShearRingSpec spec;
  spec.facets_around = 32;
  spec.facets_high = 2;
  const TriangleMesh mesh = make_shear_ring_mesh(spec);
  TempDir dir("vtk");
  vtk::write_mesh_vtp(dir.file("ring.vtp"), mesh);
  const testing::VtpFile f = testing::read_vtp(read_text(dir.file("ring.vtp")));
  const std::size_t nf = mesh.triangles.size(), nv = mesh.vertices.size();
  CHECK(f.piece.at("NumberOfPolys") == nf);
  CHECK(f.piece.at("NumberOfPoints") == nv);
  const std::vector<double> pts = values(f, "position"), con = values(f, "connectivity"), nrm = values(f, "normal"),
                            pcs = values(f, "piece");
  REQUIRE(pts.size() == 3 * nv);
  REQUIRE(con.size() == 3 * nf);
  REQUIRE(nrm.size() == 3 * nf);
  REQUIRE(pcs.size() == nf);
  CHECK(values(f, "offsets").back() == 3.0 * nf);
  bool same = true;
  for (std::size_t v = 0; v < nv; ++v)
    same = same && pts[3 * v] == mesh.vertices[v].x && pts[3 * v + 1] == mesh.vertices[v].y && pts[3 * v + 2] == mesh.vertices[v].z;
  for (std::size_t k = 0; k < nf; ++k) {
    for (int j = 0; j < 3; ++j) same = same && con[3 * k + j] == mesh.triangles[k][j];
    same = same && nrm[3 * k + 2] == mesh.normals[k].z && pcs[k] == mesh.pieces[k];
  }
  CHECK(same);
  TriangleMesh bad = mesh;
  bad.triangles[0][0] = static_cast<std::uint32_t>(nv);
  CHECK_THROWS_WITH(vtk::write_mesh_vtp(dir.file("bad.vtp"), bad), Catch::Contains("out of range"));
}
