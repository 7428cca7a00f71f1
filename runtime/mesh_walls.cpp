#include "runtime/mesh_walls.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

#include "runtime/parallel.hpp"

namespace grainlab {

std::uint32_t MeshWalls::add(const std::vector<Vec3>& verts, const std::vector<std::array<std::uint32_t, 3>>& tris,
                             std::uint32_t material, const Vec3& reference_point) {
  if (tris.empty()) throw std::invalid_argument("MeshWalls::add: a wall needs at least one triangle");
  MeshWall w;
  w.material = material;
  w.reference_point = reference_point;
  w.axis_point = reference_point;
  w.first_vertex = static_cast<std::uint32_t>(vertices.size());
  w.vertex_count = static_cast<std::uint32_t>(verts.size());
  w.first_facet = static_cast<std::uint32_t>(facets.size());
  w.facet_count = static_cast<std::uint32_t>(tris.size());
  vertices.insert(vertices.end(), verts.begin(), verts.end());
  const auto id = static_cast<std::uint32_t>(walls.size());
  // Ownership: the first facet (lowest index) that uses an edge or a vertex owns it, so a ball at a
  // shared edge or vertex gets that feature's force once (docs/physics.md §3.5 rule 2).
  std::vector<std::tuple<std::uint32_t, std::uint32_t, std::uint32_t, int>> edges;  // (lo, hi, facet, local edge)
  std::vector<std::uint32_t> vertex_owner(verts.size(), UINT32_MAX);
  for (std::uint32_t t = 0; t < tris.size(); ++t) {
    FacetRef f{};
    for (int k = 0; k < 3; ++k) {
      if (tris[t][k] >= verts.size()) throw std::invalid_argument("MeshWalls::add: triangle vertex index out of range");
      f.vertex[k] = w.first_vertex + tris[t][k];
      const std::uint32_t u = tris[t][k], v = tris[t][(k + 1) % 3];
      edges.emplace_back(std::min(u, v), std::max(u, v), w.first_facet + t, k);
      if (vertex_owner[u] == UINT32_MAX) {
        vertex_owner[u] = w.first_facet + t;
        f.owner_mask |= 1u << (3 + k);
      }
    }
    facets.push_back(f);
    facet_wall.push_back(id);
  }
  std::sort(edges.begin(), edges.end());
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const bool first = e == 0 || std::get<0>(edges[e]) != std::get<0>(edges[e - 1]) ||
                       std::get<1>(edges[e]) != std::get<1>(edges[e - 1]);
    if (first) facets[std::get<2>(edges[e])].owner_mask |= 1u << std::get<3>(edges[e]);
  }
  walls.push_back(w);
  wall_material.push_back(material);
  return id;
}

double MeshWalls::advance(double dt) {
  double max_step = 0.0;
  for (MeshWall& m : walls) {
    for (std::uint32_t v = m.first_vertex; v < m.first_vertex + m.vertex_count; ++v) {
      const Vec3 step = dt * mesh_surface_velocity(m, vertices[v]);
      vertices[v] += step;
      max_step = std::max(max_step, norm(step));
    }
    m.reference_point += dt * m.velocity;
    m.axis_point += dt * m.velocity;
    m.radius_change += dt * m.radial_rate;
  }
  return max_step;
}

namespace {
struct Box {
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  void add(const Vec3& p) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
};
}  // namespace

void MeshWalls::build_grid(double reach) {
  grid_begin_.clear();
  grid_facets_.clear();
  gnx_ = gny_ = gnz_ = 0;
  if (facets.empty()) return;
  Box all;
  std::vector<Box> boxes(facets.size());
  double edge_sum = 0.0;
  for (std::size_t f = 0; f < facets.size(); ++f) {
    for (int k = 0; k < 3; ++k) boxes[f].add(vertices[facets[f].vertex[k]]);
    boxes[f].lo = boxes[f].lo - Vec3{reach, reach, reach};
    boxes[f].hi = boxes[f].hi + Vec3{reach, reach, reach};
    all.add(boxes[f].lo);
    all.add(boxes[f].hi);
    edge_sum += norm(vertices[facets[f].vertex[1]] - vertices[facets[f].vertex[0]]);
  }
  // Cells about the size of a facet (at least the reach): a facet then spans a few cells, a ball
  // looks at one cell, and the candidates per ball do not grow with the total facet count.
  grid_cell_ = std::max(reach, edge_sum / static_cast<double>(facets.size()));
  const Vec3 ext = all.hi - all.lo;
  while (true) {
    gnx_ = static_cast<std::int64_t>(ext.x / grid_cell_) + 1;
    gny_ = static_cast<std::int64_t>(ext.y / grid_cell_) + 1;
    gnz_ = static_cast<std::int64_t>(ext.z / grid_cell_) + 1;
    if (static_cast<double>(gnx_) * gny_ * gnz_ <= 64.0 * facets.size() + 4096.0) break;
    grid_cell_ *= 1.25;
  }
  grid_lo_ = all.lo;
  auto coord = [&](double v, double lo, std::int64_t n) {
    return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((v - lo) / grid_cell_)), 0, n - 1);
  };
  const std::size_t cells = static_cast<std::size_t>(gnx_ * gny_ * gnz_);
  std::vector<std::uint32_t> counts(cells, 0);
  auto for_cells = [&](const Box& b, auto&& f) {
    for (std::int64_t z = coord(b.lo.z, grid_lo_.z, gnz_); z <= coord(b.hi.z, grid_lo_.z, gnz_); ++z)
      for (std::int64_t y = coord(b.lo.y, grid_lo_.y, gny_); y <= coord(b.hi.y, grid_lo_.y, gny_); ++y)
        for (std::int64_t x = coord(b.lo.x, grid_lo_.x, gnx_); x <= coord(b.hi.x, grid_lo_.x, gnx_); ++x)
          f(static_cast<std::size_t>((z * gny_ + y) * gnx_ + x));
  };
  for (const Box& b : boxes) for_cells(b, [&](std::size_t c) { ++counts[c]; });
  exclusive_scan_counts(counts, grid_begin_);
  grid_facets_.resize(grid_begin_.back());
  std::vector<std::uint32_t> cursor(grid_begin_.begin(), grid_begin_.end() - 1);
  for (std::uint32_t f = 0; f < boxes.size(); ++f) for_cells(boxes[f], [&](std::size_t c) { grid_facets_[cursor[c]++] = f; });
}

std::uint32_t MeshWalls::candidates(const Vec3& x, double r_plus_skin, std::uint32_t* out) const {
  if (grid_begin_.empty()) return 0;
  const auto in = [&](double v, double lo, std::int64_t n, std::int64_t& c) {
    c = static_cast<std::int64_t>(std::floor((v - lo) / grid_cell_));
    return c >= 0 && c < n;
  };
  std::int64_t cx, cy, cz;
  if (!in(x.x, grid_lo_.x, gnx_, cx) || !in(x.y, grid_lo_.y, gny_, cy) || !in(x.z, grid_lo_.z, gnz_, cz)) return 0;
  const std::size_t cell = static_cast<std::size_t>((cz * gny_ + cy) * gnx_ + cx);
  std::uint32_t found = 0;
  for (std::uint32_t k = grid_begin_[cell]; k < grid_begin_[cell + 1]; ++k) {  // facets ascending in a cell
    const FacetRef& f = facets[grid_facets_[k]];
    const FacetHit h = closest_point_on_triangle(x, vertices[f.vertex[0]], vertices[f.vertex[1]], vertices[f.vertex[2]]);
    if (norm2(h.point - x) < r_plus_skin * r_plus_skin) {
      if (out) out[found] = grid_facets_[k];
      ++found;
    }
  }
  return found;
}

void BallMeshContacts::resize_results() {
  result.resize(size());
  scratch_hit.resize(facet.size());
  scratch_dist.resize(facet.size());
}

void build_mesh_rows(const ParticleView& p, const MeshWalls& meshes, double skin, BallMeshContacts& out) {
  const std::uint32_t n = p.count;
  std::vector<std::uint32_t> facet_counts(n), contact_counts(n);
  // Count pass: candidate facets per ball and the number of distinct walls among them.
  parallel_for_blocks(n, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const auto ii = static_cast<std::uint32_t>(i);
      facet_counts[i] = meshes.candidates(position(p, ii), p.radius[i] + skin, nullptr);
      contact_counts[i] = 0;
    }
  });
  std::vector<std::uint32_t> facet_offsets;
  exclusive_scan_counts(facet_counts, facet_offsets);
  out.facet.resize(facet_offsets[n]);
  parallel_for_blocks(n, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const auto ii = static_cast<std::uint32_t>(i);
      std::uint32_t* row = out.facet.data() + facet_offsets[i];
      const std::uint32_t k = meshes.candidates(position(p, ii), p.radius[i] + skin, row);
      std::sort(row, row + k);
      std::uint32_t walls = 0;
      for (std::uint32_t m = 0; m < k; ++m)
        if (m == 0 || meshes.facet_wall[row[m]] != meshes.facet_wall[row[m - 1]]) ++walls;
      contact_counts[i] = walls;
    }
  });
  exclusive_scan_counts(contact_counts, out.row_begin);
  const std::uint32_t contacts = out.row_begin[n];
  out.ball.resize(contacts);
  out.wall.resize(contacts);
  out.facet_begin.resize(contacts + 1);
  parallel_for_blocks(n, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      std::uint32_t c = out.row_begin[i];
      for (std::uint32_t m = facet_offsets[i]; m < facet_offsets[i + 1]; ++m) {
        const std::uint32_t w = meshes.facet_wall[out.facet[m]];
        if (m == facet_offsets[i] || w != meshes.facet_wall[out.facet[m - 1]]) {
          out.ball[c] = static_cast<std::uint32_t>(i);
          out.wall[c] = w;
          out.facet_begin[c] = m;
          ++c;
        }
      }
    }
  });
  out.facet_begin[contacts] = facet_offsets[n];
}

}  // namespace grainlab
