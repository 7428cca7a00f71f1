#pragma once
/// @file flat_arrays.hpp
/// @brief Row-major N × 3 double arrays, the layout of every 3-component dataset the outputs write (HDF5 and VTK):
/// from a vector of Vec3 or from three SoA columns.
#include <vector>

#include "kernels/vec3.hpp"

namespace grainlab {

inline std::vector<double> flatten(const std::vector<Vec3>& v) {
  std::vector<double> out;
  out.reserve(3 * v.size());
  for (const Vec3& x : v) out.insert(out.end(), {x.x, x.y, x.z});
  return out;
}

/// (x0, y0, z0, x1, y1, z1, …) of three columns of equal length.
inline std::vector<double> interleave(const std::vector<double>& x, const std::vector<double>& y,
                                      const std::vector<double>& z) {
  std::vector<double> out;
  out.reserve(3 * x.size());
  for (std::size_t i = 0; i < x.size(); ++i) out.insert(out.end(), {x[i], y[i], z[i]});
  return out;
}

}  // namespace grainlab
