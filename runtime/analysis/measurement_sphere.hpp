#pragma once
/// @file measurement_sphere.hpp
/// @brief Measurement sphere (docs/physics.md §7.1, §7.2, Q15, Q16, Q28): porosity from exact partial volumes,
/// coordination numbers of the grains inside, stress in the contact form (PFC 5+) and the particle form with
/// the porosity correction (PFC 4), and best-fit velocity gradient / displacement-increment gradient.
/// Compression positive for stress; strain tensors of GradientFit are tension positive (continuum sign).
#include <cstdint>
#include <vector>

#include "runtime/analysis/coordination.hpp"
#include "runtime/analysis/snapshot.hpp"
#include "runtime/analysis/tensor.hpp"

namespace grainlab {

/// How far, in d50, an interior measurement sphere keeps from the nearest wall: the loose layer along a flat wall
/// is about one grain thick, so its surface stays two mass-median diameters inside (genesis and triaxial cells).
inline constexpr double kInteriorWallClearance = 2.0;

struct MeasurementSphere {
  Vec3 centre;          ///< m
  double radius = 0.0;  ///< m (> 0)
};

/// Volume of a sphere of radius r, 4/3 π r³, m³.
double sphere_volume(double r);

/// Volume of the intersection of two spheres of radii r1, r2 with centres d apart, m³: 0 when apart,
/// 4/3 π min(r1, r2)³ when one lies inside the other, the lens formula of §7.1 (lens_volume) in between.
double sphere_intersection_volume(double r1, double r2, double d);

/// Stress from contacts, Pa, symmetrised, compression positive.
struct StressForms {
  Tensor3 contact;   ///< σ = (1/V) Σ_{c: x_c ∈ region} F_c ⊗ L_c, L_c = x2 − x1, ball–ball contacts only
  Tensor3 particle;  ///< σ = −((1 − n)/Σ_{p∈S} V_p) Σ_{p∈S} Σ_{c∈p} (x_c − x_p) ⊗ F_c^{on p}, wall contacts included
};

struct SphereMeasurement {
  double volume = 0.0;        ///< V = 4/3 π r³, m³
  double solid_volume = 0.0;  ///< V_mat = Σ_b V_b∩S − Σ_{c: x_c ∈ S} V_lens,c, m³
  double porosity = 0.0;      ///< n = 1 − V_mat/V
  std::uint32_t grains = 0;   ///< N_b: grains whose centre lies inside (|x − centre| < r)
  std::uint32_t contacts = 0; ///< ball–ball contacts whose contact point lies inside
  CoordinationNumbers coordination;  ///< of the N_b grains; coordination_with_walls is PFC's C_n
  StressForms stress;
};

/// Measure a sphere. Throws InputError for a non-positive radius or inconsistent inputs.
SphereMeasurement measure_sphere(const GrainState& grains, const ContactList& contacts, const MeasurementSphere& s);

/// Whole-specimen stress (Q15): contact form over every ball–ball contact with V = specimen_volume, particle
/// form over every grain and contact with n = 1 − (Σ V_p − Σ V_lens)/V. Throws InputError for V ≤ 0.
StressForms specimen_stress(const GrainState& grains, const ContactList& contacts, double specimen_volume);

/// Least-squares fit of a linear field u = ū + α (x − x̄) (§7.2): α = (Σ ũ ⊗ x̃)(Σ x̃ ⊗ x̃)⁻¹, α_ij = ∂u_i/∂x_j.
struct GradientFit {
  bool valid = false;     ///< false when fewer than 4 points or all points on one plane (α left zero)
  std::uint32_t points = 0;
  Vec3 mean_position;     ///< x̄, m
  Vec3 mean_value;        ///< ū (m/s for velocities, m for displacements)
  Tensor3 gradient;       ///< α (1/s for velocities, dimensionless for displacements)
  Tensor3 strain;         ///< ½(α + αᵀ): strain rate or strain increment, tension positive
  Tensor3 spin;           ///< ½(α − αᵀ)

  /// −½(α + αᵀ): compression positive, as used for principal directions (§7.3).
  Tensor3 strain_compression() const { return scaled(strain, -1.0); }
};

/// Fit of values[k] at points[k]. Throws InputError when the sizes differ.
GradientFit fit_linear_field(const std::vector<Vec3>& points, const std::vector<Vec3>& values);

/// Velocity gradient over the grains whose centres lie inside the sphere (PFC measure strain rate).
GradientFit velocity_gradient(const GrainState& grains, const MeasurementSphere& s);

/// Displacement-increment gradient between two states of the same grains (Q28): grains inside the sphere in
/// `before`, fit of Δu = x_after − x_before against x_before; `strain` is then the incremental strain Δε.
GradientFit displacement_gradient(const GrainState& before, const GrainState& after, const MeasurementSphere& s);

}  // namespace grainlab
