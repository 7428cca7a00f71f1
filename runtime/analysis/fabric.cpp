#include "runtime/analysis/fabric.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "kernels/contact_stiffness.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

Fabric fabric_tensor(const ContactList& contacts, FabricWeight weight) {
  Fabric f;
  double total = 0.0;
  for (const BallContact& c : contacts.ball_ball) {
    const double w = weight == FabricWeight::normal_force ? c.normal_force() : 1.0;
    add_outer(f.tensor, c.normal, c.normal, w);
    total += w;
    ++f.contacts;
  }
  if (!(total > 0.0)) return Fabric{f.contacts, Tensor3{}, 0.0};
  f.tensor = symmetric_part(scaled(f.tensor, 1.0 / total));
  const double mean = trace(f.tensor) / 3.0;
  double dd = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const double d = f.tensor(i, j) - (i == j ? mean : 0.0);
      dd += d * d;
    }
  f.deviatoric_invariant = std::sqrt(1.5 * dd);
  return f;
}

RoseHistogram rose_histogram(const ContactList& contacts, RosePlane plane, std::uint32_t bins) {
  if (bins == 0) throw InputError("rose_histogram: bins = 0, allowed range [1, inf)");
  RoseHistogram r;
  r.plane = plane;
  r.bin_width = kPi / bins;
  r.counts.assign(bins, 0);
  for (const BallContact& c : contacts.ball_ball) {
    const double a = c.normal.x, b = plane == RosePlane::xz ? c.normal.z : c.normal.y;
    if (a == 0.0 && b == 0.0) {
      ++r.skipped;
      continue;
    }
    double angle = std::atan2(b, a);  // (−π, π]
    if (angle < 0.0) angle += kPi;     // fold the axis into [0, π]
    auto k = static_cast<std::uint32_t>(angle / r.bin_width);
    if (k >= bins) k -= bins;  // angle = π is angle 0
    ++r.counts[k];
  }
  return r;
}

}  // namespace grainlab
