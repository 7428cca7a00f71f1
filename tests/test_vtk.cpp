// VTK XML writers: files parse back with the right counts, balanced tags and the data arrays ParaView needs.
#include <sstream>
#include <string>
#include <vector>

#include "runtime/mesh_walls.hpp"
#include "runtime/output/vtk.hpp"
#include "runtime/particle_store.hpp"
#include "tests/test_files.hpp"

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

std::string attribute(const std::string& xml, const std::string& name) {
  const std::string key = name + "=\"";
  const std::size_t at = xml.find(key);
  if (at == std::string::npos) return "";
  return xml.substr(at + key.size(), xml.find('"', at + key.size()) - at - key.size());
}

/// Whitespace-separated values of the DataArray called `name`.
std::vector<double> array_values(const std::string& xml, const std::string& name) {
  const std::size_t at = xml.find("Name=\"" + name + "\"");
  REQUIRE(at != std::string::npos);
  const std::size_t begin = xml.find('>', at) + 1, end = xml.find("</DataArray>", begin);
  std::istringstream in(xml.substr(begin, end - begin));
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  return v;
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
  const std::string xml = read_text(dir.file("p.vtp"));
  CHECK(balanced(xml));
  CHECK(contains(xml, "type=\"PolyData\""));
  CHECK(attribute(xml, "NumberOfPoints") == "3");
  CHECK(attribute(xml, "NumberOfVerts") == "3");
  const std::vector<double> pos = array_values(xml, "position");
  REQUIRE(pos.size() == 9);
  CHECK(pos[5] == 1.0 / 3.0);  // 17 digits: doubles round-trip
  CHECK(array_values(xml, "radius") == std::vector<double>{1e-3, 2e-3, 3e-3});
  CHECK(array_values(xml, "id") == std::vector<double>{0, 1, 2});
  const std::vector<double> vel = array_values(xml, "velocity");
  REQUIRE(vel.size() == 9);
  CHECK(vel[3] == 0.5);
  CHECK(vel[8] == -2.0);
  CHECK(array_values(xml, "offsets") == std::vector<double>{1, 2, 3});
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
  const std::string xml = read_text(dir.file("c.vtp"));
  CHECK(balanced(xml));
  CHECK(attribute(xml, "NumberOfPoints") == "4");
  CHECK(attribute(xml, "NumberOfLines") == "2");
  CHECK(array_values(xml, "position").size() == 12);
  CHECK(array_values(xml, "normal_force") == std::vector<double>{10.0, 2.5});
  CHECK(array_values(xml, "force").size() == 6);
  CHECK(array_values(xml, "ids") == std::vector<double>{0, 1, 1, 2});
  CHECK(array_values(xml, "connectivity") == std::vector<double>{0, 1, 2, 3});
  CHECK(array_values(xml, "offsets") == std::vector<double>{2, 4});
  // No contacts is a valid, empty file.
  vtk::write_contacts_vtp(dir.file("none.vtp"), {});
  const std::string none = read_text(dir.file("none.vtp"));
  CHECK(balanced(none));
  CHECK(attribute(none, "NumberOfLines") == "0");
  c.force.pop_back();
  CHECK_THROWS_WITH(vtk::write_contacts_vtp(dir.file("bad.vtp"), c), Catch::Contains("different lengths"));
}

TEST_CASE("vtk: mesh walls at their current position, and a pvd collection", "[vtk]") {
  MeshWalls walls;
  walls.add({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}, {{{0, 1, 2}}, {{1, 3, 2}}}, 0, {0, 0, 1});
  walls.add({{0, 0, 2}, {1, 0, 2}, {0, 1, 2}}, {{{0, 2, 1}}}, 0, {0, 0, 1});
  TempDir dir("vtk");
  vtk::write_walls_vtp(dir.file("w.vtp"), walls);
  const std::string xml = read_text(dir.file("w.vtp"));
  CHECK(balanced(xml));
  CHECK(attribute(xml, "NumberOfPoints") == "7");
  CHECK(attribute(xml, "NumberOfPolys") == "3");
  CHECK(array_values(xml, "piece") == std::vector<double>{0, 0, 1});
  CHECK(array_values(xml, "connectivity") == std::vector<double>{0, 1, 2, 1, 3, 2, 4, 6, 5});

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
