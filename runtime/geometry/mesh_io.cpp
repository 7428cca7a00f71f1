/// @file mesh_io.cpp
/// @brief Wall meshes as ParaView (VTK XML PolyData, ASCII) and ASCII STL text. No CGAL here; the files are
/// written by runtime/output/vtk.cpp (write_file_atomically).
#include <sstream>
#include <stdexcept>
#include <string>

#include "runtime/geometry/wall_mesh.hpp"

namespace grainlab {
namespace {

void require_indices(const char* who, const TriangleMesh& mesh) {
  for (const auto& t : mesh.triangles)
    for (std::uint32_t v : t)
      if (v >= mesh.vertices.size())
        throw std::invalid_argument(std::string(who) + ": triangle index " + std::to_string(v) + " out of range (" +
                                    std::to_string(mesh.vertices.size()) + " vertices)");
}

/// The stored normal, or the unit winding normal (b − a) × (c − a) when none are stored.
Vec3 facet_normal(const TriangleMesh& mesh, std::size_t f) {
  if (mesh.normals.size() == mesh.triangles.size()) return mesh.normals[f];
  const auto& t = mesh.triangles[f];
  const Vec3 w = cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]);
  const double n = norm(w);
  return n > 0.0 ? (1.0 / n) * w : Vec3{};
}

std::ostringstream text_stream() {
  std::ostringstream out;
  out.precision(17);  // doubles round-trip
  return out;
}

}  // namespace

std::string vtp_text(const TriangleMesh& mesh) {
  require_indices("write_vtp", mesh);
  std::ostringstream out = text_stream();
  const std::size_t nf = mesh.triangles.size();
  out << "<?xml version=\"1.0\"?>\n"
      << "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      << "  <PolyData>\n"
      << "    <Piece NumberOfPoints=\"" << mesh.vertices.size()
      << "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" << nf << "\">\n"
      << "      <Points>\n"
      << "        <DataArray type=\"Float64\" Name=\"position\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (const Vec3& v : mesh.vertices) out << "          " << v.x << ' ' << v.y << ' ' << v.z << '\n';
  out << "        </DataArray>\n"
      << "      </Points>\n"
      << "      <CellData Normals=\"normal\">\n"
      << "        <DataArray type=\"Float64\" Name=\"normal\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (std::size_t f = 0; f < nf; ++f) {
    const Vec3 n = facet_normal(mesh, f);
    out << "          " << n.x << ' ' << n.y << ' ' << n.z << '\n';
  }
  out << "        </DataArray>\n"
      << "        <DataArray type=\"UInt32\" Name=\"piece\" format=\"ascii\">\n";
  for (std::size_t f = 0; f < nf; ++f) out << "          " << (mesh.pieces.size() == nf ? mesh.pieces[f] : 0u) << '\n';
  out << "        </DataArray>\n"
      << "      </CellData>\n"
      << "      <Polys>\n"
      << "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
  for (const auto& t : mesh.triangles) out << "          " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  out << "        </DataArray>\n"
      << "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
  for (std::size_t f = 0; f < nf; ++f) out << "          " << 3 * (f + 1) << '\n';
  out << "        </DataArray>\n"
      << "      </Polys>\n"
      << "    </Piece>\n"
      << "  </PolyData>\n"
      << "</VTKFile>\n";
  return out.str();
}

std::string stl_text(const TriangleMesh& mesh, const std::string& solid_name) {
  require_indices("write_stl", mesh);
  if (solid_name.find_first_of(" \t\r\n") != std::string::npos)
    throw std::invalid_argument("write_stl: solid name '" + solid_name + "' must not contain whitespace");
  std::ostringstream out = text_stream();
  out << "solid " << solid_name << '\n';
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Vec3 n = facet_normal(mesh, f);
    out << "  facet normal " << n.x << ' ' << n.y << ' ' << n.z << "\n    outer loop\n";
    for (std::uint32_t v : mesh.triangles[f]) {
      const Vec3& p = mesh.vertices[v];
      out << "      vertex " << p.x << ' ' << p.y << ' ' << p.z << '\n';
    }
    out << "    endloop\n  endfacet\n";
  }
  out << "endsolid " << solid_name << '\n';
  return out.str();
}

}  // namespace grainlab
