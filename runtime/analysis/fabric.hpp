#pragma once
/// @file fabric.hpp
/// @brief Contact fabric (docs/physics.md §7.7): φ = ⟨n ⊗ n⟩ over ball–ball contact normals, its deviatoric
/// invariant, and rose histograms of the normals in the front (x–z) or top (x–y) plane.
#include <cstdint>
#include <vector>

#include "runtime/analysis/snapshot.hpp"
#include "runtime/analysis/tensor.hpp"

namespace grainlab {

enum class FabricWeight {
  none,          ///< φ = (1/C) Σ n ⊗ n
  normal_force,  ///< φ = Σ F_n n ⊗ n / Σ F_n
};

struct Fabric {
  std::uint32_t contacts = 0;
  Tensor3 tensor;  ///< φ_ij, symmetric, trace 1 (zero when there is no contact)
  /// a = sqrt(3/2 φ'_ij φ'_ij), φ' = φ − I/3: 0 for isotropic normals, 1 for normals all on one axis.
  double deviatoric_invariant = 0.0;
};

Fabric fabric_tensor(const ContactList& contacts, FabricWeight weight = FabricWeight::none);

enum class RosePlane {
  xz,  ///< front view: angle atan2(n_z, n_x)
  xy,  ///< top view: angle atan2(n_y, n_x)
};

/// Contact-normal directions projected on a plane. A normal is an axis (n ≡ −n), so angles are folded into
/// [0, π): bin k counts the contacts with angle in [k π/bins, (k+1) π/bins), measured from +x towards +z
/// (xz) or +y (xy). Normals perpendicular to the plane (zero projection) are counted in `skipped`.
struct RoseHistogram {
  RosePlane plane = RosePlane::xz;
  double bin_width = 0.0;  ///< rad
  std::vector<std::uint64_t> counts;
  std::uint64_t skipped = 0;
};

/// Throws InputError for bins = 0.
RoseHistogram rose_histogram(const ContactList& contacts, RosePlane plane, std::uint32_t bins);

}  // namespace grainlab
