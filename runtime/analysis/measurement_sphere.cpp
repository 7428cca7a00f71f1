#include "runtime/analysis/measurement_sphere.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Dense>

#include "kernels/contact_stiffness.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

double sphere_volume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

double sphere_intersection_volume(double r1, double r2, double d) {
  if (d >= r1 + r2) return 0.0;
  if (d <= std::fabs(r1 - r2)) {
    return sphere_volume(std::min(r1, r2));
  }
  return lens_volume(r1, r2, d);
}

namespace {

void check_grains(const GrainState& g, const char* what) {
  if (g.radius.size() != g.position.size())
    throw InputError(std::string(what) + ": grain state has " + std::to_string(g.position.size()) + " positions but " +
                     std::to_string(g.radius.size()) + " radii");
}

void check_contacts(const GrainState& g, const ContactList& contacts, const char* what) {
  for (const BallContact& c : contacts.ball_ball)
    if (c.grain1 >= g.size() || c.grain2 >= g.size())
      throw InputError(std::string(what) + ": a ball–ball contact names a grain outside [0, " +
                       std::to_string(g.size()) + ")");
  for (const WallContact& c : contacts.ball_wall)
    if (c.grain >= g.size())
      throw InputError(std::string(what) + ": a ball–wall contact names a grain outside [0, " +
                       std::to_string(g.size()) + ")");
}

struct StressSums {
  Tensor3 contact;   ///< Σ F_c ⊗ L_c over the chosen contacts
  Tensor3 particle;  ///< −Σ_p Σ_c (x_c − x_p) ⊗ F_c^{on p} over the selected grains
  double lens = 0.0; ///< Σ V_lens of the chosen contacts
  std::uint32_t contacts = 0;
};

/// `selected[k]`: grain k belongs to S (particle form); `chosen(x_c)`: contact counts in the contact form.
template <class ContactChosen>
StressSums stress_sums(const GrainState& g, const ContactList& contacts, const std::vector<char>& selected,
                       ContactChosen&& chosen) {
  StressSums s;
  for (const BallContact& c : contacts.ball_ball) {
    const Vec3& x1 = g.position[c.grain1];
    const Vec3& x2 = g.position[c.grain2];
    if (chosen(c.point)) {
      const Vec3 branch = x2 - x1;
      add_outer(s.contact, c.force, branch);
      s.lens += lens_volume(g.radius[c.grain1], g.radius[c.grain2], norm(branch));
      ++s.contacts;
    }
    // −F_c acts on piece 1, F_c on piece 2.
    if (selected[c.grain1]) add_outer(s.particle, c.point - x1, c.force, 1.0);
    if (selected[c.grain2]) add_outer(s.particle, c.point - x2, c.force, -1.0);
  }
  for (const WallContact& c : contacts.ball_wall)  // −F_c acts on the grain
    if (selected[c.grain]) add_outer(s.particle, c.point - g.position[c.grain], c.force, 1.0);
  return s;
}

}  // namespace

SphereMeasurement measure_sphere(const GrainState& grains, const ContactList& contacts, const MeasurementSphere& s) {
  if (!(s.radius > 0.0) || !std::isfinite(s.radius))
    throw InputError("measure_sphere: radius " + std::to_string(s.radius) + " m, allowed range (0, inf)");
  check_grains(grains, "measure_sphere");
  check_contacts(grains, contacts, "measure_sphere");
  SphereMeasurement m;
  m.volume = sphere_volume(s.radius);
  const std::uint32_t n = grains.size();
  std::vector<char> inside(n, 0);
  double cut_volume = 0.0, inside_volume = 0.0;
  for (std::uint32_t k = 0; k < n; ++k) {
    const double d = norm(grains.position[k] - s.centre);
    cut_volume += sphere_intersection_volume(grains.radius[k], s.radius, d);
    if (d < s.radius) {
      inside[k] = 1;
      inside_volume += sphere_volume(grains.radius[k]);
      ++m.grains;
    }
  }
  const double r2 = s.radius * s.radius;
  const StressSums sums =
      stress_sums(grains, contacts, inside, [&](const Vec3& x) { return norm2(x - s.centre) < r2; });
  m.contacts = sums.contacts;
  m.solid_volume = cut_volume - sums.lens;
  m.porosity = 1.0 - m.solid_volume / m.volume;
  m.coordination = coordination_numbers(n, contacts, inside);
  m.stress.contact = symmetric_part(scaled(sums.contact, 1.0 / m.volume));
  if (inside_volume > 0.0)
    m.stress.particle = symmetric_part(scaled(sums.particle, (1.0 - m.porosity) / inside_volume));
  return m;
}

StressForms specimen_stress(const GrainState& grains, const ContactList& contacts, double specimen_volume) {
  if (!(specimen_volume > 0.0) || !std::isfinite(specimen_volume))
    throw InputError("specimen_stress: specimen volume " + std::to_string(specimen_volume) +
                     " m³, allowed range (0, inf)");
  check_grains(grains, "specimen_stress");
  check_contacts(grains, contacts, "specimen_stress");
  const std::vector<char> all(grains.size(), 1);
  double solid = 0.0;
  for (double r : grains.radius) solid += sphere_volume(r);
  const StressSums sums = stress_sums(grains, contacts, all, [](const Vec3&) { return true; });
  StressForms f;
  f.contact = symmetric_part(scaled(sums.contact, 1.0 / specimen_volume));
  if (solid > 0.0) {
    const double porosity = 1.0 - (solid - sums.lens) / specimen_volume;
    f.particle = symmetric_part(scaled(sums.particle, (1.0 - porosity) / solid));
  }
  return f;
}

GradientFit fit_linear_field(const std::vector<Vec3>& points, const std::vector<Vec3>& values) {
  if (points.size() != values.size())
    throw InputError("fit_linear_field: " + std::to_string(points.size()) + " points but " +
                     std::to_string(values.size()) + " values");
  GradientFit f;
  f.points = static_cast<std::uint32_t>(points.size());
  if (points.empty()) return f;
  const double inv = 1.0 / static_cast<double>(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    f.mean_position += points[k];
    f.mean_value += values[k];
  }
  f.mean_position = inv * f.mean_position;
  f.mean_value = inv * f.mean_value;
  if (points.size() < 4) return f;
  Tensor3 a, b;  // a = Σ ũ ⊗ x̃, b = Σ x̃ ⊗ x̃
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Vec3 x = points[k] - f.mean_position, u = values[k] - f.mean_value;
    add_outer(a, u, x);
    add_outer(b, x, x);
  }
  Eigen::Matrix3d bm, am;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      bm(i, j) = b(i, j);
      am(i, j) = a(i, j);
    }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(bm, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
  if (!(lambda(0) > 1e-12 * lambda(2))) return f;    // points (nearly) on one plane: α undetermined
  const Eigen::Matrix3d alpha_t = bm.llt().solve(am.transpose());  // b αᵀ = aᵀ (b symmetric)
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) f.gradient(i, j) = alpha_t(j, i);
  f.strain = symmetric_part(f.gradient);
  f.spin = antisymmetric_part(f.gradient);
  f.valid = true;
  return f;
}

GradientFit velocity_gradient(const GrainState& grains, const MeasurementSphere& s) {
  if (!(s.radius > 0.0) || !std::isfinite(s.radius))
    throw InputError("velocity_gradient: radius " + std::to_string(s.radius) + " m, allowed range (0, inf)");
  if (grains.velocity.size() != grains.position.size())
    throw InputError("velocity_gradient: grain state has " + std::to_string(grains.position.size()) +
                     " positions but " + std::to_string(grains.velocity.size()) + " velocities");
  std::vector<Vec3> x, v;
  const double r2 = s.radius * s.radius;
  for (std::uint32_t k = 0; k < grains.size(); ++k)
    if (norm2(grains.position[k] - s.centre) < r2) {
      x.push_back(grains.position[k]);
      v.push_back(grains.velocity[k]);
    }
  return fit_linear_field(x, v);
}

GradientFit displacement_gradient(const GrainState& before, const GrainState& after, const MeasurementSphere& s) {
  if (!(s.radius > 0.0) || !std::isfinite(s.radius))
    throw InputError("displacement_gradient: radius " + std::to_string(s.radius) + " m, allowed range (0, inf)");
  if (before.size() != after.size())
    throw InputError("displacement_gradient: the two states hold " + std::to_string(before.size()) + " and " +
                     std::to_string(after.size()) + " grains");
  std::vector<Vec3> x, u;
  const double r2 = s.radius * s.radius;
  for (std::uint32_t k = 0; k < before.size(); ++k)
    if (norm2(before.position[k] - s.centre) < r2) {
      x.push_back(before.position[k]);
      u.push_back(after.position[k] - before.position[k]);
    }
  return fit_linear_field(x, u);
}

}  // namespace grainlab
