#include "runtime/output/vtk.hpp"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "runtime/analysis/snapshot.hpp"
#include "runtime/geometry/wall_mesh.hpp"
#include "runtime/output/flat_arrays.hpp"
#include "runtime/mesh_walls.hpp"
#include "runtime/particle_store.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

void write_stl(const std::string& path, const TriangleMesh& mesh, const std::string& solid_name) {
  write_file_atomically(path, stl_text(mesh, solid_name));
}

}  // namespace grainlab

namespace grainlab::vtk {

namespace {

static_assert(sizeof(double) == 8 && sizeof(std::uint64_t) == 8, "VTK Float64 / UInt64 arrays");

bool little_endian() {
  const std::uint16_t probe = 1;
  unsigned char first;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

/// One PolyData piece as VTK XML with its arrays appended raw and zlib-compressed (the layout ParaView's own
/// writer uses: per array a UInt64 header [blocks, block size, last partial block size, compressed sizes…]
/// followed by the compressed blocks). About five times smaller than ASCII and read without parsing text.
class PolyDataFile {
 public:
  PolyDataFile(std::size_t points, std::size_t verts, std::size_t lines, std::size_t polys) {
    if (!little_endian()) throw std::runtime_error("vtk: the VTP writer assumes a little-endian machine");
    xml_ << "<?xml version=\"1.0\"?>\n"
         << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\""
         << " compressor=\"vtkZLibDataCompressor\">\n"
         << "  <PolyData>\n"
         << "    <Piece NumberOfPoints=\"" << points << "\" NumberOfVerts=\"" << verts << "\" NumberOfLines=\"" << lines
         << "\" NumberOfStrips=\"0\" NumberOfPolys=\"" << polys << "\">\n";
  }
  void open(const std::string& section) { xml_ << "      <" << section << ">\n"; }
  void close(const std::string& section) { xml_ << "      </" << section.substr(0, section.find(' ')) << ">\n"; }

  template <class T>
  void array(const char* type, const char* name, int components, const std::vector<T>& values) {
    xml_ << "        <DataArray type=\"" << type << "\" Name=\"" << name << "\"";
    if (components > 1) xml_ << " NumberOfComponents=\"" << components << "\"";
    xml_ << " format=\"appended\" offset=\"" << blob_.size() << "\"/>\n";
    append_compressed(reinterpret_cast<const unsigned char*>(values.data()), values.size() * sizeof(T));
  }

  /// Cells of `n` vertices each over consecutive points: connectivity 0 … n·count − 1 and offsets n, 2n, ….
  void consecutive_cells(const char* section, std::size_t count, std::size_t n) {
    std::vector<std::int64_t> connectivity(count * n), offsets(count);
    for (std::size_t i = 0; i < connectivity.size(); ++i) connectivity[i] = static_cast<std::int64_t>(i);
    for (std::size_t i = 0; i < count; ++i) offsets[i] = static_cast<std::int64_t>((i + 1) * n);
    cells(section, connectivity, offsets);
  }
  void cells(const char* section, const std::vector<std::int64_t>& connectivity, const std::vector<std::int64_t>& offsets) {
    open(section);
    array("Int64", "connectivity", 1, connectivity);
    array("Int64", "offsets", 1, offsets);
    close(section);
  }

  void write(const std::string& path) {
    xml_ << "    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";
    std::string out = xml_.str();
    out += blob_;
    out += "\n  </AppendedData>\n</VTKFile>\n";
    write_file_atomically(path, out);
  }

 private:
  static constexpr std::size_t block_size = 1 << 16;  // bytes of one uncompressed block

  void append_compressed(const unsigned char* data, std::size_t bytes) {
    const std::size_t blocks = (bytes + block_size - 1) / block_size;
    std::vector<std::uint64_t> header{blocks, block_size, bytes % block_size};
    std::string packed;
    for (std::size_t b = 0; b < blocks; ++b) {
      const std::size_t n = std::min(block_size, bytes - b * block_size);
      uLongf size = compressBound(static_cast<uLong>(n));
      std::string out(size, '\0');
      if (compress2(reinterpret_cast<Bytef*>(out.data()), &size, data + b * block_size, static_cast<uLong>(n),
                    Z_DEFAULT_COMPRESSION) != Z_OK)
        throw std::runtime_error("vtk: zlib could not compress a data array");
      out.resize(size);
      header.push_back(size);
      packed += out;
    }
    blob_.append(reinterpret_cast<const char*>(header.data()), header.size() * sizeof(std::uint64_t));
    blob_ += packed;
  }

  std::ostringstream xml_;
  std::string blob_;
};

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
  PolyDataFile f(n, n, 0, 0);
  f.open("PointData Scalars=\"radius\" Vectors=\"velocity\"");
  f.array("Float64", "radius", 1, p.radius);
  f.array("UInt32", "id", 1, p.id);
  f.array("Float64", "velocity", 3, interleave(p.vx, p.vy, p.vz));
  f.close("PointData");
  f.open("Points");
  f.array("Float64", "position", 3, interleave(p.x, p.y, p.z));
  f.close("Points");
  f.consecutive_cells("Verts", n, 1);
  f.write(path);
}

ContactSegments ball_contact_segments(const GrainState& grains, const ContactList& contacts) {
  ContactSegments seg;
  for (const BallContact& b : contacts.ball_ball) {
    seg.from.push_back(grains.position[b.grain1]);
    seg.to.push_back(grains.position[b.grain2]);
    seg.normal_force.push_back(std::abs(b.normal_force()));
    seg.force.push_back(b.force);
    seg.ids.push_back({b.grain1, b.grain2});
  }
  return seg;
}

void write_contacts_vtp(const std::string& path, const ContactSegments& c) {
  const std::size_t m = c.from.size();
  if (c.to.size() != m || c.normal_force.size() != m || c.force.size() != m || (!c.ids.empty() && c.ids.size() != m))
    throw std::invalid_argument("write_contacts_vtp: " + path + ": columns of different lengths (from " +
                                std::to_string(m) + ", to " + std::to_string(c.to.size()) + ", normal_force " +
                                std::to_string(c.normal_force.size()) + ", force " + std::to_string(c.force.size()) +
                                ", ids " + std::to_string(c.ids.size()) + ")");
  PolyDataFile f(2 * m, 0, m, 0);
  f.open("CellData Scalars=\"normal_force\" Vectors=\"force\"");
  f.array("Float64", "normal_force", 1, c.normal_force);
  f.array("Float64", "force", 3, flatten(c.force));
  if (!c.ids.empty()) {
    std::vector<std::uint32_t> ids;
    ids.reserve(2 * m);
    for (const auto& p : c.ids) ids.insert(ids.end(), {p[0], p[1]});
    f.array("UInt32", "ids", 2, ids);
  }
  f.close("CellData");
  std::vector<double> points;
  points.reserve(6 * m);
  for (std::size_t i = 0; i < m; ++i)
    points.insert(points.end(), {c.from[i].x, c.from[i].y, c.from[i].z, c.to[i].x, c.to[i].y, c.to[i].z});
  f.open("Points");
  f.array("Float64", "position", 3, points);
  f.close("Points");
  f.consecutive_cells("Lines", m, 2);
  f.write(path);
}

void write_mesh_vtp(const std::string& path, const TriangleMesh& mesh) {
  const std::size_t nf = mesh.triangles.size();
  std::vector<std::int64_t> connectivity, offsets;
  for (const auto& t : mesh.triangles) {
    for (std::uint32_t v : t) {
      if (v >= mesh.vertices.size())
        throw std::invalid_argument("write_mesh_vtp: " + path + ": triangle index " + std::to_string(v) +
                                    " out of range (" + std::to_string(mesh.vertices.size()) + " vertices)");
      connectivity.push_back(v);
    }
    offsets.push_back(static_cast<std::int64_t>(connectivity.size()));
  }
  std::vector<Vec3> normals(nf);
  for (std::size_t k = 0; k < nf; ++k) normals[k] = facet_normal(mesh, k);
  std::vector<std::uint32_t> pieces(nf, 0u);
  if (mesh.pieces.size() == nf) pieces = mesh.pieces;
  PolyDataFile f(mesh.vertices.size(), 0, 0, nf);
  f.open("CellData Normals=\"normal\"");
  f.array("Float64", "normal", 3, flatten(normals));
  f.array("UInt32", "piece", 1, pieces);
  f.close("CellData");
  f.open("Points");
  f.array("Float64", "position", 3, flatten(mesh.vertices));
  f.close("Points");
  f.cells("Polys", connectivity, offsets);
  f.write(path);
}

void write_walls_vtp(const std::string& path, const MeshWalls& walls) {
  TriangleMesh mesh;
  mesh.vertices = walls.vertices;
  for (std::size_t f = 0; f < walls.facets.size(); ++f) {
    const FacetRef& r = walls.facets[f];
    mesh.triangles.push_back({r.vertex[0], r.vertex[1], r.vertex[2]});
    mesh.pieces.push_back(walls.facet_wall[f]);
  }
  write_mesh_vtp(path, mesh);
}

void write_pvd(const std::string& path, const std::vector<PvdEntry>& entries) {
  std::ostringstream s;
  s.precision(17);  // times round-trip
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
