#pragma once
/// @file principal.hpp
/// @brief Principal directions in the x–z shear plane and non-coaxiality (docs/physics.md §7.3). Angles in rad,
/// measured from the +z axis towards +x, in (−π/2, π/2]. Pass compression-positive tensors: stress as the
/// analyses return it, strain as GradientFit::strain_compression() (ε̇c = −½(α + αᵀ)).
#include "runtime/analysis/tensor.hpp"

namespace grainlab {

/// Wrap an angle to (−π/2, π/2] (a principal direction is an axis: θ and θ + π are the same).
double wrap_axis_angle(double angle);

/// Angle of the major (most compressive) principal direction of the x–z block of t:
/// θ = ½ atan2(2 t_xz, t_zz − t_xx). A block isotropic in the plane gives 0.
double major_principal_angle_xz(const Tensor3& t);

/// Δθ = θ_σ − θ_ε wrapped to (−π/2, π/2], from compression-positive stress and strain (rate or increment).
double non_coaxiality_xz(const Tensor3& stress, const Tensor3& strain_compression);

/// 3D alternative: major eigenvector v of the symmetric part of t, θ = atan2(v_x, v_z) wrapped to (−π/2, π/2].
double major_principal_angle_xz_3d(const Tensor3& t);

}  // namespace grainlab
