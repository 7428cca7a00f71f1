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

/// Distance, in cell edges, from coordinate u (cell units) to cell c along one axis (0 inside the cell).
inline double cell_gap(double u, std::int64_t c) {
  const double below = static_cast<double>(c) - u, above = u - static_cast<double>(c + 1);
  return below > 0.0 ? below : (above > 0.0 ? above : 0.0);
}

/// Candidates of owner i: balls ranking below i with centre distance < R_i + R_j + skin.
/// Writes the first `capacity` of them to `out`; returns how many there are (more than `capacity`: the caller
/// grows its buffer and searches again).
///
/// The scan visits only the cells the search sphere (radius 2 R_i + skin, since R_j ≤ R_i) reaches: per
/// (y, z) row of cells, the x-run under the sphere's slice, which is one contiguous run of the binned list
/// (about half the cells of the enclosing box of cells). Rows are visited in (z, y, x) order, as a box scan
/// would, so the entries come out in the same order. The test per particle is branch-free: ranks and
/// distances are as good as random, and mispredicted branches cost more than the test itself.
inline std::uint32_t search_partners(const ParticleView& p, const CellGridView& g, double skin, std::uint32_t i,
                                     std::uint32_t* out, std::uint32_t capacity) {
  const Vec3 xi = position(p, i);
  const double ri = p.radius[i];
  const std::uint32_t id_i = p.id[i];
  const double reach = 2.0 * ri + skin;
  // Search sphere in cell units, enlarged by a margin far above rounding: a cell is skipped only when
  // it certainly holds no centre within `reach` (the exact test below decides every candidate).
  const double ux = (xi.x - g.lo.x) * g.inv_cell, uy = (xi.y - g.lo.y) * g.inv_cell, uz = (xi.z - g.lo.z) * g.inv_cell;
  const double reach_cells = reach * g.inv_cell * (1.0 + 1e-9) + 1e-9;
  const double reach_cells2 = reach_cells * reach_cells;
  const std::int64_t y0 = clamp_cell(static_cast<std::int64_t>(std::floor(uy - reach_cells)), g.ny);
  const std::int64_t y1 = clamp_cell(static_cast<std::int64_t>(std::floor(uy + reach_cells)), g.ny);
  const std::int64_t z0 = clamp_cell(static_cast<std::int64_t>(std::floor(uz - reach_cells)), g.nz);
  const std::int64_t z1 = clamp_cell(static_cast<std::int64_t>(std::floor(uz + reach_cells)), g.nz);
  const double* __restrict__ x = p.x; const double* __restrict__ y = p.y; const double* __restrict__ z = p.z;
  const double* __restrict__ radius = p.radius;
  const std::uint32_t* __restrict__ id = p.id;
  std::uint32_t found = 0;
  for (std::int64_t cz = z0; cz <= z1; ++cz) {
    const double gz = cell_gap(uz, cz);
    for (std::int64_t cy = y0; cy <= y1; ++cy) {
      const double gy = cell_gap(uy, cy);
      const double rest = reach_cells2 - gy * gy - gz * gz;
      if (rest < 0.0) continue;  // this row of cells lies outside the sphere
      const double half = std::sqrt(rest);
      const std::int64_t x0 = clamp_cell(static_cast<std::int64_t>(std::floor(ux - half)), g.nx);
      const std::int64_t x1 = clamp_cell(static_cast<std::int64_t>(std::floor(ux + half)), g.nx);
      const std::uint64_t row = static_cast<std::uint64_t>((cz * g.ny + cy) * g.nx);
      const std::uint32_t k_end = g.cell_begin[row + x1 + 1];
      for (std::uint32_t k = g.cell_begin[row + x0]; k < k_end; ++k) {
        const std::uint32_t j = g.cell_particles[k];
        const double rj = radius[j];
        const double ddx = x[j] - xi.x, ddy = y[j] - xi.y, ddz = z[j] - xi.z;
        const double cut = ri + rj + skin;
        // ranks_below(p, j, i) and within the cut-off, as one select
        const bool below = (rj < ri) | ((rj == ri) & (id[j] < id_i));
        const bool take = below & (ddx * ddx + ddy * ddy + ddz * ddz < cut * cut);
        if (found < capacity) out[found] = j;  // written always, kept only when taken
        found += take;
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
