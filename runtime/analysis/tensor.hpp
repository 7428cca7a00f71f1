#pragma once
/// @file tensor.hpp
/// @brief A plain 3×3 tensor (row-major doubles) for analysis results: stress, strain, fabric.
#include <array>

#include "kernels/vec3.hpp"

namespace grainlab {

/// 3×3 tensor, row-major: t(i, j) = m[3 i + j], indices 0 = x, 1 = y, 2 = z.
struct Tensor3 {
  std::array<double, 9> m{};

  double& operator()(int i, int j) { return m[3 * i + j]; }
  double operator()(int i, int j) const { return m[3 * i + j]; }
};

/// Component k (0 = x, 1 = y, 2 = z) of a vector.
inline double component(const Vec3& v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); }

/// t += s a ⊗ b, i.e. t_ij += s a_i b_j.
inline void add_outer(Tensor3& t, const Vec3& a, const Vec3& b, double s = 1.0) {
  const double av[3] = {a.x, a.y, a.z}, bv[3] = {b.x, b.y, b.z};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) t(i, j) += s * av[i] * bv[j];
}

inline Tensor3 scaled(const Tensor3& t, double s) {
  Tensor3 r;
  for (int k = 0; k < 9; ++k) r.m[k] = s * t.m[k];
  return r;
}

inline Tensor3 transpose(const Tensor3& t) {
  Tensor3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = t(j, i);
  return r;
}

/// ½(t + tᵀ).
inline Tensor3 symmetric_part(const Tensor3& t) {
  Tensor3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = 0.5 * (t(i, j) + t(j, i));
  return r;
}

/// ½(t − tᵀ).
inline Tensor3 antisymmetric_part(const Tensor3& t) {
  Tensor3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = 0.5 * (t(i, j) - t(j, i));
  return r;
}

inline double trace(const Tensor3& t) { return t(0, 0) + t(1, 1) + t(2, 2); }

}  // namespace grainlab
