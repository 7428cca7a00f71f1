#include "runtime/output/vtk.hpp"

#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "runtime/geometry/wall_mesh.hpp"
#include "runtime/mesh_walls.hpp"
#include "runtime/particle_store.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

void write_vtp(const std::string& path, const TriangleMesh& mesh) { write_file_atomically(path, vtp_text(mesh)); }

void write_stl(const std::string& path, const TriangleMesh& mesh, const std::string& solid_name) {
  write_file_atomically(path, stl_text(mesh, solid_name));
}

}  // namespace grainlab

namespace grainlab::vtk {

namespace {

std::ostringstream xml_stream() {
  std::ostringstream s;
  s.precision(17);  // doubles round-trip
  return s;
}

void header(std::ostringstream& s) {
  s << "<?xml version=\"1.0\"?>\n"
    << "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
    << "  <PolyData>\n";
}

void footer(std::ostringstream& s) { s << "    </Piece>\n  </PolyData>\n</VTKFile>\n"; }

void open_array(std::ostringstream& s, const char* type, const char* name, int components) {
  s << "        <DataArray type=\"" << type << "\" Name=\"" << name << "\"";
  if (components > 1) s << " NumberOfComponents=\"" << components << "\"";
  s << " format=\"ascii\">\n";
}
void close_array(std::ostringstream& s) { s << "        </DataArray>\n"; }

template <class T>
void scalar_array(std::ostringstream& s, const char* type, const char* name, const std::vector<T>& v) {
  open_array(s, type, name, 1);
  for (const T& x : v) s << "          " << x << '\n';
  close_array(s);
}

void vector_array(std::ostringstream& s, const char* name, const std::vector<Vec3>& v) {
  open_array(s, "Float64", name, 3);
  for (const Vec3& x : v) s << "          " << x.x << ' ' << x.y << ' ' << x.z << '\n';
  close_array(s);
}

/// Cells of `n` vertices each over consecutive points: connectivity 0 … n·count − 1 and offsets.
void cells(std::ostringstream& s, const char* section, std::size_t count, std::size_t n) {
  s << "      <" << section << ">\n";
  open_array(s, "Int64", "connectivity", 1);
  for (std::size_t i = 0; i < count * n; ++i) s << "          " << i << '\n';
  close_array(s);
  open_array(s, "Int64", "offsets", 1);
  for (std::size_t i = 1; i <= count; ++i) s << "          " << i * n << '\n';
  close_array(s);
  s << "      </" << section << ">\n";
}

std::string xml_attribute(const std::string& v) {
  std::string o;
  for (char c : v) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

}  // namespace

void write_particles_vtp(const std::string& path, const ParticleStore& p) {
  const std::size_t n = p.size();
  std::ostringstream s = xml_stream();
  header(s);
  s << "    <Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << n
    << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  s << "      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n";
  scalar_array(s, "Float64", "radius", p.radius);
  scalar_array(s, "UInt32", "id", p.id);
  open_array(s, "Float64", "velocity", 3);
  for (std::size_t i = 0; i < n; ++i) s << "          " << p.vx[i] << ' ' << p.vy[i] << ' ' << p.vz[i] << '\n';
  close_array(s);
  s << "      </PointData>\n      <Points>\n";
  open_array(s, "Float64", "position", 3);
  for (std::size_t i = 0; i < n; ++i) s << "          " << p.x[i] << ' ' << p.y[i] << ' ' << p.z[i] << '\n';
  close_array(s);
  s << "      </Points>\n";
  cells(s, "Verts", n, 1);
  footer(s);
  write_file_atomically(path, s.str());
}

void write_contacts_vtp(const std::string& path, const ContactSegments& c) {
  const std::size_t m = c.from.size();
  if (c.to.size() != m || c.normal_force.size() != m || c.force.size() != m || (!c.ids.empty() && c.ids.size() != m))
    throw std::invalid_argument("write_contacts_vtp: " + path + ": columns of different lengths (from " +
                                std::to_string(m) + ", to " + std::to_string(c.to.size()) + ", normal_force " +
                                std::to_string(c.normal_force.size()) + ", force " + std::to_string(c.force.size()) +
                                ", ids " + std::to_string(c.ids.size()) + ")");
  std::ostringstream s = xml_stream();
  header(s);
  s << "    <Piece NumberOfPoints=\"" << 2 * m << "\" NumberOfVerts=\"0\" NumberOfLines=\"" << m
    << "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  s << "      <CellData Scalars=\"normal_force\" Vectors=\"force\">\n";
  scalar_array(s, "Float64", "normal_force", c.normal_force);
  vector_array(s, "force", c.force);
  if (!c.ids.empty()) {
    open_array(s, "UInt32", "ids", 2);
    for (const auto& p : c.ids) s << "          " << p[0] << ' ' << p[1] << '\n';
    close_array(s);
  }
  s << "      </CellData>\n      <Points>\n";
  open_array(s, "Float64", "position", 3);
  for (std::size_t i = 0; i < m; ++i)
    s << "          " << c.from[i].x << ' ' << c.from[i].y << ' ' << c.from[i].z << ' ' << c.to[i].x << ' ' << c.to[i].y
      << ' ' << c.to[i].z << '\n';
  close_array(s);
  s << "      </Points>\n";
  cells(s, "Lines", m, 2);
  footer(s);
  write_file_atomically(path, s.str());
}

void write_walls_vtp(const std::string& path, const MeshWalls& walls) {
  TriangleMesh mesh;
  mesh.vertices = walls.vertices;
  for (std::size_t f = 0; f < walls.facets.size(); ++f) {
    const FacetRef& r = walls.facets[f];
    mesh.triangles.push_back({r.vertex[0], r.vertex[1], r.vertex[2]});
    mesh.pieces.push_back(walls.facet_wall[f]);
  }
  write_vtp(path, mesh);
}

void write_pvd(const std::string& path, const std::vector<PvdEntry>& entries) {
  std::ostringstream s = xml_stream();
  s << "<?xml version=\"1.0\"?>\n"
    << "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
    << "  <Collection>\n";
  for (const PvdEntry& e : entries)
    s << "    <DataSet timestep=\"" << e.time << "\" group=\"\" part=\"" << e.part << "\" file=\""
      << xml_attribute(e.file) << "\"/>\n";
  s << "  </Collection>\n</VTKFile>\n";
  write_file_atomically(path, s.str());
}

}  // namespace grainlab::vtk
