// Servo control of planar walls (docs/physics.md §4.1–4.2) and the servo stage runner (§4.1, §5.3, §5.5).
//
// The sample: 512 frictional rrlinear balls (R uniform in [0.8, 1.2] mm, kn = 1e5 N/m given directly, so
// Σkn of a wall is exactly its contact count × 1e5 N/m) on an open jittered lattice (porosity ≈ 0.7) in a
// box of six frictionless planes, local damping 0.7, automatic timestep. Three symmetric pair servos
// contract it to an isotropic 100 kPa (porosity ≈ 0.43). Stresses below are recomputed here from the wall
// loads and plane positions (σ_w = −F_w·n_w / (product of the two other box dimensions)), not taken from
// the servo.
#include "tests/test_support.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "runtime/diagnostics.hpp"
#include "runtime/geometry/wall_mesh.hpp"
#include "runtime/servo.hpp"

using namespace grainlab;

namespace {

constexpr double kR0 = 1.0e-3;         // m
constexpr double kSpacing = 2.6 * kR0;  // lattice spacing: no initial contact
constexpr std::uint32_t kPerAxis = 8;   // 512 balls
constexpr double kKn = 1.0e5;           // N/m, ball–ball and ball–wall
constexpr double kVmax = 0.25;          // m/s: ≈ 1e-3 R per step at Δt ≈ 2.5e-6 s
constexpr double kP0 = 1.0e5;           // Pa

const Vec3 kAxes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};

/// The loose sample; `wall_gap` moves every plane outward by that much (m) beyond the lattice box.
Simulation make_loose_box(double wall_gap = 0.0, unsigned seed = 7, double wall_kn = kKn) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ParticleStore store;
  for (std::uint32_t i = 0; i < kPerAxis; ++i)
    for (std::uint32_t j = 0; j < kPerAxis; ++j)
      for (std::uint32_t k = 0; k < kPerAxis; ++k)
        store.add({(i + 0.5) * kSpacing + 0.1 * kR0 * u(rng), (j + 0.5) * kSpacing + 0.1 * kR0 * u(rng),
                   (k + 0.5) * kSpacing + 0.1 * kR0 * u(rng)},
                  kR0 * (1.0 + 0.2 * u(rng)), 2650.0);
  MaterialTable mat;
  MaterialPair bb;
  bb.kn = kKn;
  bb.ks = 2.5e4;
  bb.friction = 0.3;
  bb.rolling_friction = 0.1;
  MaterialPair bw;
  bw.kn = wall_kn;
  bw.ks = 0.25 * wall_kn;
  mat.ball_ball = {bb};
  mat.ball_wall = {bw};
  SimulationSettings set;
  set.auto_timestep = true;
  set.local_damping = 0.7;
  set.skin = 0.2 * kR0;
  Simulation sim(std::move(store), std::move(mat), set);
  const double L = kPerAxis * kSpacing;
  for (const Vec3& a : kAxes) {
    sim.add_plane(-wall_gap * a, a);             // lower face, normal into the box
    sim.add_plane((L + wall_gap) * a, -a);       // upper face
  }
  return sim;
}

ServoSettings servo_settings() {
  ServoSettings s;
  s.max_speed = kVmax;
  return s;
}

/// Box edge along axis a from the plane positions (walls 2a, 2a+1).
double edge(const Simulation& sim, int a) {
  return dot(sim.plane(2 * a + 1).point - sim.plane(2 * a).point, kAxes[a]);
}

/// Compressive stress on wall w, recomputed by hand.
double wall_stress_by_hand(const Simulation& sim, std::uint32_t w) {
  const int a = static_cast<int>(w / 2);
  const double area = edge(sim, (a + 1) % 3) * edge(sim, (a + 2) % 3);
  return -dot(sim.wall_load(w).force, sim.plane(w).normal) / area;
}

ServoStageCriteria packing_criteria() {
  ServoStageCriteria c;
  c.stress_tolerance = 0.01;
  c.ratio_limit = 1.0e-5;
  c.check_interval = 100;
  c.max_steps = 60000;  // converges in ≈ 8000
  return c;
}

struct Consolidated {
  Simulation sim;
  std::vector<PlanarServo> servos;
  ServoStageReport report;
};

/// The loose box contracted to an isotropic kP0 by three pair servos.
Consolidated consolidate() {
  Consolidated c{make_loose_box(), {}, {}};
  const double targets[3] = {kP0, kP0, kP0};
  c.servos = make_box_servos(c.sim, BoxWalls{}, targets, servo_settings());
  c.report = run_servo_stage(c.sim, c.servos, packing_criteria());
  INFO(c.report.message);
  REQUIRE(c.report.converged());
  return c;
}

}  // namespace

TEST_CASE("box helpers: dimensions and face areas from the six planes", "[servo]") {
  Simulation sim = make_loose_box(0.5e-3);
  const double L = kPerAxis * kSpacing + 1.0e-3;
  const BoxWalls box;
  for (int a = 0; a < 3; ++a) {
    CHECK(box_dimension(sim, box, a) == Approx(L).epsilon(1e-14));
    CHECK(box_face_area(sim, box, a) == Approx(L * L).epsilon(1e-14));
  }
  // A non-cubic box: move the upper z face.
  sim.set_wall_velocity(5, {0.0, 0.0, -1.0});
  sim.step();
  const double lz = L - sim.timestep();
  CHECK(box_dimension(sim, box, 2) == Approx(lz).epsilon(1e-12));
  CHECK(box_face_area(sim, box, 0) == Approx(L * lz).epsilon(1e-12));
  CHECK(box_face_area(sim, box, 1) == Approx(L * lz).epsilon(1e-12));
  CHECK(box_face_area(sim, box, 2) == Approx(L * L).epsilon(1e-12));
  CHECK(box_face_area_rule(box, 0)(sim) == box_face_area(sim, box, 0));
}

TEST_CASE("servo settings are validated", "[servo]") {
  const Simulation sim = make_loose_box();
  const ServoSettings ok = servo_settings();
  CHECK_NOTHROW(PlanarServo(sim, 0, 1, kP0, constant_area(1e-4), ok));
  CHECK_THROWS_AS(PlanarServo(sim, 0, 2, kP0, constant_area(1e-4), ok), std::invalid_argument);  // not opposite
  CHECK_THROWS_AS(PlanarServo(sim, 0, 0, kP0, constant_area(1e-4), ok), std::invalid_argument);
  CHECK_THROWS_AS(PlanarServo(sim, 6, kP0, constant_area(1e-4), ok), std::invalid_argument);     // no wall 6
  CHECK_THROWS_AS(PlanarServo(sim, 0, 0.0, constant_area(1e-4), ok), std::invalid_argument);
  CHECK_THROWS_AS(PlanarServo(sim, 0, kP0, PlanarServo::AreaFunction{}, ok), std::invalid_argument);
  ServoSettings bad = ok;
  bad.max_speed = 0.0;
  CHECK_THROWS_AS(PlanarServo(sim, 0, kP0, constant_area(1e-4), bad), std::invalid_argument);
  bad = ok;
  bad.relaxation = 1.5;
  CHECK_THROWS_AS(PlanarServo(sim, 0, kP0, constant_area(1e-4), bad), std::invalid_argument);
  bad = ok;
  bad.gain_interval = 0;
  CHECK_THROWS_AS(PlanarServo(sim, 0, kP0, constant_area(1e-4), bad), std::invalid_argument);
  CHECK_THROWS_AS(constant_area(-1.0), std::invalid_argument);
}

TEST_CASE("a wall with no contact moves inward at v_max", "[servo]") {
  Simulation sim = make_loose_box(5.0e-3);  // every plane 5 mm away from the balls
  sim.step();                               // wall loads of a real force pass: no contact
  PlanarServo single(sim, 5, kP0, box_face_area_rule(BoxWalls{}, 2), servo_settings());
  PlanarServo pair(sim, 0, 1, kP0, box_face_area_rule(BoxWalls{}, 0), servo_settings());
  single.update(sim);
  pair.update(sim);
  for (std::uint32_t w : {5u, 0u, 1u}) {
    const Vec3 v = sim.plane(w).velocity;
    const Vec3 expected = kVmax * sim.plane(w).normal;  // inward
    CHECK(v.x == expected.x);
    CHECK(v.y == expected.y);
    CHECK(v.z == expected.z);
  }
  CHECK(single.state().outward_speed == -kVmax);
  CHECK(single.state().contacts == 0);
  CHECK(single.state().gain == 0.0);
  CHECK(single.stress(sim) == 0.0);
  CHECK_FALSE(single.converged());
  const double z_before = sim.plane(5).point.z;
  const double dt = sim.timestep();
  sim.step();
  CHECK(sim.plane(5).point.z == Approx(z_before - kVmax * dt).epsilon(1e-13));
  // Untouched walls stay where they are.
  CHECK(sim.plane(2).velocity.y == 0.0);
}

TEST_CASE("servo gain and wall velocity on one cycle match a hand computation", "[servo]") {
  Consolidated c = consolidate();
  Simulation& sim = c.sim;
  const double dt = sim.timestep();
  SECTION("every pair, slightly over-stressed: unclipped outward motion") {
    for (std::uint32_t a = 0; a < 3; ++a) {
      PlanarServo& servo = c.servos[a];
      servo.set_target_stress(0.99 * kP0);
      servo.update(sim);
      const std::uint32_t w0 = 2 * a, w1 = 2 * a + 1;
      const WallLoad& l0 = sim.wall_load(w0);
      const WallLoad& l1 = sim.wall_load(w1);
      REQUIRE(l0.contacts > 10);
      REQUIRE(l1.contacts > 10);
      // Σkn of the pair = N_c · kn (kn given directly).
      const double sum_kn = (l0.contacts + l1.contacts) * kKn;
      CHECK(servo.state().normal_stiffness == Approx(sum_kn).epsilon(1e-12));
      const double A = edge(sim, (a + 1) % 3) * edge(sim, (a + 2) % 3);
      const double sigma = 0.5 * (wall_stress_by_hand(sim, w0) + wall_stress_by_hand(sim, w1));
      // The pair is one servo wall of area 2A: G = α (2A) / (Σkn Δt).
      const double G = 0.5 * 2.0 * A / (sum_kn * dt);
      const double v_out = G * (sigma - 0.99 * kP0);
      REQUIRE(v_out > 0.0);       // over-stressed: outward
      REQUIRE(v_out < kVmax);     // and not clipped, so the gain is visible in the speed
      CHECK(servo.state().gain == Approx(G).epsilon(1e-12));
      CHECK(servo.gain_now(sim) == Approx(G).epsilon(1e-12));
      CHECK(servo.state().stress == Approx(sigma).epsilon(1e-12));
      CHECK(servo.state().area == Approx(A).epsilon(1e-12));
      CHECK(servo.state().outward_speed == Approx(v_out).epsilon(1e-12));
      for (std::uint32_t w : {w0, w1}) {
        const Vec3 n = sim.plane(w).normal;
        const Vec3 v = sim.plane(w).velocity;
        CHECK(dot(v, n) == Approx(-v_out).epsilon(1e-12));  // moves against its inward normal: outward
        CHECK(norm(v - dot(v, n) * n) <= 1e-15);
      }
      // Opposite walls move apart symmetrically.
      CHECK(norm(sim.plane(w0).velocity + sim.plane(w1).velocity) <= 1e-15);
    }
  }
  SECTION("a single wall, under-stressed: inward with its own Σkn and area") {
    const double A = edge(sim, 0) * edge(sim, 1);
    PlanarServo top(sim, 5, 1.01 * kP0, constant_area(A), servo_settings());
    top.update(sim);
    const double sum_kn = sim.wall_load(5).contacts * kKn;
    const double G = 0.5 * A / (sum_kn * dt);
    const double v_out = G * (wall_stress_by_hand(sim, 5) - 1.01 * kP0);
    REQUIRE(v_out < 0.0);
    REQUIRE(-v_out < kVmax);
    CHECK(top.state().gain == Approx(G).epsilon(1e-12));
    CHECK(sim.plane(5).velocity.z == Approx(v_out).epsilon(1e-12));  // n = −e_z: inward is −z, v_out < 0
    CHECK(sim.plane(5).velocity.z < 0.0);
  }
}

TEST_CASE("pair servos reach an isotropic 100 kPa, then track sigma_zz = 200 kPa", "[servo]") {
  Consolidated c = consolidate();
  Simulation& sim = c.sim;
  const std::uint64_t steps_iso = c.report.last.steps;
  CHECK(steps_iso < 20000);
  CHECK(c.report.last.ratio_average <= 1.0e-5);
  for (std::uint32_t w = 0; w < 6; ++w) {
    INFO("wall " << w << " sigma " << wall_stress_by_hand(sim, w));
    CHECK(std::abs(wall_stress_by_hand(sim, w) - kP0) <= 0.01 * kP0);
  }
  for (const PlanarServo& s : c.servos) {
    CHECK(s.converged());
    CHECK(s.converged(sim));
    CHECK(s.relative_error(sim) <= 0.01);
  }
  CHECK(compute_diagnostics(sim).ratio_average <= 1.0e-5);
  const double lz_iso = edge(sim, 2), lx_iso = edge(sim, 0);

  c.servos[2].set_target_stress(2.0 * kP0);
  CHECK_FALSE(c.servos[2].converged(sim));
  std::uint64_t checks = 0;
  const ServoStageReport r = run_servo_stage(sim, c.servos, packing_criteria(), [&](const ServoStageProgress& p) {
    ++checks;
    CHECK(p.steps == 100 * checks);
  });
  INFO(r.message);
  REQUIRE(r.converged());
  CHECK(checks == r.last.steps / 100);
  for (std::uint32_t w = 0; w < 6; ++w) {
    const double target = w >= 4 ? 2.0 * kP0 : kP0;
    INFO("wall " << w << " sigma " << wall_stress_by_hand(sim, w));
    CHECK(std::abs(wall_stress_by_hand(sim, w) - target) <= 0.01 * target);
  }
  // More load along z shortens z (a sign error would lengthen it); x widens or stays (dilation).
  CHECK(edge(sim, 2) < lz_iso - 1e-6);
  CHECK(edge(sim, 0) > lx_iso - 1e-7);
}

TEST_CASE("a single top-wall servo reaches its target with the other walls fixed", "[servo]") {
  Consolidated c = consolidate();
  Simulation& sim = c.sim;
  for (const PlanarServo& s : c.servos) s.stop(sim);
  std::vector<PlanarServo> top;
  top.emplace_back(sim, 5, 1.5 * kP0, box_face_area_rule(BoxWalls{}, 2), servo_settings());
  const double z_lower = sim.plane(4).point.z;
  const ServoStageReport r = run_servo_stage(sim, top, packing_criteria());
  INFO(r.message);
  REQUIRE(r.converged());
  CHECK(std::abs(wall_stress_by_hand(sim, 5) - 1.5 * kP0) <= 0.01 * 1.5 * kP0);
  CHECK(sim.plane(4).point.z == z_lower);  // the bottom did not move
  CHECK(sim.plane(0).velocity.x == 0.0);
}

TEST_CASE("wall speeds never exceed v_max; both the clipped and the gain regime occur", "[servo]") {
  Simulation sim = make_loose_box();
  const double targets[3] = {kP0, kP0, kP0};
  std::vector<PlanarServo> servos = make_box_servos(sim, BoxWalls{}, targets, servo_settings());
  std::uint64_t clipped_with_contacts = 0, unclipped = 0;
  double v_peak = 0.0;
  for (int s = 0; s < 6000; ++s) {
    for (PlanarServo& servo : servos) servo.update(sim);
    for (const PlanarServo& servo : servos) {
      const double v = std::abs(servo.state().outward_speed);
      if (servo.state().contacts > 0 && v == kVmax) ++clipped_with_contacts;
      if (v < kVmax) ++unclipped;
    }
    for (std::uint32_t w = 0; w < 6; ++w) v_peak = std::max(v_peak, norm(sim.plane(w).velocity));
    sim.step();
  }
  CHECK(v_peak <= kVmax * (1.0 + 1e-15));
  CHECK(clipped_with_contacts > 0);
  CHECK(unclipped > 0);
  // Far off target with contacts: the commanded speed is exactly v_max.
  servos[0].set_target_stress(100.0 * kP0);
  servos[0].update(sim);
  REQUIRE(servos[0].state().contacts > 0);
  CHECK(servos[0].state().outward_speed == -kVmax);
  CHECK(dot(sim.plane(0).velocity, sim.plane(0).normal) == Approx(kVmax).epsilon(1e-15));
}

namespace {

struct AdaptiveRun {
  std::uint64_t steps = 0;
  bool converged = false;
  double v_peak = 0.0;       // largest wall speed seen, m/s
  double boost_peak = 1.0;   // largest B seen
  std::uint64_t formula_misses = 0;  // cycles whose v_out is not clip(G e + (B − 1) G e_f, ±v_max) bit for bit
};

/// The loose box behind wall contacts 10× stiffer than its ball–ball contacts (the wall gain G = α 2A/(Σkn Δt)
/// then sees a specimen far softer than Σkn: the slow approach of a loose packing in genesis), contracted to an
/// isotropic kP0 by three pair servos with gain boost limit `boost_max`; the stage ends on the stresses alone.
AdaptiveRun contract_stiff_walled_box(double boost_max) {
  Simulation sim = make_loose_box(0.0, 7, 10.0 * kKn);
  ServoSettings set = servo_settings();
  set.gain_boost_max = boost_max;
  const double targets[3] = {kP0, kP0, kP0};
  std::vector<PlanarServo> servos = make_box_servos(sim, BoxWalls{}, targets, set);
  std::vector<RadialServo> none;
  ServoStageCriteria crit = packing_criteria();
  crit.ratio_limit = 1e-2;
  ServoStageRun stage(crit);
  AdaptiveRun r;
  bool done = false;
  while (!done) {
    done = stage.step(sim, servos, none);
    for (const PlanarServo& servo : servos) {  // the state holds what this cycle's update used and commanded
      const ServoState& st = servo.state();
      const double e = st.stress - st.target_stress;
      const double v =
          std::clamp(st.gain * e + (servo.boost() - 1.0) * st.gain * servo.filtered_error(), -kVmax, kVmax);
      if (st.contacts > 0 && st.outward_speed != v) ++r.formula_misses;
      r.boost_peak = std::max(r.boost_peak, servo.boost());
    }
    for (std::uint32_t w = 0; w < 6; ++w) r.v_peak = std::max(r.v_peak, norm(sim.plane(w).velocity));
  }
  r.steps = stage.steps();
  r.converged = stage.report().converged();
  return r;
}

}  // namespace

TEST_CASE("an adaptive gain reaches a slowly approached target in fewer steps, never above v_max", "[servo]") {
  const AdaptiveRun fixed = contract_stiff_walled_box(1.0);
  const AdaptiveRun boosted = contract_stiff_walled_box(64.0);
  INFO("fixed gain: " << fixed.steps << " steps; boost <= 64: " << boosted.steps << " steps, B peak "
                      << boosted.boost_peak << ", v peak " << boosted.v_peak << " m/s");
  REQUIRE(fixed.converged);
  REQUIRE(boosted.converged);
  // off: B stays 1 and every cycle's speed is the fixed-gain formula, bit for bit
  CHECK(fixed.boost_peak == 1.0);
  CHECK(fixed.formula_misses == 0);
  // on: B grows, the speed is the boosted formula, never above v_max, and the target is reached much sooner
  CHECK(boosted.boost_peak > 4.0);
  CHECK(boosted.boost_peak <= 64.0);
  CHECK(boosted.formula_misses == 0);
  CHECK(boosted.v_peak <= kVmax * (1.0 + 1e-15));
  CHECK(boosted.steps * 2 < fixed.steps);
}

TEST_CASE("an adaptive gain limit below 1 or a zero window is refused", "[servo]") {
  Simulation sim = make_loose_box();
  ServoSettings s = servo_settings();
  s.gain_boost_max = 0.5;
  CHECK_THROWS_AS(PlanarServo(sim, 5, kP0, constant_area(1e-4), s), std::invalid_argument);
  s.gain_boost_max = 2.0;
  s.boost_window = 0;
  CHECK_THROWS_AS(PlanarServo(sim, 5, kP0, constant_area(1e-4), s), std::invalid_argument);
}

TEST_CASE("an unreachable stop criterion ends with a failure status at the step limit", "[servo]") {
  SECTION("too few steps") {
    Simulation sim = make_loose_box();
    const double targets[3] = {kP0, kP0, kP0};
    std::vector<PlanarServo> servos = make_box_servos(sim, BoxWalls{}, targets, servo_settings());
    ServoStageCriteria c = packing_criteria();
    c.max_steps = 250;  // not a multiple of the check interval: the last check is at the limit
    std::vector<std::uint64_t> seen;
    const ServoStageReport r = run_servo_stage(sim, servos, c, [&](const ServoStageProgress& p) { seen.push_back(p.steps); });
    CHECK_FALSE(r.converged());
    CHECK(r.status == ServoStageStatus::step_limit);
    CHECK(std::string(to_string(r.status)) == "step_limit");
    CHECK(sim.step_count() == 250);
    CHECK(r.last.steps == 250);
    CHECK(seen == std::vector<std::uint64_t>{100, 200, 250});
    CHECK_FALSE(r.last.stresses_converged);
    CHECK(r.message.find("failed") != std::string::npos);
  }
  SECTION("stresses reached, equilibrium ratio limit not reachable") {
    Consolidated cs = consolidate();
    ServoStageCriteria c = packing_criteria();
    c.ratio_limit = 1e-30;
    c.max_steps = 500;
    const std::uint64_t before = cs.sim.step_count();
    const ServoStageReport r = run_servo_stage(cs.sim, cs.servos, c);
    CHECK_FALSE(r.converged());
    CHECK(cs.sim.step_count() - before == 500);
    CHECK(r.last.stresses_converged);
    CHECK_FALSE(r.last.ratio_converged);
  }
  SECTION("invalid criteria are refused") {
    Simulation sim = make_loose_box();
    std::vector<PlanarServo> none;
    ServoStageCriteria c = packing_criteria();
    c.check_interval = 0;
    CHECK_THROWS_AS(run_servo_stage(sim, none, c), std::invalid_argument);
    c = packing_criteria();
    c.max_steps = 0;
    CHECK_THROWS_AS(run_servo_stage(sim, none, c), std::invalid_argument);
    CHECK(sim.step_count() == 0);
  }
}

TEST_CASE("a servo stage run a step at a time and continued from its state ends as run_servo_stage",
          "[servo][checkpoint]") {
  const double targets[3] = {kP0, kP0, kP0};
  Simulation ref = make_loose_box();
  std::vector<PlanarServo> ref_servos = make_box_servos(ref, BoxWalls{}, targets, servo_settings());
  const ServoStageReport a = run_servo_stage(ref, ref_servos, packing_criteria());
  REQUIRE(a.converged());
  REQUIRE(a.last.steps > 1000);

  Simulation sim = make_loose_box();
  std::vector<PlanarServo> servos = make_box_servos(sim, BoxWalls{}, targets, servo_settings());
  std::vector<RadialServo> none;
  ServoStageRun first(packing_criteria());
  for (std::uint64_t k = 0; k < a.last.steps / 2 + 37; ++k) REQUIRE_FALSE(first.step(sim, servos, none));
  // what a checkpoint keeps: the step count and the last check
  ServoStageRun rest(packing_criteria(), first.steps(), first.last());
  CHECK_FALSE(rest.done());
  while (!rest.step(sim, servos, none)) {
  }
  const ServoStageReport b = rest.report();
  CHECK(b.converged());
  CHECK(b.last.steps == a.last.steps);
  CHECK(b.last.ratio_average == a.last.ratio_average);
  CHECK(b.message == a.message);
  CHECK(sim.state_hash() == ref.state_hash());
  // a stage continued from a state at its converged check has ended; one step more is refused
  const ServoStageRun ended(packing_criteria(), rest.steps(), rest.last());
  CHECK(ended.done());
  CHECK(ended.report().converged());
  CHECK_THROWS_AS(rest.step(sim, servos, none), std::logic_error);
}

TEST_CASE("servo state can be read and restored (checkpoint round trip)", "[servo]") {
  Simulation sim = make_loose_box();
  ServoSettings s = servo_settings();
  s.gain_interval = 4;  // the gain then carries state from cycle to cycle
  const double targets[3] = {kP0, kP0, kP0};
  std::vector<PlanarServo> servos = make_box_servos(sim, BoxWalls{}, targets, s);
  for (int k = 0; k < 3000; ++k) {
    for (PlanarServo& servo : servos) servo.update(sim);
    sim.step();
  }
  REQUIRE(servos[2].state().contacts > 0);
  // Gain refresh every 4th update with contacts.
  const PlanarServo& z = servos[2];
  CHECK(z.state().cycles_since_gain < 4);

  const ServoState saved = servos[2].state();
  ServoSettings other = servo_settings();
  other.max_speed = 1.0;
  PlanarServo copy(sim, 4, 5, 3.0 * kP0, box_face_area_rule(BoxWalls{}, 2), other);
  copy.restore(saved);
  CHECK(copy.target_stress() == kP0);
  CHECK(copy.state().max_speed == kVmax);
  CHECK(copy.state().gain_interval == 4u);
  CHECK(copy.state().gain == saved.gain);
  CHECK(copy.state().cycles_since_gain == saved.cycles_since_gain);
  // The same next update from the same simulation state, bit for bit.
  for (int k = 0; k < 6; ++k) {
    servos[0].update(sim);
    servos[1].update(sim);
    servos[2].update(sim);
    const ServoState a = servos[2].state();
    const Vec3 va = sim.plane(4).velocity;
    copy.update(sim);
    const ServoState b = copy.state();
    CHECK(a.gain == b.gain);
    CHECK(a.outward_speed == b.outward_speed);
    CHECK(a.cycles_since_gain == b.cycles_since_gain);
    CHECK(a.updates == b.updates);
    CHECK(sim.plane(4).velocity.z == va.z);
    sim.step();
  }
  ServoState bad = saved;
  bad.max_speed = -1.0;
  CHECK_THROWS_AS(copy.restore(bad), std::invalid_argument);
}

namespace {

constexpr double kCylinderRadius = 12.0e-3;  // m, initial
constexpr double kLayers = 8;
// 64 facets around, the faceting of the cylinder checks. (An earlier ball–mesh contact rule pushed
// a ball twice near concave facet edges; the sample then never came to rest above 32 facets. The deepest-hit
// rule of kernels/triangle.hpp fixed that: this test would catch a regression.)
constexpr std::uint32_t kFacetsAround = 64;

/// An oedometer-like cell: the inner face of a 64-facet cylinder (mesh wall 0, axis z through the origin)
/// and two plates (planes 0: bottom, normal +z; 1: top, normal −z), ≈ 430 balls of the same kind as the
/// box sample on an open lattice inside.
Simulation make_loose_cylinder(unsigned seed = 11) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ParticleStore store;
  const int half = static_cast<int>(kCylinderRadius / kSpacing) + 1;
  for (int i = -half; i <= half; ++i)
    for (int j = -half; j <= half; ++j) {
      if (std::hypot(i * kSpacing, j * kSpacing) > kCylinderRadius - 1.4 * kR0) continue;
      for (int k = 0; k < kLayers; ++k)
        store.add({i * kSpacing + 0.1 * kR0 * u(rng), j * kSpacing + 0.1 * kR0 * u(rng),
                   (k + 0.5) * kSpacing + 0.1 * kR0 * u(rng)},
                  kR0 * (1.0 + 0.2 * u(rng)), 2650.0);
    }
  MaterialTable mat;
  MaterialPair bb;
  bb.kn = kKn;
  bb.ks = 2.5e4;
  bb.friction = 0.3;
  bb.rolling_friction = 0.1;
  MaterialPair bw;
  bw.kn = kKn;
  bw.ks = 2.5e4;
  mat.ball_ball = {bb};
  mat.ball_wall = {bw};
  SimulationSettings set;
  set.auto_timestep = true;
  set.local_damping = 0.7;
  set.skin = 0.2 * kR0;
  Simulation sim(std::move(store), std::move(mat), set);
  const TriangleMesh m = make_cylinder_mesh({0.0, 0.0, -3.0e-3}, kCylinderRadius, kLayers * kSpacing + 6.0e-3,
                                            GrainSide::inside, kFacetsAround, 9);
  sim.add_mesh_wall(m.vertices, m.triangles, {0.0, 0.0, 0.0});
  sim.add_plane({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0});
  sim.add_plane({0.0, 0.0, kLayers * kSpacing}, {0.0, 0.0, -1.0});
  return sim;
}

double plate_gap(const Simulation& sim) { return sim.plane(1).point.z - sim.plane(0).point.z; }

/// σ_r on mesh wall 0 recomputed by hand from the contact results, with Rc from the vertex (x, y).
double radial_stress_by_hand(const Simulation& sim, double* sum_kn = nullptr, std::uint32_t* contacts = nullptr) {
  const BallMeshContacts& mc = sim.mesh_contacts();
  const WallResultView r = mc.results();
  double f = 0.0, kn = 0.0;
  std::uint32_t n = 0;
  for (std::uint32_t c = 0; c < mc.size(); ++c) {
    if (r.overlap[c] < 0.0 || mc.wall[c] != 0) continue;
    const Vec3 x = column3(r.contact_point, c);
    const Vec3 F = column3(r.force_on_wall, c);
    f += (F.x * x.x + F.y * x.y) / std::hypot(x.x, x.y);
    kn += r.kn[c];
    ++n;
  }
  const Vec3 v0 = sim.mesh_walls().vertices[sim.mesh_wall(0).first_vertex];
  const double rc = std::hypot(v0.x, v0.y);
  if (sum_kn) *sum_kn = kn;
  if (contacts) *contacts = n;
  return f / (2.0 * kPi * rc * plate_gap(sim));
}

}  // namespace

TEST_CASE("a radial servo drives a cylinder to its target radial stress", "[servo]") {
  Simulation sim = make_loose_cylinder();
  REQUIRE(sim.particles().size() > 300);
  const double sigma_r = 0.6 * kP0, sigma_z = kP0;
  std::vector<RadialServo> radial;
  radial.emplace_back(sim, std::vector<std::uint32_t>{0}, sigma_r, plate_gap, servo_settings());
  std::vector<PlanarServo> plates;
  plates.emplace_back(sim, 0, 1, sigma_z,
                      [](const Simulation& s) {
                        const double r = mesh_wall_inner_radius(s, 0);
                        return kPi * r * r;
                      },
                      servo_settings());
  CHECK(radial[0].radius(sim) == Approx(kCylinderRadius).epsilon(1e-12));
  // Before any contact: contract at v_max.
  sim.step();
  radial[0].update(sim);
  CHECK(sim.mesh_wall(0).radial_rate == -kVmax);
  CHECK(radial[0].state().contacts == 0);

  // Equilibrium limit 3e-5, not the 1e-5 of packing_criteria: in this loose 430-ball cell a small cluster of
  // balls (one touching the 64-facet wall) keeps spinning at 1–3 rad/s in place, even with every wall frozen,
  // and holds R_avg at 1.3–2.3e-5 for 3 of 8 lattice seeds while the stresses sit within 0.002 % of their
  // targets, even with every wall frozen: a numerical limit cycle (smaller at smaller Δt; the predictor
  // velocity for the damping sign removed it in this trajectory, docs/physics-choices.md "Local damping
  // velocity"), not a fault of the servo under test. With 3e-5 seeds 9–16 converge in 7,900–24,300 steps.
  ServoStageCriteria criteria = packing_criteria();
  criteria.ratio_limit = 3.0e-5;
  const ServoStageReport r = run_servo_stage(sim, plates, radial, criteria);
  INFO(r.message);
  REQUIRE(r.converged());
  double sum_kn = 0.0;
  std::uint32_t contacts = 0;
  const double by_hand = radial_stress_by_hand(sim, &sum_kn, &contacts);
  CHECK(std::abs(by_hand - sigma_r) <= 0.01 * sigma_r);
  CHECK(radial[0].stress(sim) == Approx(by_hand).epsilon(1e-9));
  CHECK(contacts == sim.mesh_wall_load(0).contacts);
  CHECK(sum_kn == Approx(sim.mesh_wall_load(0).normal_stiffness).epsilon(1e-12));
  const double rc = radial[0].radius(sim);
  CHECK(rc < kCylinderRadius - 1e-4);  // contracted
  for (std::uint32_t w : {0u, 1u}) {
    const double s = -dot(sim.wall_load(w).force, sim.plane(w).normal) / (kPi * rc * rc);
    CHECK(std::abs(s - sigma_z) <= 0.01 * sigma_z);
  }

  // One cycle by hand, slightly over-stressed: expand at G_r (σ_r − σ_t).
  radial[0].set_target_stress(0.99 * sigma_r);
  radial[0].update(sim);
  const double H = plate_gap(sim);
  const double G = 0.5 * 2.0 * kPi * rc * H / (contacts * kKn * sim.timestep());
  const double rate = G * (radial[0].state().stress - 0.99 * sigma_r);
  REQUIRE(rate > 0.0);
  REQUIRE(rate < kVmax);
  CHECK(radial[0].state().gain == Approx(G).epsilon(1e-9));
  CHECK(radial[0].gain_now(sim) == Approx(G).epsilon(1e-9));
  CHECK(sim.mesh_wall(0).radial_rate == Approx(rate).epsilon(1e-9));
  radial[0].stop(sim);
  CHECK(sim.mesh_wall(0).radial_rate == 0.0);
}
