/// @file mesh_io.cpp
/// @brief Wall meshes to ASCII STL (ParaView files: runtime/output/vtk.hpp). No CGAL here.
#include <fstream>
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

std::ofstream open_for_writing(const std::string& path) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot write");
  out.precision(17);  // doubles round-trip
  return out;
}

void finish(std::ofstream& out, const std::string& path) {
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace

Vec3 facet_normal(const TriangleMesh& mesh, std::size_t f) {
  if (mesh.normals.size() == mesh.triangles.size()) return mesh.normals[f];
  const auto& t = mesh.triangles[f];
  const Vec3 w = cross(mesh.vertices[t[1]] - mesh.vertices[t[0]], mesh.vertices[t[2]] - mesh.vertices[t[0]]);
  const double n = norm(w);
  return n > 0.0 ? (1.0 / n) * w : Vec3{};
}

void write_stl(const std::string& path, const TriangleMesh& mesh, const std::string& solid_name) {
  require_indices("write_stl", mesh);
  if (solid_name.find_first_of(" \t\r\n") != std::string::npos)
    throw std::invalid_argument("write_stl: solid name '" + solid_name + "' must not contain whitespace");
  std::ofstream out = open_for_writing(path);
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
  finish(out, path);
}

}  // namespace grainlab
