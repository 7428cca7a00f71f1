#pragma once
/// @file neighbor_search.hpp
/// @brief Cell binning by a parallel sort on unique (cell, index) keys, and the one-search CSR build (rows
/// searched into per-block buffers, counted, scanned, copied) of the ball–ball half list and the ball–wall
/// candidate list.
#include <cstdint>
#include <vector>

#include "kernels/cell_search.hpp"
#include "runtime/contact_store.hpp"

namespace grainlab {

/// Cell grid with the particles binned into it.
struct CellGrid {
  Vec3 lo;
  double cell_size = 0.0;  ///< m
  std::int64_t nx = 1, ny = 1, nz = 1;
  std::vector<std::uint64_t> keys;             ///< (cell << 32) | index, sorted
  std::vector<std::uint32_t> cell_begin;       ///< cells + 1
  std::vector<std::uint32_t> cell_particles;   ///< particle indices in (cell, index) order

  CellGridView view() const { return {lo, 1.0 / cell_size, nx, ny, nz, cell_begin.data(), cell_particles.data()}; }
};

/// Bin all particles; the cell order is deterministic because the keys are unique.
void bin_particles(const ParticleView& p, double skin, CellGrid& grid);

/// Build row_begin / partner / owner of the half list (rows sorted by partner id) from a binned grid.
void build_pair_rows(const ParticleView& p, const CellGrid& grid, double skin, BallBallContacts& out);

/// Build the ball–plane candidate list (CSR by ball).
void build_plane_rows(const ParticleView& p, const std::vector<PlaneWall>& planes, double skin, BallWallContacts& out);

/// Reference O(N²) half list for tests: pairs (owner, partner) with the same owner rule and cut-off.
std::vector<std::pair<std::uint32_t, std::uint32_t>> brute_force_pairs(const ParticleView& p, double skin);

}  // namespace grainlab
