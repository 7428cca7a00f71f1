// Diagnostics against closed forms: lens volume, void ratio, coordination numbers of a known contact set.
#include <cmath>

#include "runtime/diagnostics.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

TEST_CASE("lens volume of two overlapping spheres matches the spherical-cap formula", "[diagnostics]") {
  // Equal spheres R at distance d: two caps of height h = R − d/2, each π h² (3R − h)/3.
  const double R = 1e-3, d = 1.8e-3, h = R - 0.5 * d;
  const double caps = 2.0 * kPi * h * h * (3.0 * R - h) / 3.0;
  REQUIRE(lens_volume(R, R, d) == Approx(caps).epsilon(1e-12));
  // Unequal spheres: cap heights from the radical plane.
  const double r1 = 1e-3, r2 = 0.5e-3, dd = 1.3e-3;
  const double a = (dd * dd + r1 * r1 - r2 * r2) / (2.0 * dd);  // distance from centre 1 to the radical plane
  const double h1 = r1 - a, h2 = r2 - (dd - a);
  const double expected = kPi * h1 * h1 * (3 * r1 - h1) / 3.0 + kPi * h2 * h2 * (3 * r2 - h2) / 3.0;
  REQUIRE(lens_volume(r1, r2, dd) == Approx(expected).epsilon(1e-12));
  REQUIRE(lens_volume(r1, r2, r1 + r2 + 1e-9) == 0.0);
}

TEST_CASE("void ratio of a box", "[diagnostics]") {
  REQUIRE(void_ratio(1.0, 0.6) == Approx(0.4 / 0.6));
}

TEST_CASE("coordination numbers of a chain of touching balls", "[diagnostics]") {
  // Five equal balls in a line, each overlapping its neighbours: C = 4 ball–ball contacts,
  // N0 = 0, N1 = 2 (the ends) → Z = 8/5, Z_m = (8 − 2)/(5 − 2) = 2, C/N = 0.8.
  ParticleStore store;
  const double R = 1e-3;
  for (int k = 0; k < 5; ++k) store.add({k * 1.99e-3, 0.0, 0.0}, R, 2650.0);
  MaterialTable mat;
  MaterialPair m;
  m.kn = 1e5;
  m.ks = 2e4;
  mat.ball_ball = {m};
  mat.ball_wall = {m};
  SimulationSettings s;
  s.timestep = 1e-8;
  s.skin = 1e-4;
  s.local_damping = 0.7;
  Simulation sim(std::move(store), mat, s);
  sim.run(1);  // run() writes the contact records of its last step, which diagnostics read
  const Diagnostics d = compute_diagnostics(sim);
  REQUIRE(d.ball_contacts == 4);
  REQUIRE(d.balls_without_contact == 0);
  REQUIRE(d.balls_with_one_contact == 2);
  REQUIRE(d.coordination == Approx(1.6));
  REQUIRE(d.mechanical_coordination == Approx(2.0));
  REQUIRE(d.contacts_per_particle == Approx(0.8));
  REQUIRE(d.max_overlap_ratio == Approx(0.01e-3 / R).epsilon(1e-6));
  REQUIRE(d.solid_volume == Approx(5 * 4.0 / 3.0 * kPi * R * R * R));
}
