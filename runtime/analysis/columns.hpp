#pragma once
/// @file columns.hpp
/// @brief Particle columns (docs/physics.md §7.6): grains tagged at γ = 0 inside vertical cylinders around lines
/// at chosen (x, y), their later positions, and a straightness / kink measure of each column.
#include <cstdint>
#include <vector>

#include "runtime/analysis/snapshot.hpp"

namespace grainlab {

struct ColumnLine {
  double x = 0.0, y = 0.0;  ///< m
};

struct ParticleColumns {
  std::vector<ColumnLine> lines;
  double radius = 0.0;  ///< m
  std::vector<std::vector<std::uint32_t>> grains;  ///< per line: grain ids, ascending initial z
};

/// Tag the grains whose centres lie within `radius` (horizontal distance) of each line. Throws InputError
/// for no line or radius ≤ 0. A grain within reach of two lines belongs to both.
ParticleColumns tag_columns(const GrainState& initial, const std::vector<ColumnLine>& lines, double radius);

/// Positions of one column's grains in `state` (same order as the tag), m.
std::vector<Vec3> column_positions(const GrainState& state, const ParticleColumns& columns, std::uint32_t column);

/// Shape of a column from points (z_k, x_k): least-squares line x = a + b z.
struct ColumnShape {
  bool valid = false;        ///< ≥ 2 points with distinct z
  std::uint32_t points = 0;
  double slope = 0.0;        ///< b = dx/dz
  double shear_angle = 0.0;  ///< atan(−b), rad: +atan γ for affine shear with the bottom moving +x (§6.3)
  double max_deviation = 0.0;  ///< kink measure: max_k |x_k − (a + b z_k)|, m
  double rms_deviation = 0.0;  ///< m
  /// max over points k of |−dx/dz| fitted to the points within ±window/2 of z_k (≥ 2 distinct z); equals
  /// tan(shear_angle) for a straight column and exposes a local kink. 0 when window ≤ 0.
  double max_local_shear = 0.0;
};

/// Throws InputError when the sizes differ.
ColumnShape column_shape(const std::vector<double>& z, const std::vector<double>& x, double window);

/// Shape of the displacement profile u_x(z) of one column: u_x = x_current − x_initial, z = current height.
/// (Displacements remove the initial scatter of the tagged centres around their line, ≈ the tag radius.)
ColumnShape column_displacement_shape(const GrainState& initial, const GrainState& current,
                                      const ParticleColumns& columns, std::uint32_t column, double window);

}  // namespace grainlab
