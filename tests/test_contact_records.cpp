// Ball–ball load sums by slab (kernels/contact_passes.hpp, PairResultView) and the per-contact records that a
// step writes only when asked (Simulation::request_contact_records).
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/integrate.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/phases.hpp"
#include "runtime/simulation.hpp"
#include "tests/test_materials.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

namespace {

constexpr double kR0 = 1e-4;  // m

/// A jittered simple-cubic lattice of `per_axis`³ polydisperse balls (radii 0.85–1.15 R0), spacing 1.9 R0:
/// most neighbours overlap, so every ball has several contacts. Spins and velocities are random, so shear
/// forces and rolling moments are non-zero from the first step. No walls.
Simulation make_lattice(int per_axis, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ParticleStore ps;
  const double a = 1.9 * kR0;
  for (int i = 0; i < per_axis; ++i)
    for (int j = 0; j < per_axis; ++j)
      for (int k = 0; k < per_axis; ++k)
        ps.add({i * a + 0.05 * kR0 * u(rng), j * a + 0.05 * kR0 * u(rng), k * a + 0.05 * kR0 * u(rng)},
               kR0 * (1.0 + 0.15 * u(rng)), 2650.0);
  for (std::uint32_t b = 0; b < ps.size(); ++b) {
    ps.vx[b] = 0.01 * u(rng); ps.vy[b] = 0.01 * u(rng); ps.vz[b] = 0.01 * u(rng);
    ps.wx[b] = 100.0 * u(rng); ps.wy[b] = 100.0 * u(rng); ps.wz[b] = 100.0 * u(rng);
  }
  MaterialTable mt = testing::fixed_stiffness_materials(1e5, 2e4, 0.42, 0.36);
  SimulationSettings s;
  s.timestep = 1e-8;
  s.local_damping = 0.0;
  s.skin = 0.1 * kR0;
  s.reorder_interval = 1;  // cell order from the first build: narrow slabs
  return Simulation(std::move(ps), std::move(mt), s);
}

}  // namespace

TEST_CASE("ball-ball load sums by slab equal the sum of the contact records, over several slabs",
          "[physics][engine]") {
  Simulation sim = make_lattice(16, 3);  // 4,096 balls
  sim.run(3);                            // built, in cell order, with shear and rolling history
  BallBallContacts bc = sim.ball_contacts();  // a copy: one more force pass on it, records on
  const std::uint32_t n = bc.balls();
  REQUIRE(n == 4096u);
  INFO("slab width " << bc.slab_balls << " of " << n << " balls");
  CHECK(bc.slab_balls < n / 3);  // at least four slabs: the lanes of neighbouring slabs are exercised
  const ParticleView p = sim.particles().view();
  compute_ball_ball_forces(p, sim.materials().view(), false, true, bc, sim.timestep());

  // Each pair's span stays within a slab and its neighbour, and some pairs cross a slab boundary.
  std::uint32_t crossing = 0;
  for (std::uint32_t c = 0; c < bc.size(); ++c) {
    const std::uint32_t i = bc.owner[c], j = bc.partner[c];
    REQUIRE(index_distance(i, j) < bc.slab_balls);
    crossing += i / bc.slab_balls != j / bc.slab_balls;
  }
  CHECK(crossing > 100u);

  // Per ball: the force from the lanes against −F_c for owned contacts and +F_c for partner contacts.
  std::vector<Vec3> expected(n);
  double force_scale = 0.0;
  std::uint32_t closed = 0;
  for (std::uint32_t c = 0; c < bc.size(); ++c) {
    const Vec3 f = bc.force_on_partner(c);
    expected[bc.partner[c]] += f;
    expected[bc.owner[c]] -= f;
    force_scale = std::max(force_scale, norm(f));
    closed += bc.active(c);
  }
  CHECK(closed > 2u * n);  // a dense set: ≥ 4 contacts per ball on average
  const BallWallContacts& walls = sim.wall_contacts();
  const BallMeshContacts& meshes = sim.mesh_contacts();
  double worst = 0.0;
  Vec3 angular;                 // Σ x × F + M over all balls: zero for internal loads
  double angular_scale = 0.0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const BodyLoad load = gather_body_load<false>(i, bc.pairs(), bc.partners(), bc.results(), walls.view(),
                                                  walls.results(), meshes.view(), meshes.results());
    worst = std::max(worst, norm(load.force - expected[i]));
    const Vec3 x = position(p, i);
    angular += cross(x, load.force) + load.moment;
    angular_scale = std::max(angular_scale, norm(cross(x, load.force)));
  }
  INFO("worst force difference " << worst << " N, largest contact force " << force_scale << " N");
  CHECK(worst < 1e-12 * force_scale);
  // A lane added twice or lost (say a moment on the partner not summed) leaves a net internal moment.
  INFO("net moment " << norm(angular) << " N m against " << angular_scale);
  CHECK(norm(angular) < 1e-9 * angular_scale);
}

TEST_CASE("contact records are written on request only and do not change the trajectory", "[engine]") {
  Simulation quiet = make_lattice(8, 5), recorded = make_lattice(8, 5);
  CHECK(quiet.contact_records_current());  // before the first step: all zero, current
  for (int s = 0; s < 40; ++s) {
    recorded.request_contact_records();
    recorded.step();
    quiet.step();
    REQUIRE(recorded.contact_records_current());
    REQUIRE_FALSE(quiet.contact_records_current());
  }
  // The records are outputs only: the same state with and without them.
  CHECK(quiet.state_hash() == recorded.state_hash());
  // Reading them when stale is an error that says what to do.
  try {
    compute_diagnostics(quiet);
    FAIL("compute_diagnostics accepted records from an earlier step");
  } catch (const std::logic_error& e) {
    CHECK(std::string(e.what()).find("request_contact_records") != std::string::npos);
  }
  // run() writes them on its last step: the same records as the recorded twin's.
  quiet.run(2);
  recorded.run(2);
  REQUIRE(quiet.contact_records_current());
  CHECK(quiet.ball_contacts().partner_load == recorded.ball_contacts().partner_load);
  const Diagnostics a = compute_diagnostics(quiet), b = compute_diagnostics(recorded);
  CHECK(a.ratio_average == b.ratio_average);
  CHECK(a.ratio_average > 0.0);
  // A request is for the next step only.
  quiet.step();
  CHECK_FALSE(quiet.contact_records_current());
}
