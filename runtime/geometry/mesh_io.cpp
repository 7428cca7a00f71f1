/// @file mesh_io.cpp
/// @brief Wall meshes as ASCII STL text, and facet normals. No CGAL here; the files are written by
/// runtime/output/vtk.cpp (write_file_atomically), which also writes the meshes' ParaView VTP files.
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

}  // namespace

Vec3 facet_normal(const TriangleMesh& mesh, std::size_t f) {
  if (mesh.normals.size() == mesh.triangles.size()) return mesh.normals[f];
  const auto& t = mesh.triangles[f];
  const Vec3 w = cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]);
  const double n = norm(w);
  return n > 0.0 ? (1.0 / n) * w : Vec3{};
}

std::string stl_text(const TriangleMesh& mesh, const std::string& solid_name) {
  require_indices("write_stl", mesh);
  if (solid_name.find_first_of(" \t\r\n") != std::string::npos)
    throw std::invalid_argument("write_stl: solid name '" + solid_name + "' must not contain whitespace");
  std::ostringstream out;
  out.precision(17);  // doubles round-trip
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
