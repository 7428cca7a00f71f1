#include "runtime/analysis/principal.hpp"

#include <cmath>

#include <Eigen/Dense>

#include "kernels/contact_stiffness.hpp"

namespace grainlab {

double wrap_axis_angle(double angle) {
  double a = std::fmod(angle, kPi);  // (−π, π)
  if (a > 0.5 * kPi) a -= kPi;
  if (a <= -0.5 * kPi) a += kPi;
  return a;
}

double major_principal_angle_xz(const Tensor3& t) {
  const double xz = 0.5 * (t(0, 2) + t(2, 0));
  // atan2 ∈ [−π, π] (−π for a negative zero or rounding-level xz): wrap so that θ ∈ (−π/2, π/2]
  return wrap_axis_angle(0.5 * std::atan2(2.0 * xz, t(2, 2) - t(0, 0)));
}

double non_coaxiality_xz(const Tensor3& stress, const Tensor3& strain_compression) {
  return wrap_axis_angle(major_principal_angle_xz(stress) - major_principal_angle_xz(strain_compression));
}

double major_principal_angle_xz_3d(const Tensor3& t) {
  const Tensor3 s = symmetric_part(t);
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = s(i, j);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(m);
  const Eigen::Vector3d v = eig.eigenvectors().col(2);  // largest eigenvalue
  return wrap_axis_angle(std::atan2(v(0), v(2)));
}

}  // namespace grainlab
