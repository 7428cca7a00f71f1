// Micro-mechanical analyses (docs/physics.md §7) against closed forms: partial volumes, stress of a hand-built
// contact set and of an equilibrated packing against its wall stress, exact gradient fits, principal angles of
// rotated tensors, coordination numbers, zone slices, fabric, particle columns and force chains.
#include <cmath>
#include <vector>

#include "protocols/genesis.hpp"
#include "runtime/analysis/columns.hpp"
#include "runtime/analysis/coordination.hpp"
#include "runtime/analysis/fabric.hpp"
#include "runtime/analysis/force_chains.hpp"
#include "runtime/analysis/measurement_sphere.hpp"
#include "runtime/analysis/principal.hpp"
#include "runtime/analysis/zones.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/simulation.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

namespace {

constexpr double kDeg = kPi / 180.0;

double ball_volume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }
double cap_volume(double r, double h) { return kPi * h * h * (3.0 * r - h) / 3.0; }

double uniform(std::uint64_t stream, std::uint64_t index) {
  return counter_uniform(11, kPurposePosition, stream, index);
}

BallContact contact(const GrainState& g, std::uint32_t a, std::uint32_t b, double normal_force, Vec3 shear = {}) {
  BallContact c;
  c.grain1 = a;
  c.grain2 = b;
  const Vec3 d = g.position[b] - g.position[a];
  const double dist = norm(d);
  c.normal = (1.0 / dist) * d;
  c.overlap = g.radius[a] + g.radius[b] - dist;
  c.point = g.position[a] + (g.radius[a] - 0.5 * c.overlap) * c.normal;
  c.force = normal_force * c.normal + shear;
  return c;
}

/// Compression-positive x–z tensor with major value s1 along (sin θ, 0, cos θ), minor s3 across, s2 along y.
Tensor3 rotated_xz(double s1, double s2, double s3, double theta) {
  const Vec3 d{std::sin(theta), 0.0, std::cos(theta)}, e{std::cos(theta), 0.0, -std::sin(theta)};
  Tensor3 t;
  add_outer(t, d, d, s1);
  add_outer(t, e, e, s3);
  add_outer(t, Vec3{0, 1, 0}, Vec3{0, 1, 0}, s2);
  return t;
}

}  // namespace

// ---------------------------------------------------------------- measurement sphere: volumes

TEST_CASE("sphere intersection volume: cap formula, containment and separation limits, Monte Carlo", "[analysis]") {
  const double r1 = 1.0e-3, r2 = 0.6e-3;
  for (double d : {0.5e-3, 0.9e-3, 1.2e-3, 1.5e-3}) {
    const double a = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);  // radical plane from centre 1
    const double expected = cap_volume(r1, r1 - a) + cap_volume(r2, r2 - (d - a));
    REQUIRE(sphere_intersection_volume(r1, r2, d) == Approx(expected).epsilon(1e-12));
    REQUIRE(sphere_intersection_volume(r2, r1, d) == Approx(expected).epsilon(1e-12));
  }
  // containment (d ≤ |r1 − r2|) and separation (d ≥ r1 + r2), continuous at both ends
  REQUIRE(sphere_intersection_volume(r1, r2, 0.0) == Approx(ball_volume(r2)).epsilon(1e-14));
  REQUIRE(sphere_intersection_volume(r1, r2, 0.3e-3) == Approx(ball_volume(r2)).epsilon(1e-14));
  REQUIRE(sphere_intersection_volume(r1, r2, 0.4e-3 * (1.0 + 1e-9)) == Approx(ball_volume(r2)).epsilon(1e-7));
  REQUIRE(sphere_intersection_volume(r1, r2, 1.6e-3) == 0.0);
  REQUIRE(sphere_intersection_volume(r1, r2, 1.6e-3 * (1.0 - 1e-6)) < 1e-10 * ball_volume(r2));  // ∝ gap²
  // Monte Carlo over the small sphere's bounding box: 2e5 points, 3 σ ≈ 1 %
  const double d = 1.1e-3;
  const int samples = 200000;
  int hits = 0;
  for (int k = 0; k < samples; ++k) {
    const Vec3 p{d + r2 * (2.0 * uniform(0, k) - 1.0), r2 * (2.0 * uniform(1, k) - 1.0), r2 * (2.0 * uniform(2, k) - 1.0)};
    if (norm2(p) < r1 * r1 && norm2(p - Vec3{d, 0, 0}) < r2 * r2) ++hits;
  }
  const double mc = 8.0 * r2 * r2 * r2 * hits / samples;
  REQUIRE(sphere_intersection_volume(r1, r2, d) == Approx(mc).epsilon(0.01));
}

TEST_CASE("measurement sphere porosity: one grain inside, one grain cut, lens subtracted", "[analysis]") {
  const double R = 2e-3, r = 0.3e-3;
  GrainState g;
  g.position = {{0.1e-3, -0.2e-3, 0.3e-3}};
  g.radius = {r};
  const MeasurementSphere s{{0, 0, 0}, R};
  SphereMeasurement m = measure_sphere(g, ContactList{}, s);
  REQUIRE(m.grains == 1);
  REQUIRE(m.porosity == Approx(1.0 - ball_volume(r) / ball_volume(R)).epsilon(1e-14));
  // a grain whose centre lies on the sphere's surface: outside (strict), half-ish of it counts as solid
  g.position.push_back({R, 0, 0});
  g.radius.push_back(r);
  m = measure_sphere(g, ContactList{}, s);
  REQUIRE(m.grains == 1);
  const double cut = sphere_intersection_volume(r, R, R);
  REQUIRE(cut > 0.45 * ball_volume(r));
  REQUIRE(cut < 0.5 * ball_volume(r));
  REQUIRE(m.solid_volume == Approx(ball_volume(r) + cut).epsilon(1e-14));
  // two overlapping grains inside: their lens is subtracted once
  GrainState pair;
  pair.position = {{0, 0, -0.29e-3}, {0, 0, 0.29e-3}};
  pair.radius = {r, r};
  ContactList cl;
  cl.ball_ball.push_back(contact(pair, 0, 1, 1.0));
  m = measure_sphere(pair, cl, s);
  REQUIRE(m.solid_volume == Approx(2 * ball_volume(r) - lens_volume(r, r, 0.58e-3)).epsilon(1e-14));
  REQUIRE_THROWS_AS(measure_sphere(pair, cl, MeasurementSphere{{0, 0, 0}, 0.0}), InputError);
}

// ---------------------------------------------------------------- measurement sphere: stress

TEST_CASE("stress forms of a loaded pair and a grain on a wall: compression positive, exact factors", "[analysis]") {
  // Two grains pressed together along z by F, and the top one pressed on a wall above it by F.
  const double r = 0.5e-3, F = 2.0;
  GrainState g;
  g.position = {{0, 0, -0.499e-3}, {0, 0, 0.499e-3}};
  g.radius = {r, r};
  ContactList cl;
  cl.ball_ball.push_back(contact(g, 0, 1, F, Vec3{0.3, 0, 0}));
  WallContact w;
  w.grain = 1;
  w.point = {0, 0, 0.499e-3 + r - 1e-6};
  w.force = {0, 0, F};  // on the wall: pushed up
  cl.ball_wall.push_back(w);
  const MeasurementSphere s{{0, 0, 0}, 3e-3};
  const SphereMeasurement m = measure_sphere(g, cl, s);
  const double L = 0.998e-3, V = ball_volume(3e-3);
  // contact form: F_c ⊗ L_c / V; zz = F L / V > 0 (compression), xz = ½ (0.3 L)/V
  REQUIRE(m.contacts == 1);
  REQUIRE(m.stress.contact(2, 2) == Approx(F * L / V).epsilon(1e-12));
  REQUIRE(m.stress.contact(0, 2) == Approx(0.5 * 0.3 * L / V).epsilon(1e-12));
  REQUIRE(m.stress.contact(2, 0) == m.stress.contact(0, 2));
  REQUIRE(m.stress.contact(0, 0) == 0.0);
  // particle form: both ends of the pair give L ⊗ F, the wall contact (x_c − x_p) ⊗ F_w, times (1 − n)/Σ V_p
  const double scale = (1.0 - m.porosity) / (2.0 * ball_volume(r));
  REQUIRE(m.stress.particle(2, 2) == Approx(scale * (F * L + F * (r - 1e-6))).epsilon(1e-12));
  REQUIRE(m.stress.particle(0, 2) == Approx(scale * 0.5 * 0.3 * L).epsilon(1e-12));
  REQUIRE(m.coordination.coordination_with_walls == Approx(1.5));
  // whole-specimen form with an explicit volume
  const StressForms sp = specimen_stress(g, cl, 1e-8);
  REQUIRE(sp.contact(2, 2) == Approx(F * L / 1e-8).epsilon(1e-12));
}

TEST_CASE("stress of a compressed cubic lattice in a measurement sphere equals its wall stress", "[analysis]") {
  // 8³ equal balls on a simple cubic lattice of spacing a = 2R − δ between six planes with overlap δ/2 and
  // twice the ball–ball stiffness: every contact carries F = kn δ, in equilibrium, σ = F/a² on every wall.
  const int n = 8;
  const double R = 0.15e-3, delta = 1e-6, a = 2 * R - delta, kn = 1e5;
  ParticleStore ps;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) ps.add({(i - 0.5 * (n - 1)) * a, (j - 0.5 * (n - 1)) * a, (k - 0.5 * (n - 1)) * a}, R, 2650.0);
  MaterialTable mat;
  MaterialPair bb, bw;
  bb.kn = bb.ks = kn;
  bw.kn = bw.ks = 2 * kn;
  mat.ball_ball = {bb};
  mat.ball_wall = {bw};
  SimulationSettings settings;
  settings.timestep = 1e-8;
  settings.skin = 0.1 * R;
  Simulation sim(std::move(ps), mat, settings);
  const double h = 0.5 * (n - 1) * a + R - 0.5 * delta;
  for (int axis = 0; axis < 3; ++axis)
    for (double side : {-1.0, 1.0}) {
      Vec3 point, normal;
      (axis == 0 ? point.x : axis == 1 ? point.y : point.z) = side * h;
      (axis == 0 ? normal.x : axis == 1 ? normal.y : normal.z) = -side;
      sim.add_plane(point, normal);
    }
  sim.run(1);  // run() writes the contact records its last step; contact_list reads them
  const double sigma = kn * delta / (a * a);
  for (std::uint32_t w = 0; w < 6; ++w) REQUIRE(norm(sim.wall_load(w).force) / (n * a * n * a) == Approx(sigma).epsilon(1e-9));
  const GrainState g = grain_state(sim);
  const ContactList cl = contact_list(sim);
  REQUIRE(cl.ball_ball.size() == 3u * n * n * (n - 1));
  REQUIRE(cl.ball_wall.size() == 6u * n * n);
  // the adapters: contact points halfway between the centres, F_n = kn δ, grains named by id
  for (const BallContact& c : cl.ball_ball) {
    REQUIRE(c.normal_force() == Approx(kn * delta).epsilon(1e-9));
    REQUIRE(norm(c.point - 0.5 * (g.position[c.grain1] + g.position[c.grain2])) < 1e-12 * a);
  }
  // one sphere of radius 3a at the centre: lattice granularity of the contact count is a few percent
  const SphereMeasurement m = measure_sphere(g, cl, MeasurementSphere{{0, 0, 0}, 3 * a});
  for (int i = 0; i < 3; ++i) {
    REQUIRE(m.stress.contact(i, i) == Approx(sigma).epsilon(0.03));
    REQUIRE(m.stress.particle(i, i) == Approx(sigma).epsilon(0.03));
    REQUIRE(m.stress.contact(i, (i + 1) % 3) == 0.0);
  }
  // averaged over 4³ centres across one lattice cell the granularity averages out
  double pc = 0.0, pp = 0.0;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) {
        const SphereMeasurement s = measure_sphere(g, cl, MeasurementSphere{{(i + 0.5) * a / 4, (j + 0.5) * a / 4, (k + 0.5) * a / 4}, 2.5 * a});
        pc += trace(s.stress.contact) / (3.0 * 64);
        pp += trace(s.stress.particle) / (3.0 * 64);
      }
  REQUIRE(pc == Approx(sigma).epsilon(0.015));
  REQUIRE(pp == Approx(sigma).epsilon(0.002));
  // whole specimen: the particle form with the wall contacts is the wall stress (lens volumes aside)
  const StressForms whole = specimen_stress(g, cl, std::pow(n * a, 3));
  for (int i = 0; i < 3; ++i) REQUIRE(whole.particle(i, i) == Approx(sigma).epsilon(1e-3));
}

TEST_CASE("stress of an equilibrated isotropic packing agrees with its wall stress", "[analysis]") {
  CubeGenesisSpec spec;
  for (int k = 0; k < 400; ++k) spec.diameters.push_back(0.25e-3 + 0.1e-3 * counter_uniform(7, kPurposeDiameter, 0, k));
  spec.packing_friction = 0.1;
  spec.confining_stress = 100e3;
  spec.ball_ball.emod = 700e6;
  spec.ball_ball.kratio = 5.0;
  spec.ball_ball.friction = 0.42;
  spec.ball_ball.rolling_friction = 0.36;
  spec.ball_wall.emod = 700e6;
  spec.ball_wall.kratio = 5.0;
  spec.seed = 3;
  spec.max_steps_per_stage = 300000;
  const GenesisResult r = build_cube_specimen(spec);
  REQUIRE(r.ok);
  const GrainState g = grain_state(*r.simulation);
  const ContactList cl = contact_list(*r.simulation);
  const double volume = r.edge[0] * r.edge[1] * r.edge[2];
  // whole specimen, particle form with wall contacts: equals the wall stress up to the unbalanced force
  const StressForms whole = specimen_stress(g, cl, volume);
  for (int a = 0; a < 3; ++a) {
    INFO("axis " << a << ": wall " << r.wall_stress[a] << " Pa, particle form " << whole.particle(a, a) << " Pa");
    CHECK(whole.particle(a, a) == Approx(r.wall_stress[a]).epsilon(0.01));
  }
  // a measurement sphere at the centre, radius 0.35 of the edge (≈ 80 grains)
  Vec3 centre;
  for (const Vec3& x : g.position) centre += x;
  centre = (1.0 / g.size()) * centre;
  const SphereMeasurement m = measure_sphere(g, cl, MeasurementSphere{centre, 0.35 * r.edge[0]});
  // At 7 grains across, the core of a cube packed against frictionless walls carries more than the mean
  // (the wall-adjacent layer is looser and softer); the two forms agree, the wall stress is a loose bound.
  // Their scatter over seeds 1–10 (two timestep rules, ≈ 80 grains in the sphere): contact / particle form
  // 0.954–1.058, contact form / wall stress 0.88–1.32. Tolerances 8 % and 40 %: a sign error (negative) or a
  // factor of two still fails.
  const double p = r.mean_stress;
  const double p_contact = trace(m.stress.contact) / 3.0, p_particle = trace(m.stress.particle) / 3.0;
  INFO("grains " << m.grains << ", n = " << m.porosity << ", p_wall = " << p << ", p_contact = " << p_contact
                 << ", p_particle = " << p_particle);
  CHECK(m.grains > 50);
  CHECK(p_contact == Approx(p_particle).epsilon(0.08));
  CHECK(p_contact == Approx(p).epsilon(0.4));
  CHECK(p_particle == Approx(p).epsilon(0.4));
  for (int a = 0; a < 3; ++a) CHECK(std::fabs(m.stress.contact(a, (a + 1) % 3)) < 0.15 * p);
  CHECK(m.porosity > 0.3);
  CHECK(m.porosity < 0.45);
  // the region's coordination numbers use the same shared formula as the diagnostics
  const CoordinationNumbers all = coordination_numbers(g.size(), cl);
  const Diagnostics d = compute_diagnostics(*r.simulation);
  CHECK(all.coordination == Approx(d.coordination).epsilon(1e-14));
  CHECK(all.coordination_with_walls == Approx(d.coordination_with_walls).epsilon(1e-14));
  CHECK(all.mechanical_coordination == Approx(d.mechanical_coordination).epsilon(1e-14));
  CHECK(m.coordination.coordination > 3.0);
}

// ---------------------------------------------------------------- best-fit gradients

TEST_CASE("best-fit velocity and displacement gradients are exact for an affine field with rotation", "[analysis]") {
  Tensor3 L;  // stretching + spin, 1/s
  const double l[9] = {0.3, -0.7, 0.2, 1.1, -0.4, 0.5, -0.9, 0.6, 0.8};
  for (int k = 0; k < 9; ++k) L.m[k] = l[k];
  const Vec3 v0{1e-3, -2e-3, 0.5e-3};
  GrainState g;
  for (int k = 0; k < 300; ++k) {
    const Vec3 x{4e-3 * uniform(3, k) - 2e-3, 4e-3 * uniform(4, k) - 2e-3, 4e-3 * uniform(5, k) - 2e-3};
    Vec3 v = v0;
    for (int i = 0; i < 3; ++i) {
      const double vi = L(i, 0) * x.x + L(i, 1) * x.y + L(i, 2) * x.z;
      (i == 0 ? v.x : i == 1 ? v.y : v.z) += vi;
    }
    g.position.push_back(x);
    g.velocity.push_back(v);
    g.radius.push_back(0.1e-3);
  }
  const MeasurementSphere s{{0.1e-3, 0, 0}, 1.8e-3};
  const GradientFit f = velocity_gradient(g, s);
  REQUIRE(f.valid);
  REQUIRE(f.points > 100);
  REQUIRE(f.points < 300);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      REQUIRE(f.gradient(i, j) == Approx(L(i, j)).epsilon(1e-12));
      REQUIRE(f.strain(i, j) == Approx(0.5 * (L(i, j) + L(j, i))).epsilon(1e-12));
      REQUIRE(f.spin(i, j) == Approx(0.5 * (L(i, j) - L(j, i))).margin(1e-12));
      REQUIRE(f.strain_compression()(i, j) == -f.strain(i, j));
    }
  // displacement increments: x_after = x_before + Δt v, so α = Δt L
  const double dt = 1e-3;
  GrainState after = g;
  for (std::uint32_t k = 0; k < g.size(); ++k) after.position[k] = g.position[k] + dt * g.velocity[k];
  const GradientFit u = displacement_gradient(g, after, s);
  REQUIRE(u.points == f.points);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) REQUIRE(u.gradient(i, j) == Approx(dt * L(i, j)).epsilon(1e-9));
  // coplanar points cannot determine α
  const GradientFit flat = fit_linear_field({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {2, 1, 0}},
                                            {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {2, 1, 0}});
  REQUIRE_FALSE(flat.valid);
  REQUIRE_THROWS_AS(fit_linear_field({{0, 0, 0}}, {}), InputError);
}

// ---------------------------------------------------------------- principal directions

TEST_CASE("principal angle of rotated tensors in the x-z plane, from z towards +x", "[analysis]") {
  for (double deg : {-89.0, -60.0, -45.0, -10.0, 0.0, 20.0, 45.0, 70.0, 90.0}) {
    const Tensor3 t = rotated_xz(300e3, 150e3, 100e3, deg * kDeg);
    INFO("theta = " << deg);
    REQUIRE(major_principal_angle_xz(t) == Approx(deg * kDeg).margin(1e-12));
    REQUIRE(major_principal_angle_xz_3d(t) == Approx(deg * kDeg).margin(1e-9));
  }
  // a direction is an axis: −90° is reported as +90°
  REQUIRE(major_principal_angle_xz(rotated_xz(2, 1, 1, -90.0 * kDeg)) == Approx(90.0 * kDeg));
  REQUIRE(wrap_axis_angle(160.0 * kDeg) == Approx(-20.0 * kDeg));
  REQUIRE(wrap_axis_angle(-100.0 * kDeg) == Approx(80.0 * kDeg));
  REQUIRE(wrap_axis_angle(-90.0 * kDeg) == Approx(90.0 * kDeg));
  REQUIRE(non_coaxiality_xz(rotated_xz(3, 2, 1, 80.0 * kDeg), rotated_xz(3, 2, 1, -80.0 * kDeg)) ==
          Approx(-20.0 * kDeg));
}

TEST_CASE("simple shear with the bottom moving +x: strain direction +45 deg, non-coaxiality 45 deg at K0", "[analysis]") {
  // v_x = V (1 − z/H): α_xz = −V/H; ε̇c = −sym(α) has xz = +V/(2H) > 0, so θ_ε = +45° (docs/physics.md §7.3)
  const double V = 1e-3, H = 20e-3;
  GrainState g;
  for (int k = 0; k < 200; ++k) {
    const Vec3 x{10e-3 * uniform(6, k), 10e-3 * uniform(7, k), H * uniform(8, k)};
    g.position.push_back(x);
    g.velocity.push_back({V * (1.0 - x.z / H), 0.0, 0.0});
    g.radius.push_back(0.1e-3);
  }
  const GradientFit f = velocity_gradient(g, MeasurementSphere{{5e-3, 5e-3, 10e-3}, 5e-3});
  REQUIRE(f.valid);
  REQUIRE(f.strain_compression()(0, 2) == Approx(V / (2.0 * H)).epsilon(1e-10));
  REQUIRE(major_principal_angle_xz(f.strain_compression()) == Approx(45.0 * kDeg).epsilon(1e-10));
  Tensor3 k0;  // σ_zz major, no shear
  k0(0, 0) = k0(1, 1) = 100e3;
  k0(2, 2) = 200e3;
  REQUIRE(non_coaxiality_xz(k0, f.strain_compression()) == Approx(-45.0 * kDeg).epsilon(1e-10));
}

// ---------------------------------------------------------------- coordination numbers

TEST_CASE("coordination numbers of a hand-built contact list, whole and selected", "[analysis]") {
  // contacts 0–1, 1–2, 2–3, 1–3; grain 4 has none; wall contacts on grains 0 and 4
  GrainState g;
  ContactList cl;
  for (auto ab : {std::pair<int, int>{0, 1}, {1, 2}, {2, 3}, {1, 3}}) {
    BallContact c;
    c.grain1 = ab.first;
    c.grain2 = ab.second;
    cl.ball_ball.push_back(c);
  }
  WallContact w0, w4;
  w0.grain = 0;
  w4.grain = 4;
  cl.ball_wall = {w0, w4};
  const CoordinationNumbers z = coordination_numbers(5, cl);
  REQUIRE(z.ball_contact_ends == 8);
  REQUIRE(z.without_contact == 1);
  REQUIRE(z.with_one_contact == 1);
  REQUIRE(z.coordination == Approx(8.0 / 5.0));
  REQUIRE(z.coordination_with_walls == Approx(10.0 / 5.0));
  REQUIRE(z.mechanical_coordination == Approx(7.0 / 3.0));
  REQUIRE(z.contacts_per_grain == Approx(4.0 / 5.0));
  // grains 1 and 2 only: 3 + 2 contact ends
  const CoordinationNumbers s = coordination_numbers(5, cl, {0, 1, 1, 0, 0});
  REQUIRE(s.grains == 2);
  REQUIRE(s.coordination == Approx(2.5));
  REQUIRE(s.mechanical_coordination == Approx(2.5));
  REQUIRE_THROWS_AS(coordination_numbers(3, cl), InputError);
  REQUIRE_THROWS_AS(coordination_numbers(5, cl, {1, 1}), InputError);
}

// ---------------------------------------------------------------- zone void ratio

TEST_CASE("zone void ratio: slices of one sphere are its caps; zone solids add up to the total", "[analysis]") {
  const double r = 1e-3;
  REQUIRE(sphere_slab_volume(0.0, r, -2e-3, 0.0) == Approx(0.5 * ball_volume(r)).epsilon(1e-14));
  REQUIRE(sphere_slab_volume(0.0, r, 0.4e-3, 5e-3) == Approx(cap_volume(r, 0.6e-3)).epsilon(1e-13));
  REQUIRE(sphere_slab_volume(0.0, r, -5e-3, 0.4e-3) == Approx(ball_volume(r) - cap_volume(r, 0.6e-3)).epsilon(1e-13));
  REQUIRE(sphere_slab_volume(0.0, r, 1e-3, 2e-3) == 0.0);
  // one sphere at z = 0.4 mm in three zones of 1 mm from −1 mm: cut by the planes z = 0 and z = 1 mm
  GrainState one;
  one.position = {{0, 0, 0.4e-3}};
  one.radius = {r};
  const ZoneProfile p1 = zone_void_ratios(one, -1e-3, 2e-3, 3, 5e-3);
  REQUIRE(p1.zones[0].solid_volume == Approx(cap_volume(r, 0.6e-3)).epsilon(1e-12));
  REQUIRE(p1.zones[2].solid_volume == Approx(cap_volume(r, 0.4e-3)).epsilon(1e-12));
  REQUIRE(p1.zones[1].zone_volume == Approx(kPi * 25e-6 * 1e-3).epsilon(1e-14));
  // many grains: zone solids add up; e of each zone and its normalisation
  GrainState g;
  const double H = 20e-3, R = 8e-3;
  for (int k = 0; k < 2000; ++k) {
    const double rk = 0.15e-3 + 0.2e-3 * uniform(9, k);
    const double phi = 2 * kPi * uniform(10, k), rho = (R - rk) * std::sqrt(uniform(11, k));
    g.position.push_back({rho * std::cos(phi), rho * std::sin(phi), rk + (H - 2 * rk) * uniform(12, k)});
    g.radius.push_back(rk);
  }
  const ZoneProfile p = zone_void_ratios(g, 0.0, H, 6, R);
  double solid = 0.0, total = 0.0;
  for (double rk : g.radius) total += ball_volume(rk);
  for (const ZoneVoidRatio& z : p.zones) {
    solid += z.solid_volume;
    REQUIRE(z.void_ratio == Approx((z.zone_volume - z.solid_volume) / z.solid_volume).epsilon(1e-14));
    REQUIRE(z.normalised_void_ratio == Approx(z.void_ratio / p.void_ratio).epsilon(1e-14));
  }
  REQUIRE(solid == Approx(total).epsilon(1e-12));
  REQUIRE(p.total_solid_volume == Approx(total).epsilon(1e-14));
  REQUIRE(p.void_ratio == Approx((kPi * R * R * H - total) / total).epsilon(1e-14));
  REQUIRE(p.zones.back().z_top == H);
  REQUIRE_THROWS_AS(zone_void_ratios(g, 0.0, H, 0, R), InputError);
  REQUIRE_THROWS_AS(zone_void_ratios(g, H, 0.0, 6, R), InputError);
  REQUIRE_THROWS_AS(zone_void_ratios(g, 0.0, H, 6, -R), InputError);
}

// ---------------------------------------------------------------- fabric and rose

TEST_CASE("fabric tensor: isotropic normals give I/3, aligned normals diag(0,0,1), force weighting", "[analysis]") {
  ContactList iso;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {  // Fibonacci sphere: nearly uniform directions
    const double z = 1.0 - (2.0 * k + 1.0) / n, rho = std::sqrt(1.0 - z * z), phi = k * kPi * (3.0 - std::sqrt(5.0));
    BallContact c;
    c.normal = {rho * std::cos(phi), rho * std::sin(phi), z};
    iso.ball_ball.push_back(c);
  }
  const Fabric f = fabric_tensor(iso);
  REQUIRE(f.contacts == n);
  REQUIRE(trace(f.tensor) == Approx(1.0).epsilon(1e-12));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) REQUIRE(f.tensor(i, j) == Approx(i == j ? 1.0 / 3.0 : 0.0).margin(1e-3));
  REQUIRE(f.deviatoric_invariant < 1e-3);

  ContactList up;
  for (int k = 0; k < 5; ++k) {
    BallContact c;
    c.normal = {0, 0, k % 2 ? 1.0 : -1.0};
    up.ball_ball.push_back(c);
  }
  const Fabric a = fabric_tensor(up);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) REQUIRE(a.tensor(i, j) == (i == 2 && j == 2 ? 1.0 : 0.0));
  REQUIRE(a.deviatoric_invariant == Approx(1.0).epsilon(1e-14));

  ContactList two;  // normal x carrying 3 N, normal z carrying 1 N
  BallContact cx, cz;
  cx.normal = {1, 0, 0};
  cx.force = {3, 0, 0};
  cz.normal = {0, 0, 1};
  cz.force = {0.2, 0, 1};
  two.ball_ball = {cx, cz};
  const Fabric w = fabric_tensor(two, FabricWeight::normal_force);
  REQUIRE(w.tensor(0, 0) == Approx(0.75));
  REQUIRE(w.tensor(2, 2) == Approx(0.25));
  REQUIRE(fabric_tensor(two).tensor(0, 0) == Approx(0.5));
}

TEST_CASE("rose histogram of contact normals in the front and top planes", "[analysis]") {
  ContactList cl;
  const int bins = 12, per_bin = 5;
  for (int k = 0; k < bins * per_bin; ++k) {  // uniform in the x–z plane, both senses of each axis
    const double a = (k + 0.5) * kPi / (bins * per_bin) + (k % 2 ? kPi : 0.0);
    BallContact c;
    c.normal = {std::cos(a), 0.0, std::sin(a)};
    cl.ball_ball.push_back(c);
  }
  const RoseHistogram front = rose_histogram(cl, RosePlane::xz, bins);
  REQUIRE(front.bin_width == Approx(kPi / bins));
  for (std::uint64_t c : front.counts) REQUIRE(c == per_bin);
  REQUIRE(front.skipped == 0);
  // the same normals seen from the top: all on the x axis (angle 0 or π), bin 0
  const RoseHistogram top = rose_histogram(cl, RosePlane::xy, bins);
  REQUIRE(top.counts[0] == static_cast<std::uint64_t>(bins * per_bin));
  // a vertical normal: front view bin of 90°, top view skipped
  ContactList vertical;
  BallContact v;
  v.normal = {0, 0, -1};
  vertical.ball_ball.push_back(v);
  REQUIRE(rose_histogram(vertical, RosePlane::xz, 4).counts[2] == 1);
  REQUIRE(rose_histogram(vertical, RosePlane::xy, 4).skipped == 1);
  REQUIRE_THROWS_AS(rose_histogram(cl, RosePlane::xz, 0), InputError);
}

// ---------------------------------------------------------------- particle columns

TEST_CASE("particle columns: affine shear gives a straight column at atan(gamma), a kink is measured", "[analysis]") {
  const double H = 20e-3, d = 0.5e-3, gamma = 0.4;
  GrainState initial;
  for (int k = 0; k < 40; ++k) {
    initial.position.push_back({2e-3 + 0.05e-3 * std::sin(k), 0.05e-3 * std::cos(k), (k + 0.5) * d});
    initial.radius.push_back(0.25e-3);
  }
  initial.position.push_back({5e-3, 0, 1e-3});  // not in the column
  initial.radius.push_back(0.25e-3);
  const ParticleColumns cols = tag_columns(initial, {{2e-3, 0.0}, {-3e-3, 0.0}}, 0.3e-3);
  REQUIRE(cols.grains[0].size() == 40);
  REQUIRE(cols.grains[1].empty());
  GrainState sheared = initial;  // bottom moves +x: u_x = γ (H − z)
  for (Vec3& x : sheared.position) x.x += gamma * (H - x.z);
  const std::vector<Vec3> pos = column_positions(sheared, cols, 0);
  REQUIRE(pos.size() == 40);
  REQUIRE(pos[0].x == Approx(initial.position[0].x + gamma * (H - 0.5 * d)));
  const ColumnShape s = column_displacement_shape(initial, sheared, cols, 0, 4 * d);
  REQUIRE(s.valid);
  REQUIRE(s.shear_angle == Approx(std::atan(gamma)).epsilon(1e-12));
  REQUIRE(s.max_deviation < 1e-15);
  REQUIRE(s.max_local_shear == Approx(gamma).epsilon(1e-10));
  // V-shaped kink: u_x = A |z − H/2| (mid-height localisation): global slope 0, deviation from the mean
  std::vector<double> z, u;
  const double A = 0.3;
  for (int k = 0; k < 40; ++k) {
    z.push_back((k + 0.5) * d);
    u.push_back(A * std::fabs(z.back() - H / 2));
  }
  double mean = 0.0;
  for (double v : u) mean += v / u.size();
  const ColumnShape kink = column_shape(z, u, 4 * d);
  REQUIRE(kink.slope == Approx(0.0).margin(1e-12));
  REQUIRE(kink.max_deviation == Approx(std::max(u.front() - mean, mean - A * 0.25e-3)).epsilon(1e-12));
  REQUIRE(kink.max_local_shear == Approx(A).epsilon(1e-12));
  REQUIRE_THROWS_AS(tag_columns(initial, {}, 1e-3), InputError);
  REQUIRE_THROWS_AS(column_positions(sheared, cols, 2), InputError);
}

// ---------------------------------------------------------------- force chains

TEST_CASE("force chains: segments between centres, strong network above the mean normal force", "[analysis]") {
  GrainState g;
  g.position = {{0, 0, 0}, {0, 0, 0.99e-3}, {0.99e-3, 0, 0}, {0, 0.99e-3, 0}};
  g.radius = {0.5e-3, 0.5e-3, 0.5e-3, 0.5e-3};
  ContactList cl;
  cl.ball_ball = {contact(g, 0, 1, 1.0, {0.3, 0.4, 0}), contact(g, 0, 2, 2.0), contact(g, 0, 3, 6.0)};
  const ForceChains all = force_chains(g, cl);
  REQUIRE(all.contacts == 3);
  REQUIRE(all.mean_normal_force == Approx(3.0));
  REQUIRE(all.segments.size() == 3);
  REQUIRE(all.segments[0].normal_force == Approx(1.0));
  REQUIRE(all.segments[0].shear_force == Approx(0.5));
  REQUIRE(all.segments[0].x2.z == 0.99e-3);
  const ForceChains strong = force_chains(g, cl, ChainSelection::above_mean);
  REQUIRE(strong.segments.size() == 1);
  REQUIRE(strong.segments[0].grain2 == 3);
  REQUIRE(strong.segments[0].normal_force == Approx(6.0));
}
