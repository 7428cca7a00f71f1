#include "runtime/analysis/zones.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "kernels/contact_stiffness.hpp"
#include "runtime/analysis/measurement_sphere.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

double sphere_slab_volume(double zc, double r, double z_lo, double z_hi) {
  const double u1 = std::max(z_lo, zc - r) - zc;
  const double u2 = std::min(z_hi, zc + r) - zc;
  if (!(u2 > u1)) return 0.0;
  return kPi * (r * r * (u2 - u1) - (u2 * u2 * u2 - u1 * u1 * u1) / 3.0);
}

ZoneProfile zone_void_ratios(const GrainState& grains, double z_bottom, double z_top, std::uint32_t zones,
                             double cell_radius) {
  if (zones == 0) throw InputError("zone_void_ratios: zones = 0, allowed range [1, inf)");
  if (!(z_top > z_bottom) || !std::isfinite(z_top) || !std::isfinite(z_bottom))
    throw InputError("zone_void_ratios: z_top " + std::to_string(z_top) + " m must exceed z_bottom " +
                     std::to_string(z_bottom) + " m");
  if (!(cell_radius > 0.0) || !std::isfinite(cell_radius))
    throw InputError("zone_void_ratios: cell radius " + std::to_string(cell_radius) + " m, allowed range (0, inf)");
  if (grains.radius.size() != grains.position.size())
    throw InputError("zone_void_ratios: grain state has " + std::to_string(grains.position.size()) +
                     " positions but " + std::to_string(grains.radius.size()) + " radii");
  ZoneProfile p;
  const double area = kPi * cell_radius * cell_radius;
  const double h = (z_top - z_bottom) / zones;
  p.zones.resize(zones);
  for (std::uint32_t j = 0; j < zones; ++j) {
    ZoneVoidRatio& z = p.zones[j];
    z.z_bottom = z_bottom + j * h;
    z.z_top = j + 1 == zones ? z_top : z_bottom + (j + 1) * h;
    z.zone_volume = area * (z.z_top - z.z_bottom);
  }
  for (std::uint32_t k = 0; k < grains.size(); ++k) {
    const double zc = grains.position[k].z, r = grains.radius[k];
    p.total_solid_volume += sphere_volume(r);
    // only the slabs the grain spans (one more on each side against rounding; empty slices add 0)
    const auto first = static_cast<std::int64_t>(std::floor((zc - r - z_bottom) / h)) - 1;
    const auto last = static_cast<std::int64_t>(std::floor((zc + r - z_bottom) / h)) + 1;
    for (std::int64_t j = std::max<std::int64_t>(first, 0); j <= std::min<std::int64_t>(last, zones - 1); ++j) {
      ZoneVoidRatio& z = p.zones[static_cast<std::size_t>(j)];
      z.solid_volume += sphere_slab_volume(zc, r, z.z_bottom, z.z_top);
    }
  }
  p.total_volume = area * (z_top - z_bottom);
  p.void_ratio = void_ratio(p.total_volume, p.total_solid_volume);
  for (ZoneVoidRatio& z : p.zones) {
    z.void_ratio = z.solid_volume > 0.0 ? void_ratio(z.zone_volume, z.solid_volume)
                                        : std::numeric_limits<double>::infinity();
    z.normalised_void_ratio = z.void_ratio / p.void_ratio;
  }
  return p;
}

}  // namespace grainlab
