// The automatic timestep (docs/physics.md §2.3): stiffness constraint over the balls' contacts, one contact with an
// equal ball for a ball without contacts, and the kinematic constraint max |v| Δt ≤ skin/4.
#include <algorithm>
#include <cmath>

#include "runtime/simulation.hpp"
#include "tests/test_materials.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

namespace {

constexpr double kRho = 2650.0;
constexpr double kKn = 1e5, kKs = 2e4;  // N/m, fixed stiffnesses

double sphere_mass(double r) { return kRho * 4.0 / 3.0 * kPi * r * r * r; }
double sphere_inertia(double r) { return 0.4 * sphere_mass(r) * r * r; }

/// f_s · min(sqrt(m/max(kn, ks)), sqrt(I/Σ(ks ℓ² + kr))) for a ball of radius r in `contacts` equal contacts
/// with arm ℓ and rolling stiffness kr = ks R̄².
double bound(double r, int contacts, double arm, double rbar) {
  const double k_tran = contacts * std::max(kKn, kKs);
  const double k_rot = contacts * (kKs * arm * arm + kKs * rbar * rbar);
  return 0.8 * std::min(std::sqrt(sphere_mass(r) / k_tran), std::sqrt(sphere_inertia(r) / k_rot));
}

Simulation make_sim(ParticleStore ps, double skin) {
  MaterialTable mt = testing::fixed_stiffness_materials(kKn, kKs, 0.5, 0.1);
  SimulationSettings s;
  s.auto_timestep = true;
  s.skin = skin;
  return Simulation(std::move(ps), std::move(mt), s);
}

}  // namespace

TEST_CASE("automatic timestep: a pressed pair is bounded by its contact, a free ball by one equal contact",
          "[timestep][physics]") {
  const double R = 1e-3, delta = 1e-6;
  SECTION("two equal balls in contact, nothing else") {
    ParticleStore ps;
    ps.add({0.0, 0.0, 0.0}, R, kRho);
    ps.add({2.0 * R - delta, 0.0, 0.0}, R, kRho);
    Simulation sim = make_sim(std::move(ps), 0.1 * R);
    sim.step();  // the first step computes the contacts and updates Δt
    const double expected = bound(R, 1, R - 0.5 * delta, 0.5 * R);
    CHECK(sim.critical_timestep_estimate() == Approx(expected).epsilon(1e-12));
    CHECK(sim.timestep() == Approx(expected).epsilon(1e-12));
  }
  SECTION("a small free ball far away bounds the step as one contact with an equal ball") {
    const double r = 0.25e-3;
    ParticleStore ps;
    ps.add({0.0, 0.0, 0.0}, R, kRho);
    ps.add({2.0 * R - delta, 0.0, 0.0}, R, kRho);
    ps.add({0.0, 20.0 * R, 0.0}, r, kRho);
    Simulation sim = make_sim(std::move(ps), 0.1 * R);
    sim.step();
    const double pair = bound(R, 1, R - 0.5 * delta, 0.5 * R);
    const double free_ball = bound(r, 1, r, 0.5 * r);
    REQUIRE(free_ball < 0.5 * pair);  // the case tells the two rules apart
    CHECK(sim.timestep() == Approx(free_ball).epsilon(1e-12));
    CHECK(sim.single_contact_timestep() == Approx(free_ball).epsilon(1e-12));
  }
}

TEST_CASE("automatic timestep: a fast ball moves at most a quarter of the skin per step", "[timestep][physics]") {
  const double R = 1e-3, skin = 1e-4, v = 10.0;
  ParticleStore ps;
  ps.add({0.0, 0.0, 0.0}, R, kRho);
  ps.add({0.0, 0.0, 50.0 * R}, R, kRho);
  ps.vx[0] = v;
  Simulation sim = make_sim(std::move(ps), skin);
  const double kinematic = 0.25 * skin / v;
  REQUIRE(kinematic < 0.5 * bound(R, 1, R, 0.5 * R));
  CHECK(sim.kinematic_timestep() == Approx(kinematic).epsilon(1e-12));
  CHECK(sim.timestep() == Approx(kinematic).epsilon(1e-12));  // already at set-up
  sim.step();
  CHECK(sim.timestep() == Approx(kinematic).epsilon(1e-12));
  CHECK(sim.particles().x[sim.particles().index_of_id[0]] == Approx(v * kinematic).epsilon(1e-12));
  // once the ball is slow the stiffness bound governs again
  ParticleStore slow;
  slow.add({0.0, 0.0, 0.0}, R, kRho);
  slow.add({0.0, 0.0, 50.0 * R}, R, kRho);
  slow.vx[0] = 1e-3;
  Simulation sim2 = make_sim(std::move(slow), skin);
  sim2.step();
  CHECK(sim2.timestep() == Approx(bound(R, 1, R, 0.5 * R)).epsilon(1e-12));
}
