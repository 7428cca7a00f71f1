#pragma once
/// @file cell_search.hpp
/// @brief Broad-phase kernels: cell keys and the per-particle cell-stencil search of the half list.
#include <cmath>
#include <cstdint>

#include "kernels/views.hpp"

namespace grainlab {

/// A uniform cell grid over a box; particles are binned by `cell_of` and listed per cell in
/// `cell_particles[cell_begin[c] .. cell_begin[c+1])` (sorted by (cell, index), hence unique).
struct CellGridView {
  Vec3 lo;             ///< lower corner, m
  double inv_cell = 0.0;  ///< 1 / cell edge, 1/m
  std::int64_t nx = 1, ny = 1, nz = 1;
  const std::uint32_t* cell_begin = nullptr;
  const std::uint32_t* cell_particles = nullptr;
};

inline std::int64_t clamp_cell(std::int64_t c, std::int64_t n) { return c < 0 ? 0 : (c >= n ? n - 1 : c); }

inline std::int64_t cell_coord(double x, double lo, double inv_cell, std::int64_t n) {
  return clamp_cell(static_cast<std::int64_t>(std::floor((x - lo) * inv_cell)), n);
}

inline std::uint64_t cell_of(const CellGridView& g, const Vec3& x) {
  const std::int64_t cx = cell_coord(x.x, g.lo.x, g.inv_cell, g.nx);
  const std::int64_t cy = cell_coord(x.y, g.lo.y, g.inv_cell, g.ny);
  const std::int64_t cz = cell_coord(x.z, g.lo.z, g.inv_cell, g.nz);
  return static_cast<std::uint64_t>((cz * g.ny + cy) * g.nx + cx);
}

/// Owner rule of the half list: the pair belongs to the ball of larger (radius, id). A ball therefore
/// only searches for partners no larger than itself, within 2 R_i + skin: the stencil scales with the
/// searching ball, which keeps polydisperse (8:1) packings cheap on a grid sized for the typical ball.
inline bool ranks_below(const ParticleView& p, std::uint32_t j, std::uint32_t i) {
  return p.radius[j] < p.radius[i] || (p.radius[j] == p.radius[i] && p.id[j] < p.id[i]);
}

/// Candidates of owner i: balls ranking below i with centre distance < R_i + R_j + skin.
/// Writes the first `capacity` of them to `out`; returns how many there are (more than `capacity`: the caller
/// grows its buffer and searches again).
inline std::uint32_t search_partners(const ParticleView& p, const CellGridView& g, double skin, std::uint32_t i,
                                     std::uint32_t* out, std::uint32_t capacity) {
  const Vec3 xi = position(p, i);
  const double ri = p.radius[i];
  const double reach = 2.0 * ri + skin;
  const std::int64_t x0 = cell_coord(xi.x - reach, g.lo.x, g.inv_cell, g.nx), x1 = cell_coord(xi.x + reach, g.lo.x, g.inv_cell, g.nx);
  const std::int64_t y0 = cell_coord(xi.y - reach, g.lo.y, g.inv_cell, g.ny), y1 = cell_coord(xi.y + reach, g.lo.y, g.inv_cell, g.ny);
  const std::int64_t z0 = cell_coord(xi.z - reach, g.lo.z, g.inv_cell, g.nz), z1 = cell_coord(xi.z + reach, g.lo.z, g.inv_cell, g.nz);
  std::uint32_t found = 0;
  for (std::int64_t cz = z0; cz <= z1; ++cz)
    for (std::int64_t cy = y0; cy <= y1; ++cy)
      for (std::int64_t cx = x0; cx <= x1; ++cx) {
        const std::uint64_t cell = static_cast<std::uint64_t>((cz * g.ny + cy) * g.nx + cx);
        for (std::uint32_t k = g.cell_begin[cell]; k < g.cell_begin[cell + 1]; ++k) {
          const std::uint32_t j = g.cell_particles[k];
          if (!ranks_below(p, j, i)) continue;
          const double cut = ri + p.radius[j] + skin;
          if (norm2(position(p, j) - xi) < cut * cut) {
            if (found < capacity) out[found] = j;
            ++found;
          }
        }
      }
  return found;
}

/// Sort a short row of particle indices by their stable id (insertion sort: rows hold a few entries).
inline void sort_row_by_id(std::uint32_t* row, std::uint32_t n, const std::uint32_t* id) {
  for (std::uint32_t a = 1; a < n; ++a) {
    const std::uint32_t v = row[a];
    std::uint32_t b = a;
    while (b > 0 && id[row[b - 1]] > id[v]) {
      row[b] = row[b - 1];
      --b;
    }
    row[b] = v;
  }
}

/// Wall candidates of ball i among `n_planes` planes: signed distance < R + skin. Returns the count;
/// writes the first `capacity` wall indices (ascending) to `out`.
inline std::uint32_t search_planes(const ParticleView& p, const PlaneWall* planes, std::uint32_t n_planes, double skin,
                                   std::uint32_t i, std::uint32_t* out, std::uint32_t capacity) {
  const Vec3 xi = position(p, i);
  std::uint32_t found = 0;
  for (std::uint32_t w = 0; w < n_planes; ++w) {
    if (dot(xi - planes[w].point, planes[w].normal) < p.radius[i] + skin) {
      if (found < capacity) out[found] = w;
      ++found;
    }
  }
  return found;
}

}  // namespace grainlab
