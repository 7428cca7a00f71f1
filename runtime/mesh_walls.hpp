#pragma once
/// @file mesh_walls.hpp
/// @brief Triangle-mesh walls as kinematic rigid groups (docs/physics.md §3.5): vertices, facets with edge and
/// vertex ownership, group motion (translation plus an optional radial rate about an axis), and the facet
/// grid through which facets enter the neighbour search.
#include <array>
#include <cstdint>
#include <vector>

#include "kernels/triangle.hpp"
#include "kernels/vec3.hpp"
#include "runtime/contact_store.hpp"

namespace grainlab {

/// All mesh walls of a simulation.
class MeshWalls {
 public:
  /// Add a wall group from vertices (m) and triangles (vertex indices, counter-clockwise seen from the
  /// sample side is conventional but not required: contacts use the closest point, so both sides act).
  std::uint32_t add(const std::vector<Vec3>& vertices, const std::vector<std::array<std::uint32_t, 3>>& triangles,
                    std::uint32_t material, const Vec3& reference_point);

  std::uint32_t wall_count() const { return static_cast<std::uint32_t>(walls.size()); }
  std::uint32_t facet_count() const { return static_cast<std::uint32_t>(facets.size()); }

  /// Move every vertex by one step; returns the largest vertex displacement of the step, m.
  double advance(double dt);

  /// Bin facets into a uniform grid, each facet into every cell its bounding box inflated by `reach`
  /// (largest ball radius + skin) touches, so a ball looks up its own cell only.
  void build_grid(double reach);

  /// Candidate facets of a ball at x: facets of the ball's grid cell within distance r + skin, in
  /// ascending facet order (hence grouped by wall). Returns the count; writes them when `out` is non-null.
  std::uint32_t candidates(const Vec3& x, double r_plus_skin, std::uint32_t* out) const;

  std::vector<Vec3> vertices;            ///< world positions, m
  std::vector<FacetRef> facets;          ///< global vertex ids + ownership bits
  std::vector<std::uint32_t> facet_wall; ///< wall of each facet
  std::vector<MeshWall> walls;
  std::vector<std::uint32_t> wall_material;  ///< per wall (for kernels)

 private:
  Vec3 grid_lo_;
  double grid_cell_ = 1.0;
  std::int64_t gnx_ = 0, gny_ = 0, gnz_ = 0;
  std::vector<std::uint32_t> grid_begin_, grid_facets_;
};

/// Ball–mesh contacts: one per (ball, mesh wall) with candidate facets, CSR by ball; history per pair plus
/// the previous contact normal (to rotate the history when the contact moves to another facet).
struct BallMeshContacts {
  std::vector<std::uint32_t> row_begin;   ///< N + 1
  std::vector<std::uint32_t> ball, wall;  ///< per contact
  std::vector<std::uint32_t> facet_begin; ///< contacts + 1
  std::vector<std::uint32_t> facet;       ///< candidate facets of each contact
  HistoryColumns history;
  HistoryColumns previous_normal;         ///< columns 0–2 hold the normal of the last step (0 if none)
  WallResultColumns result;
  std::vector<FacetHit> scratch_hit;      ///< per candidate facet (kernel scratch)
  std::vector<double> scratch_dist;

  std::uint32_t size() const { return static_cast<std::uint32_t>(ball.size()); }
  WallListView view() const { return {row_begin.data(), ball.data(), wall.data()}; }
  WallResultView results() const { return result.view(); }
  bool active(std::uint32_t c) const { return result.active(c); }
  void resize_results();
};

/// Build the ball–mesh candidate rows (two passes: count, fill).
void build_mesh_rows(const ParticleView& p, const MeshWalls& meshes, double skin, BallMeshContacts& out);

}  // namespace grainlab
