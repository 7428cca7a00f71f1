// Engine-level physics verification (docs/physics.md §1–2, §9): whole Simulation steps against closed-form
// solutions. Expected values are derived in the comments and computed here, never copied from the code.
//
// Notes on the engine used below (runtime/simulation.hpp): step() evaluates the contact forces at x^t with
// the half-step velocities v^{t−Δt/2}, then sets v^{t+Δt/2} and x^{t+Δt} (leap-frog, docs/physics.md §2.1).
// Particles may be permuted into cell order at a neighbour rebuild, so every access goes through the
// stable id (index_of_id).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "runtime/simulation.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

namespace {

constexpr double kRho = 2650.0;
constexpr double kG = 9.81;

Vec3 cr(const Vec3& a, const Vec3& b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double dt3(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double len(const Vec3& a) { return std::sqrt(dt3(a, a)); }
Vec3 unit(const Vec3& a) { return (1.0 / len(a)) * a; }
double dist(const Vec3& a, const Vec3& b) { return len(a - b); }
Vec3 rotate(const Vec3& v, const Vec3& k, double phi) {  // Rodrigues, k unit
  const double c = std::cos(phi), s = std::sin(phi);
  return c * v + s * cr(k, v) + ((1.0 - c) * dt3(k, v)) * k;
}
double sphere_mass(double r) { return kRho * 4.0 / 3.0 * kPi * r * r * r; }

Simulation make_sim(ParticleStore ps, const MaterialPair& ball_ball, const MaterialPair& ball_wall,
                    const SimulationSettings& s) {
  MaterialTable mt;
  mt.ball_ball = {ball_ball};
  mt.ball_wall = {ball_wall};
  return Simulation(std::move(ps), std::move(mt), s);
}

std::uint32_t idx(const Simulation& sim, std::uint32_t id) { return sim.particles().index_of_id[id]; }
Vec3 pos(const Simulation& sim, std::uint32_t id) {
  const ParticleStore& p = sim.particles();
  const std::uint32_t i = idx(sim, id);
  return {p.x[i], p.y[i], p.z[i]};
}
Vec3 vel(const Simulation& sim, std::uint32_t id) {
  const ParticleStore& p = sim.particles();
  const std::uint32_t i = idx(sim, id);
  return {p.vx[i], p.vy[i], p.vz[i]};
}
Vec3 spn(const Simulation& sim, std::uint32_t id) {
  const ParticleStore& p = sim.particles();
  const std::uint32_t i = idx(sim, id);
  return {p.wx[i], p.wy[i], p.wz[i]};
}
void set_state(Simulation& sim, std::uint32_t id, const Vec3* x, const Vec3* v, const Vec3* w) {
  ParticleStore& p = sim.particles_for_setup();
  const std::uint32_t i = p.index_of_id[id];
  if (x) { p.x[i] = x->x; p.y[i] = x->y; p.z[i] = x->z; }
  if (v) { p.vx[i] = v->x; p.vy[i] = v->y; p.vz[i] = v->z; }
  if (w) { p.wx[i] = w->x; p.wy[i] = w->y; p.wz[i] = w->z; }
}

/// Ball data by id, for energy bookkeeping outside the engine.
struct Snapshot {
  std::vector<Vec3> x, v, w;
};
Snapshot snapshot(const Simulation& sim) {
  Snapshot s;
  for (std::uint32_t id = 0; id < sim.particles().size(); ++id) {
    s.x.push_back(pos(sim, id));
    s.v.push_back(vel(sim, id));
    s.w.push_back(spn(sim, id));
  }
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// 6. Static overlaps under gravity with local damping 0.7 (docs/physics.md §9 (a), §1.3, §2.2).
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("balls resting under gravity settle at delta = P/kn with kn = pi E* R/2 (ball-ball), pi E* R (wall)",
          "[physics][engine]") {
  // A stack of two equal balls (radius R) on a floor, and a lone ball (radius R3) on the same floor.
  // Equilibrium: floor–bottom-ball force P = 2 m g, ball–ball force m g, floor–lone-ball force m3 g;
  // δ = P/kn with kn_bb = π E* R/2 (equal balls) and kn_bw = π E* R (docs/physics.md §1.3).
  const double R = 1e-3, R3 = 1.5e-3, E = 1e6;
  MaterialPair m;
  m.emod = E;
  m.kratio = 2.5;
  m.friction = 0.5;
  ParticleStore ps;
  ps.add({0.0, 0.0, R}, R, kRho);           // id 0: bottom of the stack, just touching the floor
  ps.add({0.0, 0.0, 3.0 * R}, R, kRho);     // id 1: top of the stack, just touching id 0
  ps.add({10.0 * R, 0.0, R3}, R3, kRho);    // id 2: lone ball
  SimulationSettings s;
  s.timestep = 1e-5;  // sqrt(m/kn_bw) = 5.9e-5 s for the small balls
  s.local_damping = 0.7;
  s.gravity = {0.0, 0.0, -kG};
  s.skin = 0.2 * R;
  Simulation sim = make_sim(std::move(ps), m, m, s);
  sim.add_plane({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0});
  sim.run(5000);  // 0.05 s ≈ 130 periods of the stiffest mode; Cundall damping removes the motion

  const double mass = sphere_mass(R), mass3 = sphere_mass(R3);
  const double kn_bb = kPi * E * R / 2.0, kn_bw = kPi * E * R, kn_bw3 = kPi * E * R3;
  const double d_floor = R - pos(sim, 0).z;
  const double d_pair = 2.0 * R - dist(pos(sim, 1), pos(sim, 0));
  const double d_lone = R3 - pos(sim, 2).z;
  CHECK(d_floor == Approx(2.0 * mass * kG / kn_bw).epsilon(1e-3));
  CHECK(d_pair == Approx(mass * kG / kn_bb).epsilon(1e-3));
  CHECK(d_lone == Approx(mass3 * kG / kn_bw3).epsilon(1e-3));
  // The floor carries the whole weight; F_c acts on the wall (piece 2), i.e. downwards.
  const WallLoad& floor = sim.wall_load(0);
  CHECK(floor.contacts == 2u);
  CHECK(floor.force.z == Approx(-(2.0 * mass + mass3) * kG).epsilon(1e-3));
  CHECK(std::fabs(floor.force.x) + std::fabs(floor.force.y) < 1e-12);
  CHECK(floor.normal_stiffness == Approx(kn_bw + kn_bw3).epsilon(1e-12));
  // At rest: the stack did not topple and nothing moves.
  CHECK(std::fabs(pos(sim, 1).x) + std::fabs(pos(sim, 1).y) < 1e-15);
  for (std::uint32_t id = 0; id < 3; ++id) CHECK(len(vel(sim, id)) < 1e-6);
}

// ---------------------------------------------------------------------------------------------------------
// 7. A ball rolling on a plane with rolling resistance (docs/physics.md §9 (d), PFC rrlinear verification set-up).
// ---------------------------------------------------------------------------------------------------------
//
// Derivation. Ball of mass m, radius R, I = 0.4 m R², on a horizontal floor (normal +z), moving along +x with
// speed v and spin ω about +y; rolling without slipping means v = ω R (contact point at −R ẑ at rest:
// v x̂ + ω ŷ × (−R ẑ) = (v − ω R) x̂ = 0). Forces on the ball: weight, normal force F_n = m g, friction f x̂ at
// the contact point, rolling moment −M ŷ opposing the spin, M = μr R̄ F_n (fully mobilised, R̄ = R for a wall).
//   translation:  m dv/dt = f
//   rotation:     I dω/dt = (−R ẑ × f x̂)·ŷ − M = −R f − M
//   rolling:      dv/dt = R dω/dt
// ⇒ I a / R = −R m a − M ⇒ a = −M R / (I + m R²) = −μr g R² /(R² + I/m) = −μr g / 1.4.
// The friction needed is |f| = m |a| = μr m g / 1.4 < μ m g for μ > μr/1.4 (no sliding).
// Stopping distance from v0: s = v0² / (2 |a|) = 0.7 v0² / (μr g); stopping time t = 1.4 v0/(μr g).
// (Without the rotational inertia one would get s = v0²/(2 μr g), 29 % shorter; from the rotation equation
// alone, a = M R/I = 2.5 μr g, 71 % shorter; a factor 2 in R̄ or μr halves s — all far outside the 1 %
// tolerance. The engine's lever arm R − δ/2 differs from R by δ/2R ≈ 1e-5, negligible here.)
TEST_CASE("a ball rolling on a plane with mu_r > 0 stops after s = 0.7 v0^2 / (mu_r g)", "[physics][engine]") {
  const double R = 1e-3, E = 1e7, v0 = 0.05, mur = 0.1, mu = 0.5;
  MaterialPair bb;
  bb.emod = E;
  bb.kratio = 2.5;
  MaterialPair bw = bb;
  bw.friction = mu;
  bw.rolling_friction = mur;
  const double mass = sphere_mass(R), kn = kPi * E * R;
  const double d0 = mass * kG / kn;  // start at the static overlap: no vertical bounce
  const double arm = R - 0.5 * d0;   // contact point at x_b − arm ẑ (docs/physics.md §1.1)

  auto run_roll = [&](double rolling_friction, double t_end, double* stop_x, double* stop_t) {
    MaterialPair wall = bw;
    wall.rolling_friction = rolling_friction;
    ParticleStore ps;
    ps.add({0.0, 0.0, R - d0}, R, kRho);
    SimulationSettings s;
    s.timestep = 2e-6;  // sqrt(m/kn) = 1.9e-5 s, sqrt(I/k_rot) = 1.3e-5 s
    s.local_damping = 0.0;
    s.gravity = {0.0, 0.0, -kG};
    s.skin = 0.2 * R;
    Simulation sim = make_sim(std::move(ps), bb, wall, s);
    sim.add_plane({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0});
    const Vec3 v{v0, 0.0, 0.0}, w{0.0, v0 / arm, 0.0};
    set_state(sim, 0, nullptr, &v, &w);
    const auto steps = static_cast<std::uint64_t>(t_end / s.timestep);
    *stop_x = -1.0;
    double max_slip = 0.0;
    for (std::uint64_t k = 0; k < steps; ++k) {
      sim.step();
      const Vec3 vb = vel(sim, 0), wb = spn(sim, 0);
      if (vb.x > 0.02 * v0) max_slip = std::max(max_slip, std::fabs(vb.x - wb.y * arm) / v0);
      if (vb.x <= 0.0) {  // first reversal of the velocity: the ball has stopped
        *stop_x = pos(sim, 0).x;
        *stop_t = sim.time();
        break;
      }
    }
    CHECK(max_slip < 1e-2);  // it rolled, it did not slide (sliding would give O(1))
    return Snapshot{{pos(sim, 0)}, {vel(sim, 0)}, {spn(sim, 0)}};
  };

  const double a = mur * kG / 1.4;
  const double s_exact = v0 * v0 / (2.0 * a);  // = 0.7 v0²/(μr g) ≈ 1.78 mm
  const double t_exact = v0 / a;               // ≈ 0.071 s
  double stop_x = -1.0, stop_t = -1.0;
  run_roll(mur, 1.5 * t_exact, &stop_x, &stop_t);
  REQUIRE(stop_x > 0.0);
  CHECK(stop_x == Approx(s_exact).epsilon(0.01));
  CHECK(stop_t == Approx(t_exact).epsilon(0.01));

  // Control: the linear model at the wall (μr = 0) keeps rolling at v0 (no dissipation).
  double x_lin = -1.0, t_lin = -1.0;
  const Snapshot lin = run_roll(0.0, 0.5 * t_exact, &x_lin, &t_lin);
  CHECK(x_lin < 0.0);  // never stopped
  CHECK(lin.v[0].x == Approx(v0).epsilon(1e-3));
  CHECK(lin.x[0].x == Approx(v0 * 0.5 * t_exact).epsilon(1e-3));
}

// ---------------------------------------------------------------------------------------------------------
// Engine-level shear at a wall (docs/physics.md §9 (b)) with a neighbour rebuild every step.
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("a plane sliding under a pressed ball: Fs = ks u up to mu P, then mu P, history kept across rebuilds",
          "[physics][engine]") {
  // The ball is held at overlap δ0 on a floor (state re-imposed before each step) while the floor moves
  // along t̂ at speed V. Force on the wall (piece 2): F_c = −P ẑ + F_s, with P = kn δ0, kn = π E* R, and
  // F_s = −min(ks V t, μ P) t̂ (it opposes the wall's motion relative to the ball). Moment on the ball:
  // (x_c − x_b) × (−F_c) with x_c − x_b = −arm ẑ. A rebuild is requested every step: the stored shear force
  // must survive it (if it were lost, |F_s| would stay at ks V Δt).
  const double R = 1e-3, E = 1e6, d0 = 1e-6, dt = 1e-6, V = 0.01;
  MaterialPair m;
  m.emod = E;
  m.kratio = 2.0;
  m.friction = 0.3;
  const double kn = kPi * E * R, ks = kn / m.kratio, P = kn * d0, mu = m.friction, arm = R - 0.5 * d0;
  const double mass = sphere_mass(R), inertia = 0.4 * mass * R * R;
  const Vec3 t = unit(Vec3{1.0, -2.0, 0.0});
  const Vec3 x0{0.0, 0.0, R - d0}, zero{};
  ParticleStore ps;
  ps.add(x0, R, kRho);
  SimulationSettings s;
  s.timestep = dt;
  s.local_damping = 0.0;
  s.skin = 0.2 * R;
  Simulation sim = make_sim(std::move(ps), m, m, s);
  const std::uint32_t floor = sim.add_plane({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, V * t);
  const int steps = 150;  // slip after μ P/(ks V Δt) = 60 steps
  bool slid = false;
  for (int k = 1; k <= steps; ++k) {
    set_state(sim, 0, &x0, &zero, &zero);
    sim.invalidate_neighbors();
    sim.step();
    const double fs = std::min(ks * V * dt * k, mu * P);
    slid = slid || ks * V * dt * k > mu * P;
    const Vec3 fc_expected = -P * Vec3{0.0, 0.0, 1.0} - fs * t;
    const WallLoad& wl = sim.wall_load(floor);
    CHECK(wl.contacts == 1u);
    CHECK(dist(wl.force, fc_expected) < 1e-9 * P);
    // What the ball received, read back from its velocity and spin change.
    CHECK(dist((mass / dt) * vel(sim, 0), -1.0 * fc_expected) < 1e-9 * P);
    const Vec3 moment_expected = cr(Vec3{0.0, 0.0, -arm}, -1.0 * fc_expected);
    CHECK(dist((inertia / dt) * spn(sim, 0), moment_expected) < 1e-9 * arm * mu * P);
  }
  CHECK(slid);
  CHECK(sim.rebuild_count() >= static_cast<std::uint64_t>(steps));
}

TEST_CASE("a ball drilling on a plane turns its stored shear force at half its spin (mean pair spin)",
          "[physics][engine]") {
  // docs/physics.md §1.1: the contact frame turns about n by φ = ½ Δt (ω1 + ω2)·n per step; a plane has ω2 = 0,
  // so a ball spinning at Ω about the floor normal turns the stored F_s by ½ Ω t (same sense as the spin),
  // and keeps |F_s| (drilling moves the contact point along n × n = 0: no shear increment). This pins the
  // choice for walls of docs/physics.md §1.1 (Q2); the sign of the twist is what a mistake would flip.
  const double R = 1e-3, E = 1e6, d0 = 1e-6, dt = 1e-6, V = 0.01;
  MaterialPair m;
  m.emod = E;
  m.kratio = 2.0;
  m.friction = 0.3;
  const double kn = kPi * E * R, ks = kn / m.kratio, P = kn * d0;
  const Vec3 t{1.0, 0.0, 0.0}, zup{0.0, 0.0, 1.0};
  const Vec3 x0{0.0, 0.0, R - d0}, zero{};
  ParticleStore ps;
  ps.add(x0, R, kRho);
  SimulationSettings s;
  s.timestep = dt;
  s.local_damping = 0.0;
  s.skin = 0.2 * R;
  Simulation sim = make_sim(std::move(ps), m, m, s);
  const std::uint32_t floor = sim.add_plane({0.0, 0.0, 0.0}, zup, V * t);
  const int load_steps = 30;  // elastic: ks V Δt · 30 = 0.5 μ P
  for (int k = 0; k < load_steps; ++k) {
    set_state(sim, 0, &x0, &zero, &zero);
    sim.step();
  }
  const Vec3 fs_loaded = sim.wall_load(floor).force + P * zup;  // shear part of the force on the wall
  CHECK(dist(fs_loaded, (-ks * V * dt * load_steps) * t) < 1e-9 * P);
  sim.set_wall_velocity(floor, zero);
  const double Omega = 100.0;
  const Vec3 w{0.0, 0.0, Omega};
  const int spin_steps = 4000;  // the ball turns 0.4 rad, the frame 0.2 rad
  double worst_norm = 0.0;
  Vec3 fs{};
  for (int k = 0; k < spin_steps; ++k) {
    set_state(sim, 0, &x0, &zero, &w);
    sim.step();
    fs = sim.wall_load(floor).force + P * zup;
    worst_norm = std::max(worst_norm, std::fabs(len(fs) / len(fs_loaded) - 1.0));
  }
  const double phi = 0.5 * Omega * dt * spin_steps;
  const Vec3 fs_expected = rotate(fs_loaded, zup, phi);
  INFO("Fs after drilling " << fs.x << " " << fs.y << " " << fs.z << ", expected " << fs_expected.x << " "
                            << fs_expected.y << " " << fs_expected.z);
  CHECK(worst_norm < 1e-11);
  CHECK(dist(fs, fs_expected) < 1e-6 * len(fs_loaded));
  CHECK(std::fabs(sim.wall_load(floor).force.z + P) < 1e-12 * P);
}

// ---------------------------------------------------------------------------------------------------------
// 8. Energy conservation with μ = μr = 0, no damping, no gravity (docs/physics.md §9 (e)).
// ---------------------------------------------------------------------------------------------------------
//
// Energy measure. After step n the engine holds x^{n+1} and v^{n+1/2}; KE from a half-step velocity lags the
// potential energy by Δt/2. We therefore take E_n = Σ ½ m |v̄_n|² + Σ_contacts ½ kn δ_n², with δ_n computed
// here from the positions x^n and v̄_n = (v^{n−1/2} + v^{n+1/2})/2 (the velocity-Verlet integer-step velocity).
// At an instant with no active contact the force is zero, v^{n−1/2} = v^{n+1/2} and E_n is exactly the KE.
// With μ = 0 there is no shear force and no moment, so spins stay zero (they are included anyway).
namespace {

struct EnergyRig {
  double R = 1e-3, E = 1e5;
  std::vector<Vec3> plane_point, plane_normal;
  double kn_bb() const { return kPi * E * R / 2.0; }  // equal balls
  double kn_bw() const { return kPi * E * R; }

  /// Σ ½ kn δ² over ball–ball and ball–plane overlaps; `active` counts the overlaps.
  double elastic(const std::vector<Vec3>& x, int* active) const {
    double e = 0.0;
    *active = 0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      for (std::size_t j = i + 1; j < x.size(); ++j) {
        const double d = 2.0 * R - dist(x[i], x[j]);
        if (d >= 0.0) { e += 0.5 * kn_bb() * d * d; ++*active; }
      }
      for (std::size_t w = 0; w < plane_point.size(); ++w) {
        const double d = R - dt3(x[i] - plane_point[w], plane_normal[w]);
        if (d >= 0.0) { e += 0.5 * kn_bw() * d * d; ++*active; }
      }
    }
    return e;
  }
};

struct EnergyTrace {
  std::vector<double> energy;  // E_n
  std::vector<int> active;     // overlaps at x^n
};

/// Run `steps` steps and return E_n for n = 0 .. steps−1.
EnergyTrace trace_energy(Simulation& sim, const EnergyRig& rig, std::uint64_t steps) {
  const double mass = sphere_mass(rig.R), inertia = 0.4 * mass * rig.R * rig.R;
  EnergyTrace t;
  for (std::uint64_t k = 0; k < steps; ++k) {
    const Snapshot before = snapshot(sim);  // x^n, v^{n−1/2}
    sim.step();
    const Snapshot after = snapshot(sim);  // v^{n+1/2}
    int active = 0;
    double e = rig.elastic(before.x, &active);
    for (std::size_t i = 0; i < before.x.size(); ++i) {
      const Vec3 v = 0.5 * (before.v[i] + after.v[i]);
      const Vec3 w = 0.5 * (before.w[i] + after.w[i]);
      e += 0.5 * mass * dt3(v, v) + 0.5 * inertia * dt3(w, w);
    }
    t.energy.push_back(e);
    t.active.push_back(active);
  }
  return t;
}

MaterialPair frictionless(double E) {
  MaterialPair m;
  m.emod = E;
  m.kratio = 2.0;
  m.friction = 0.0;
  m.rolling_friction = 0.0;
  return m;
}

SimulationSettings conservative(double dt, double R) {
  SimulationSettings s;
  s.timestep = dt;
  s.local_damping = 0.0;
  s.gravity = {0.0, 0.0, 0.0};
  s.skin = 0.2 * R;
  return s;
}

}  // namespace

TEST_CASE("elastic collisions in a box of planes conserve KE + sum 1/2 kn delta^2", "[physics][engine]") {
  // 8 balls in a 10 mm box, ~0.1 m/s in assorted directions, for 0.3 s: several tens of ball–ball and
  // ball–wall collisions. ω_c Δt = 0.03 with ω_c = sqrt(kn_bw/m) = sqrt(kn_bb/(m/2)) (both equal here).
  EnergyRig rig;
  const double L = 10e-3, R = rig.R;
  const double mass = sphere_mass(R);
  const double omega = std::sqrt(rig.kn_bw() / mass);
  const double dt = 0.03 / omega;
  const double t_end = 0.3;
  ParticleStore ps;
  std::vector<Vec3> v0;
  for (int k = 0; k < 8; ++k) {
    ps.add({(k & 1 ? 7.5e-3 : 2.5e-3), (k & 2 ? 7.5e-3 : 2.5e-3), (k & 4 ? 7.5e-3 : 2.5e-3)}, R, kRho);
    v0.push_back(0.1 * unit(Vec3{std::sin(1.3 * k + 0.2), std::cos(2.1 * k + 0.5), std::sin(0.7 * k + 1.1)}));
  }
  Simulation sim = make_sim(std::move(ps), frictionless(rig.E), frictionless(rig.E), conservative(dt, R));
  const Vec3 normals[3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
  for (const Vec3& nrm : normals) {
    sim.add_plane({0.0, 0.0, 0.0}, nrm);
    sim.add_plane(L * nrm, -1.0 * nrm);
    rig.plane_point.push_back({0.0, 0.0, 0.0});
    rig.plane_normal.push_back(nrm);
    rig.plane_point.push_back(L * nrm);
    rig.plane_normal.push_back(-1.0 * nrm);
  }
  for (std::uint32_t id = 0; id < 8; ++id) set_state(sim, id, nullptr, &v0[id], nullptr);
  double e0 = 0.0;
  for (const Vec3& v : v0) e0 += 0.5 * mass * dt3(v, v);

  const EnergyTrace tr = trace_energy(sim, rig, static_cast<std::uint64_t>(t_end / dt));
  int onsets = 0;
  double worst_free = 0.0, worst_all = 0.0;
  for (std::size_t n = 0; n < tr.energy.size(); ++n) {
    const double err = std::fabs(tr.energy[n] - e0) / e0;
    worst_all = std::max(worst_all, err);
    if (tr.active[n] == 0) worst_free = std::max(worst_free, err);
    if (n > 0 && tr.active[n] > tr.active[n - 1]) ++onsets;
  }
  INFO("contact onsets " << onsets << ", worst error at contact-free instants " << worst_free
                         << ", worst error overall " << worst_all);
  CHECK(onsets >= 20);  // not vacuous: many collisions happened
  // Per collision the leap-frog energy error is O((ω_c Δt)²) (≈ 2e-4 of the colliding energy here), with a
  // sign that depends on where the contact opens and closes within a step, so the errors of successive
  // collisions partly cancel; the total stays of order (ω_c Δt)² ≈ 1e-3. A missing or doubled force, a lost
  // wall reaction or a first-order integrator would give O(1) or O(ω_c Δt) errors instead.
  CHECK(worst_free < 1e-3);
  CHECK(worst_all < 2.5e-3);
  // The balls are still in the box.
  for (std::uint32_t id = 0; id < 8; ++id) {
    const Vec3 x = pos(sim, id);
    CHECK(std::min({x.x, x.y, x.z}) > 0.0);
    CHECK(std::max({x.x, x.y, x.z}) < L);
  }
}

TEST_CASE("the energy error of a collision is O(dt^2): halving dt divides it by about 4", "[physics][engine]") {
  // To measure a clean power law the contact must start on the time grid for every Δt (a contact that
  // opens or closes inside a step adds an O(Δt²) error whose prefactor depends on that fractional
  // position, which changes with Δt). Both set-ups start exactly touching (δ = 0 at t = 0) with closing
  // velocity, and we record max_n |E_n − E_0|/E_0 over the steps while the contact is closed: for leap-frog
  // on a linear spring E_n − E_0 is an O((ωΔt)²) oscillation (E_n = H̃ + (ωΔt)²/8 kn δ_n² with H̃ the
  // conserved shadow energy), so the maximum scales as Δt².
  EnergyRig rig;
  const double R = rig.R, v0 = 0.1;
  const double mass = sphere_mass(R);
  const double omega = std::sqrt(rig.kn_bw() / mass);  // = sqrt(kn_bb / (m/2)): same for both set-ups

  auto max_error = [&](bool wall, double omega_dt) {
    const double dt = omega_dt / omega;
    ParticleStore ps;
    EnergyRig r = rig;
    double e0 = 0.0;
    std::vector<Vec3> v;
    if (wall) {
      ps.add({0.0, 0.0, R}, R, kRho);
      v = {{0.0, 0.0, -v0}};
      r.plane_point = {{0.0, 0.0, 0.0}};
      r.plane_normal = {{0.0, 0.0, 1.0}};
    } else {
      ps.add({-R, 0.0, 0.0}, R, kRho);
      ps.add({R, 0.0, 0.0}, R, kRho);
      v = {{v0, 0.0, 0.0}, {-v0, 0.0, 0.0}};
    }
    Simulation sim = make_sim(std::move(ps), frictionless(rig.E), frictionless(rig.E), conservative(dt, R));
    if (wall) sim.add_plane({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0});
    for (std::uint32_t id = 0; id < v.size(); ++id) {
      set_state(sim, id, nullptr, &v[id], nullptr);
      e0 += 0.5 * mass * dt3(v[id], v[id]);
    }
    // Contact lasts π/ω (half a period); trace a bit longer and keep the closed-contact steps.
    const EnergyTrace tr = trace_energy(sim, r, static_cast<std::uint64_t>(1.2 * kPi / omega_dt) + 2);
    double worst = 0.0;
    std::size_t closed = 0;
    for (std::size_t n = 1; n < tr.energy.size() && tr.active[n] > 0; ++n, ++closed)
      worst = std::max(worst, std::fabs(tr.energy[n] - e0) / e0);
    CHECK(closed + 1 >= static_cast<std::size_t>(0.9 * kPi / omega_dt));  // the contact did last ~π/ω
    // The velocity after separation is reversed (elastic): |v| = v0 to O((ωΔt)²).
    CHECK(std::fabs(dt3(vel(sim, 0), v[0]) / (v0 * v0) + 1.0) < omega_dt * omega_dt);
    return worst;
  };

  for (bool wall : {false, true}) {
    INFO((wall ? "ball-wall" : "ball-ball") << " collision");
    const double e1 = max_error(wall, 0.1), e2 = max_error(wall, 0.05), e3 = max_error(wall, 0.025);
    INFO("max relative energy error at omega dt = 0.1, 0.05, 0.025: " << e1 << ", " << e2 << ", " << e3);
    // Leap-frog on a linear spring from an on-grid start: max_n (E_n − E_0)/E_0 = (ωΔt)²/8 · kn δ_max²/E_0
    // = (ωΔt)²/4 at the deepest overlap. A wrong kn, a missing reaction or a lost force would give O(1).
    CHECK(e1 > 0.2 * 0.01);
    CHECK(e1 < 0.3 * 0.01);
    CHECK(e1 / e2 > 3.0);
    CHECK(e1 / e2 < 5.0);
    CHECK(e2 / e3 > 3.0);
    CHECK(e2 / e3 < 5.0);
  }
}

// ---------------------------------------------------------------------------------------------------------
// 9. Rigid rotation of a loaded pair through the engine (docs/physics.md §1.1 transport, Q2).
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("a loaded pair rotated rigidly keeps |Fs| and |Mr| and carries them with the pair", "[physics][engine]") {
  // Two equal balls A and B overlapping by δ0, driven kinematically: positions, velocities and spins are
  // imposed before every step, the engine evaluates the contact law and integrates, and the load it applied
  // is read back from the velocity change (damping 0, gravity 0): F_B = m (v_B^{after} − v_B^{set})/Δt,
  // M_B = I (ω_B^{after} − ω_B^{set})/Δt. Only the public particle API is used, so the test does not
  // depend on how the engine stores its contact history. With n from A to B, the load on B is
  //   F_B = kn δ0 n + F_s,   M_B = (x_c − x_B) × F_B + M_r = −arm n × F_s + M_r,
  // where F_s and M_r are the history vectors "on piece 2" of §1.4 if B is piece 2, and the same vectors if
  // B is piece 1 (both then change sign twice), so the labels the engine chooses do not matter.
  const double R = 1e-3, E = 1e6, d0 = 1e-5, dt = 1e-6;
  MaterialPair m;
  m.emod = E;
  m.kratio = 2.0;
  m.friction = 1.0;
  m.rolling_friction = 1.0;
  const double kn = kPi * E * R / 2.0, ks = kn / m.kratio, rbar = R / 2.0, kr = ks * rbar * rbar;
  const double fn = kn * d0, arm = R - 0.5 * d0;
  const double mass = sphere_mass(R), inertia = 0.4 * mass * R * R;
  ParticleStore ps;
  const Vec3 c{1e-3, 2e-3, 3e-3};
  const Vec3 xA0 = c + Vec3{-(R - 0.5 * d0), 0.0, 0.0}, xB0 = c + Vec3{R - 0.5 * d0, 0.0, 0.0};
  const std::uint32_t A = ps.add(xA0, R, kRho), B = ps.add(xB0, R, kRho);
  SimulationSettings s;
  s.timestep = dt;
  s.local_damping = 0.0;
  s.skin = 0.5 * R;
  Simulation sim = make_sim(std::move(ps), m, m, s);

  struct Load {
    Vec3 force_b, moment_b, force_a, moment_a;
  };
  // Impose the state, step once (a rebuild is requested since we moved the balls: this also exercises the
  // history carry-over and the periodic particle reordering), read the loads back.
  auto drive = [&](const Vec3& xa, const Vec3& xb, const Vec3& va, const Vec3& vb, const Vec3& wa, const Vec3& wb) {
    set_state(sim, A, &xa, &va, &wa);
    set_state(sim, B, &xb, &vb, &wb);
    sim.invalidate_neighbors();
    sim.step();
    return Load{(mass / dt) * (vel(sim, B) - vb), (inertia / dt) * (spn(sim, B) - wb), (mass / dt) * (vel(sim, A) - va),
                (inertia / dt) * (spn(sim, A) - wa)};
  };
  auto shear_of = [](const Load& l, const Vec3& n) { return l.force_b - dt3(l.force_b, n) * n; };
  auto rolling_of = [&](const Load& l, const Vec3& n) { return l.moment_b + arm * cr(n, shear_of(l, n)); };

  // Phase 1: ωA = a ẑ − ½ c ŷ, ωB = a ẑ + ½ c ŷ, n = x̂. Velocity of B relative to A at the contact point:
  // U̇ = −arm (ωA + ωB) × n = −2 a arm ẑ × n, so F_s = −ks Σ U̇ Δt = 2 a arm ks t (ẑ × n) on B; relative
  // rotation ωB − ωA = c ŷ ⊥ n, so M_r = −kr c t ŷ on B. Both stay elastic (30 % of μ F_n and of μr R̄ F_n).
  // No tilt (v = 0), no twist ((ωA + ωB)·n = 0).
  const Vec3 n0{1.0, 0.0, 0.0}, zero{};
  const int load_steps = 200;
  const double t_load = load_steps * dt;
  const double a_spin = 0.3 * m.friction * fn / (2.0 * arm * ks * t_load);
  const double c_spin = 0.3 * m.rolling_friction * rbar * fn / (kr * t_load);
  const Vec3 wA = Vec3{0.0, 0.0, a_spin} - Vec3{0.0, 0.5 * c_spin, 0.0};
  const Vec3 wB = Vec3{0.0, 0.0, a_spin} + Vec3{0.0, 0.5 * c_spin, 0.0};
  Load l{};
  for (int k = 0; k < load_steps; ++k) l = drive(xA0, xB0, zero, zero, wA, wB);
  const Vec3 fs_expected = (2.0 * a_spin * arm * ks * t_load) * cr(Vec3{0.0, 0.0, 1.0}, n0);
  const Vec3 mr_expected = (-kr * c_spin * t_load) * Vec3{0.0, 1.0, 0.0};
  const Vec3 fs_loaded = shear_of(l, n0), mr_loaded = rolling_of(l, n0);
  CHECK(dt3(l.force_b, n0) == Approx(fn).epsilon(1e-9));  // normal force on B pushes it away from A
  CHECK(dist(fs_loaded, fs_expected) < 1e-9 * len(fs_expected));
  CHECK(dist(mr_loaded, mr_expected) < 1e-9 * len(mr_expected));
  // Action–reaction on A: −F_B, and M_A = −arm n × F_s − M_r.
  CHECK(dist(l.force_a, -1.0 * l.force_b) < 1e-9 * fn);
  CHECK(dist(l.moment_a, -arm * cr(n0, fs_loaded) - mr_loaded) < 1e-9 * len(mr_expected));

  // Phase 2: rigid rotation with Ω about an oblique axis (components along n and across it), 1e-4 rad per
  // step, 3000 steps = 0.3 rad. At step k: x_i = c + Rot(k θ)(x_i0 − c), v_i = Ω × (x_i − c), ω_i = Ω, so
  // the contact point has no relative velocity and ωB − ωA = 0: only the transport acts on the history,
  // and F_s, M_r must turn with the pair, Rot(kθ) F_s(0), keeping their magnitudes.
  const Vec3 axis = unit(Vec3{0.3, 0.5, 0.8});
  const double omega = 100.0, theta = omega * dt;
  const Vec3 Omega = omega * axis;
  const int rot_steps = 3000;
  double worst_norm = 0.0, worst_normal = 0.0;
  Vec3 fs{}, mr{};
  for (int k = 1; k <= rot_steps; ++k) {
    const Vec3 xa = c + rotate(xA0 - c, axis, k * theta), xb = c + rotate(xB0 - c, axis, k * theta);
    l = drive(xa, xb, cr(Omega, xa - c), cr(Omega, xb - c), Omega, Omega);
    const Vec3 n = unit(xb - xa);
    fs = shear_of(l, n);
    mr = rolling_of(l, n);
    worst_norm = std::max({worst_norm, std::fabs(len(fs) / len(fs_loaded) - 1.0), std::fabs(len(mr) / len(mr_loaded) - 1.0)});
    worst_normal = std::max(worst_normal, std::fabs(dt3(l.force_b, n) / fn - 1.0));
  }
  const double total = rot_steps * theta;
  const Vec3 fs_rot = rotate(fs_loaded, axis, total), mr_rot = rotate(mr_loaded, axis, total);
  INFO("worst |norm| drift " << worst_norm << ", worst normal-force drift " << worst_normal << ", Fs direction error "
                             << dist(fs, fs_rot) / len(fs_rot) << ", Mr direction error "
                             << dist(mr, mr_rot) / len(mr_rot));
  // The loads are read back through a velocity difference (v ≈ 0.1 m/s, Δv ≈ 1e-3 m/s): ~1e-12 resolution.
  CHECK(worst_norm < 1e-11);
  CHECK(worst_normal < 1e-11);  // the shear force did not leak into the normal direction
  CHECK(dist(fs, fs_rot) < 1e-6 * len(fs_rot));
  CHECK(dist(mr, mr_rot) < 1e-6 * len(mr_rot));
  CHECK(dist(fs_rot, fs_loaded) > 0.1 * len(fs_rot));  // not vacuous: it did turn
  CHECK(sim.rebuild_count() > static_cast<std::uint64_t>(rot_steps));
}

// ---------------------------------------------------------------------------------------------------------
// Load assembly: the force pass sums each owner's row itself and leaves one record per contact for the
// partner side; the gather adds the two. A big ball carrying 150 small ones owns a row that spans several
// chunks of the force pass, and every small ball gets its load from the partner side.
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("gathered loads equal a pair-by-pair sum, with an owner row of 150 contacts", "[physics][engine]") {
  // First step from zero history, no translation, spins only: each closed pair (a, b) with n from a to b,
  // overlap δ, arms l_a = R_a − δ/2, l_b = R_b − δ/2 loads b with
  //   U̇ = −(l_b ω_b + l_a ω_a) × n,  F_s = −ks Δt (U̇ − (U̇·n) n),  M_r = −kr Δt (θ − (θ·n) n), θ = ω_b − ω_a,
  //   F_b = kn δ n + F_s,  M_b = −l_b n × F_s + M_r,  and a with F_a = −F_b,  M_a = −l_a n × F_s − M_r
  // (§1.1–1.4, all elastic here: F_s ≈ 1e-3 μ F_n). The loads are read back from the velocity change.
  const double r = 1e-4, R = 8.0 * r, dt = 1e-8;
  MaterialPair m;
  m.kn = 1e5;
  m.ks = 2e4;
  m.friction = 0.42;
  m.rolling_friction = 0.36;
  ParticleStore ps;
  const Vec3 centre{2e-3, 2e-3, 2e-3};
  const std::uint32_t big = ps.add(centre, R, kRho);
  const int small = 150;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < small; ++k) {  // Fibonacci sphere: neighbours ≈ 2.6 r apart, so small balls never touch
    const double zk = 1.0 - (k + 0.5) * 2.0 / small, rho = std::sqrt(1.0 - zk * zk);
    const Vec3 dir{rho * std::cos(golden * k), rho * std::sin(golden * k), zk};
    const double overlap = 1e-6 * (1.0 + 0.5 * std::sin(1.7 * k));
    ps.add(centre + (R + r - overlap) * dir, r, kRho);
  }
  SimulationSettings s;
  s.timestep = dt;
  s.local_damping = 0.0;
  s.skin = 0.2 * r;
  Simulation sim = make_sim(std::move(ps), m, m, s);
  const std::uint32_t n = sim.particles().size();
  std::vector<Vec3> spin0(n);
  for (std::uint32_t id = 0; id < n; ++id) {
    spin0[id] = id == big ? Vec3{300.0, -200.0, 1000.0} : Vec3{50.0 * std::cos(id), 80.0 * std::sin(id), 20.0};
    set_state(sim, id, nullptr, nullptr, &spin0[id]);
  }
  const Snapshot before = snapshot(sim);
  sim.step();

  std::vector<Vec3> force(n), moment(n);
  std::uint32_t closed = 0;
  for (std::uint32_t a = 0; a < n; ++a)
    for (std::uint32_t b = a + 1; b < n; ++b) {
      const double ra = sim.particles().radius[idx(sim, a)], rb = sim.particles().radius[idx(sim, b)];
      const Vec3 d = before.x[b] - before.x[a];
      const double overlap = ra + rb - len(d);
      if (overlap < 0.0) continue;
      ++closed;
      const Vec3 nab = unit(d);
      const double la = ra - 0.5 * overlap, lb = rb - 0.5 * overlap, rbar = ra * rb / (ra + rb);
      const Vec3 u = -1.0 * cr(lb * spin0[b] + la * spin0[a], nab);
      const Vec3 fs = (-m.ks * dt) * (u - dt3(u, nab) * nab);
      const Vec3 theta = spin0[b] - spin0[a];
      const Vec3 mr = (-m.ks * rbar * rbar * dt) * (theta - dt3(theta, nab) * nab);
      const Vec3 fb = m.kn * overlap * nab + fs;
      force[b] += fb;
      force[a] -= fb;
      moment[b] += -lb * cr(nab, fs) + mr;
      moment[a] += -la * cr(nab, fs) - mr;
    }
  CHECK(closed == static_cast<std::uint32_t>(small));
  const BallBallContacts& bc = sim.ball_contacts();
  std::uint32_t longest_row = 0;
  for (std::uint32_t i = 0; i < n; ++i) longest_row = std::max(longest_row, bc.row_begin[i + 1] - bc.row_begin[i]);
  CHECK(longest_row >= static_cast<std::uint32_t>(small));  // the big ball owns all its contacts

  const double f_scale = m.kn * 1e-6, m_scale = f_scale * r * 1e-3;  // smallest normal force; a small moment
  double worst_force = 0.0, worst_moment = 0.0;
  Vec3 engine_total;
  for (std::uint32_t id = 0; id < n; ++id) {
    const std::uint32_t i = idx(sim, id);
    const double mass = sim.particles().mass[i], inertia = sim.particles().moment_of_inertia(i);
    const Vec3 f = (mass / dt) * (vel(sim, id) - before.v[id]);
    const Vec3 mo = (inertia / dt) * (spn(sim, id) - before.w[id]);
    engine_total += f;
    worst_force = std::max(worst_force, len(f - force[id]) / f_scale);
    worst_moment = std::max(worst_moment, len(mo - moment[id]) / std::max(len(moment[id]), m_scale));
  }
  CHECK(worst_force < 1e-6);
  CHECK(worst_moment < 1e-5);
  // Newton's third law over the whole set: the engine's internal loads cancel (to rounding of Δv).
  CHECK(len(engine_total) < 1e-6 * f_scale);
}
