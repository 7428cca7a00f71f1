#pragma once
/// @file packing_io.hpp
/// @brief Text packings: first line `# N L` (count, cube edge in m), then `x y z r` per line in metres.
#include <string>
#include <vector>

#include "kernels/vec3.hpp"

namespace grainlab {

struct Packing {
  double box_edge = 0.0;  ///< L, m (the spheres lie in [0, L]³)
  std::vector<Vec3> centres;
  std::vector<double> radii;
};

/// Read and validate a packing; errors name the file and line (InputError).
Packing read_packing_text(const std::string& path);

}  // namespace grainlab
