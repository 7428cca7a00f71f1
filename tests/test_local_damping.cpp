// Local (Cundall) damping, docs/physics.md §2.2: F_k − α |F_k| sign(v_k) per degree of freedom, with the sign taken
// from the half-step velocity v(t−Δt/2) (PFC, the default) or from the predictor v(t−Δt/2) + ½Δt a (option).
#include <cmath>
#include <vector>

#include "kernels/integrate.hpp"
#include "runtime/simulation.hpp"
#include "tests/test_materials.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

TEST_CASE("local damping opposes the sign of each velocity component, zero for a zero component", "[physics]") {
  const Vec3 f{2.0, -3.0, 5.0};
  const Vec3 d = locally_damped(f, Vec3{1.0, 1.0, 0.0}, 0.7);
  CHECK(d.x == Approx(2.0 - 0.7 * 2.0));   // moving along +x: opposed
  CHECK(d.y == Approx(-3.0 - 0.7 * 3.0));  // moving along +y while pushed along −y: the force grows
  CHECK(d.z == 5.0);                       // at rest along z: no damping
}

TEST_CASE("local damping takes its sign from the half-step velocity or, as an option, from the predictor",
          "[physics][engine]") {
  // One free ball under gravity g (−z), rising slowly: v(t−Δt/2) = +ε, so the half-step sign is +1 and the damped
  // weight is −(1 + α) m g; the predictor ε − ½Δt g is already negative when ε < ½Δt g, so it damps the other
  // way: −(1 − α) m g. A fast riser (ε > ½Δt g) gets −(1 + α) m g either way.
  const double g = 9.81, dt = 1e-4, alpha = 0.7;
  for (const bool predictor : {false, true})
    for (const double eps : {0.1 * 0.5 * dt * g, 10.0 * 0.5 * dt * g}) {
      ParticleStore ps;
      ps.add({0.0, 0.0, 0.0}, 1e-3, 2650.0);
      ps.vz[0] = eps;
      SimulationSettings s;
      s.timestep = dt;
      s.skin = 1e-4;
      s.local_damping = alpha;
      s.gravity = {0.0, 0.0, -g};
      s.damping_predictor = predictor;
      Simulation sim(std::move(ps), testing::fixed_stiffness_materials(1e5, 2e4, 0.5, 0.0), s);
      sim.step();
      const double dv = sim.particles().vz[0] - eps;
      const bool flips = predictor && eps < 0.5 * dt * g;
      INFO("predictor " << predictor << ", eps " << eps << " m/s");
      CHECK(dv == Approx(-(flips ? 1.0 - alpha : 1.0 + alpha) * g * dt).epsilon(1e-12));
    }
}

TEST_CASE("the step displacement cap scales |v| Δt down to the cap, keeps the direction and is off at 0",
          "[physics][engine]") {
  // 150 free balls (three chunks of the vectorised update, the last one partial), far apart, under gravity,
  // undamped: v(t+Δt/2) = v0 + g Δt exactly unless |v| Δt exceeds the cap; then v is scaled onto the cap.
  const double dt = 1e-4, g = 9.81, cap = 2e-5;  // cap / Δt = 0.2 m/s
  for (const double max_step : {0.0, cap}) {
    ParticleStore ps;
    std::vector<Vec3> v0;
    for (int i = 0; i < 150; ++i) {
      ps.add({0.01 * i, 0.0, 0.0}, 1e-3, 2650.0);
      const double speed = (i % 3 == 0) ? 5.0 : 0.01 * (i % 7);  // every third ball far above the cap
      v0.push_back({speed * std::cos(0.1 * i), speed * std::sin(0.1 * i), 0.3 * speed});
      ps.vx[i] = v0.back().x; ps.vy[i] = v0.back().y; ps.vz[i] = v0.back().z;
    }
    SimulationSettings s;
    s.timestep = dt;
    s.skin = 1e-4;
    s.local_damping = 0.0;
    s.gravity = {0.0, 0.0, -g};
    s.max_step_displacement = max_step;
    Simulation sim(std::move(ps), testing::fixed_stiffness_materials(1e5, 2e4, 0.5, 0.0), s);
    sim.step();
    const ParticleStore& p = sim.particles();
    int capped = 0;
    for (std::uint32_t i = 0; i < 150; ++i) {
      const Vec3 free = v0[i] + Vec3{0.0, 0.0, -g * dt};
      const Vec3 v = velocity(p.view(), i);
      INFO("ball " << i << ", cap " << max_step << " m");
      if (max_step > 0.0 && norm(free) * dt > max_step) {
        ++capped;
        CHECK(norm(v) * dt == Approx(max_step).epsilon(1e-12));
        CHECK(norm(cross(v, free)) <= 1e-12 * norm(v) * norm(free));  // same direction ...
        CHECK(dot(v, free) > 0.0);                                   // ... and sense
      } else {
        CHECK(norm(v - free) <= 1e-15 * norm(free) + 1e-18);
      }
      CHECK(p.x[i] == Approx(0.01 * i + dt * v.x).margin(1e-15));
    }
    CHECK(capped == (max_step > 0.0 ? 50 : 0));
  }
}
