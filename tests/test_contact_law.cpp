// Kernel-level verification of the contact law (docs/physics.md §0, §1.1–1.4, §9 (a)–(c)).
//
// Every expected value is computed here from the formulas of docs/physics.md, never copied from an output of
// the code. Conventions (§0): n points from piece 1 to piece 2; F_c and M_r act on piece 2, −F_c and −M_r
// on piece 1; overlap δ > 0 in compression; U̇ = velocity of piece 2 relative to piece 1 at x_c.
#include <cmath>

#include "kernels/contact_rolling_linear.hpp"
#include "kernels/contact_stiffness.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

namespace {

// Independent little helpers (the test does not rely on the kernels' own vector algebra for the
// expected values, except the trivial component-wise operators of vec3.hpp).
Vec3 cr(const Vec3& a, const Vec3& b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double dt3(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double len(const Vec3& a) { return std::sqrt(dt3(a, a)); }
Vec3 unit(const Vec3& a) { return (1.0 / len(a)) * a; }
double dist(const Vec3& a, const Vec3& b) { return len(a - b); }

/// Rodrigues rotation of v about the unit axis k by angle phi (exact).
Vec3 rotate(const Vec3& v, const Vec3& k, double phi) {
  const double c = std::cos(phi), s = std::sin(phi);
  return c * v + s * cr(k, v) + ((1.0 - c) * dt3(k, v)) * k;
}

double sphere_mass(double r, double rho) { return rho * 4.0 / 3.0 * kPi * r * r * r; }

constexpr double kRho = 2650.0;

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// 1. Deformability method (docs/physics.md §1.3): kn = π r̄² E*/L, ks = kn/κ*, kr = ks R̄².
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("deformability method gives kn = pi E* rbar^2 / L, ks = kn/kratio, kr = ks Rbar^2", "[physics][contact]") {
  MaterialPair m;
  m.emod = 7e8;
  m.kratio = 5.0;
  m.friction = 0.42;
  m.rolling_friction = 0.36;
  const double E = m.emod, kappa = m.kratio;

  SECTION("equal spheres: kn = pi E* R / 2, Rbar = R/2") {
    const double R = 1.5e-4;
    const double im = 1.0 / sphere_mass(R, kRho);
    const RollingLinearParams p = resolve_ball_ball(m, R, R, im, im);
    const double kn = kPi * E * R / 2.0;
    const double ks = kn / kappa;
    const double rbar = R / 2.0;
    CHECK(p.kn == Approx(kn).epsilon(1e-13));
    CHECK(p.ks == Approx(ks).epsilon(1e-13));
    CHECK(p.rolling_radius == Approx(rbar).epsilon(1e-13));
    CHECK(p.kr == Approx(ks * rbar * rbar).epsilon(1e-13));
    CHECK(p.friction == 0.42);
    CHECK(p.rolling_friction == 0.36);
    // docs/physics.md §1.3 table, R = 0.15 mm: kn = 1.65e5 N/m, ks = 3.30e4 N/m, kr = 1.86e-4 N m/rad (3 digits).
    CHECK(p.kn == Approx(1.65e5).epsilon(5e-3));
    CHECK(p.ks == Approx(3.30e4).epsilon(5e-3));
    CHECK(p.kr == Approx(1.86e-4).epsilon(5e-3));
    CHECK(p.normal_dashpot == 0.0);
    CHECK(p.shear_dashpot == 0.0);
  }

  SECTION("ball-wall: kn = pi E* R (twice the equal-ball value), Rbar = R") {
    const double R = 1.5e-4;
    const RollingLinearParams w = resolve_ball_wall(m, R, 1.0 / sphere_mass(R, kRho));
    const double kn = kPi * E * R;
    const double ks = kn / kappa;
    CHECK(w.kn == Approx(kn).epsilon(1e-13));
    CHECK(w.ks == Approx(ks).epsilon(1e-13));
    CHECK(w.rolling_radius == Approx(R).epsilon(1e-13));
    CHECK(w.kr == Approx(ks * R * R).epsilon(1e-13));
    CHECK(w.rolling_friction == 0.36);
    const RollingLinearParams b = resolve_ball_ball(m, R, R, 1.0, 1.0);
    CHECK(w.kn == Approx(2.0 * b.kn).epsilon(1e-13));
  }

  SECTION("unequal spheres: rbar = min(R1, R2), L = R1 + R2, Rbar = R1 R2/(R1 + R2), symmetric") {
    const double R1 = 2.0e-4, R2 = 0.5e-4;
    const double kn = kPi * E * R2 * R2 / (R1 + R2);
    const double ks = kn / kappa;
    const double rbar = R1 * R2 / (R1 + R2);
    for (const auto& p : {resolve_ball_ball(m, R1, R2, 1.0, 2.0), resolve_ball_ball(m, R2, R1, 2.0, 1.0)}) {
      CHECK(p.kn == Approx(kn).epsilon(1e-13));
      CHECK(p.ks == Approx(ks).epsilon(1e-13));
      CHECK(p.rolling_radius == Approx(rbar).epsilon(1e-13));
      CHECK(p.kr == Approx(ks * rbar * rbar).epsilon(1e-13));
    }
  }

  SECTION("emod = 0: the given kn, ks are used; kr is still ks Rbar^2") {
    MaterialPair f;
    f.kn = 1.0e5;
    f.ks = 3.0e4;
    const double R1 = 1e-3, R2 = 3e-3, rbar = R1 * R2 / (R1 + R2);
    const RollingLinearParams p = resolve_ball_ball(f, R1, R2, 1.0, 1.0);
    CHECK(p.kn == 1.0e5);
    CHECK(p.ks == 3.0e4);
    CHECK(p.kr == Approx(3.0e4 * rbar * rbar).epsilon(1e-13));
    const RollingLinearParams w = resolve_ball_wall(f, R1, 1.0);
    CHECK(w.kn == 1.0e5);
    CHECK(w.kr == Approx(3.0e4 * R1 * R1).epsilon(1e-13));
  }
}

// ---------------------------------------------------------------------------------------------------------
// Relative velocity at the contact point (docs/physics.md §1.1):
//   U̇ = [v2 + ω2 × (x_c − x2)] − [v1 + ω1 × (x_c − x1)],  x_c = x1 + arm1 n = x2 − arm2 n.
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("contact relative velocity is that of piece 2 relative to piece 1 at the contact point", "[physics][contact]") {
  const double R1 = 1.0e-3, R2 = 0.6e-3, delta = 2.0e-6;
  const Vec3 x1{0.1, -0.2, 0.3};
  const Vec3 n = unit(Vec3{0.3, -0.5, 0.8});
  const Vec3 x2 = x1 + (R1 + R2 - delta) * n;
  const ContactGeometry g{n, delta, R1 - 0.5 * delta, R2 - 0.5 * delta};
  const Vec3 xc = x1 + (R1 - 0.5 * delta) * n;
  const Vec3 v1{0.01, 0.02, -0.03}, v2{-0.02, 0.005, 0.04};
  const Vec3 w1{3.0, -1.0, 2.0}, w2{-4.0, 5.0, 0.5};
  const Vec3 expected = (v2 + cr(w2, xc - x2)) - (v1 + cr(w1, xc - x1));
  const Vec3 got = contact_relative_velocity(g, v1, w1, v2, w2);
  CHECK(dist(got, expected) < 1e-14 * len(expected));

  // Spin sign check with numbers: piece 1 below, n = +z, piece 1 spinning about +y carries its top point
  // along +x (ω × arm ẑ = ω arm x̂), so piece 2 moves along −x relative to it.
  const ContactGeometry gz{{0.0, 0.0, 1.0}, 0.0, 1e-3, 1e-3};
  const Vec3 u = contact_relative_velocity(gz, {}, {0.0, 10.0, 0.0}, {}, {});
  CHECK(u.x == Approx(-10.0 * 1e-3).epsilon(1e-14));
  CHECK(u.y == 0.0);
  CHECK(u.z == 0.0);
}

// ---------------------------------------------------------------------------------------------------------
// 2. Shear spring with the Coulomb limit (docs/physics.md §1.2, §9 (b)).
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("shear force grows as ks u up to mu P, then slides at mu P opposing the motion of piece 2",
          "[physics][contact]") {
  MaterialPair m;
  m.emod = 1e8;
  m.kratio = 2.5;
  m.friction = 0.4;
  const double R = 1e-3;
  const double mass = sphere_mass(R, kRho);
  const RollingLinearParams p = resolve_ball_ball(m, R, R, 1.0 / mass, 1.0 / mass);
  const double kn = kPi * m.emod * R / 2.0, ks = kn / m.kratio, mu = m.friction;

  const double P = 0.01;  // normal force, N
  const double delta = P / kn;
  const Vec3 n{0.0, 0.0, 1.0};
  const ContactGeometry g{n, delta, R - 0.5 * delta, R - 0.5 * delta};
  const Vec3 t = unit(Vec3{std::cos(0.5), std::sin(0.5), 0.0});  // direction of motion of piece 2
  const double V = 1e-3, dt = 1e-6, du = V * dt;                  // du = 1e-9 m per step
  const double u_slip = mu * P / ks;                              // ≈ 6.4e-8 m: slip after ~64 steps
  REQUIRE(u_slip > 20 * du);

  ContactHistory h;
  const Vec3 rel = contact_relative_velocity(g, {}, {}, V * t, {});
  REQUIRE(dist(rel, V * t) < 1e-15);

  bool slid = false;
  for (int k = 1; k <= 200; ++k) {
    const ContactForces f = rolling_linear_update(p, g, rel, {}, h, dt);
    const double u = k * du;
    const double fs_expected = std::min(ks * u, mu * P);
    // Normal part: kn δ = P exactly along +n (compression positive, acting on piece 2).
    CHECK(dt3(f.force_on_2, n) == Approx(P).epsilon(1e-12));
    CHECK(f.normal_force_spring == Approx(P).epsilon(1e-12));
    // Tangential part: magnitude min(ks u, μP), direction −t (opposes the motion of piece 2).
    const Vec3 fs = f.force_on_2 - dt3(f.force_on_2, n) * n;
    CHECK(dist(fs, -fs_expected * t) < 1e-9 * mu * P);
    CHECK(dist(h.shear_force, -fs_expected * t) < 1e-9 * mu * P);
    if (std::fabs(ks * u - mu * P) > 1e-6 * mu * P) CHECK(f.slip == (ks * u > mu * P));
    slid = slid || f.slip;
    // Moments about each centre: (x_c − x1) × (−F) on piece 1, (x_c − x2) × F on piece 2, i.e. −arm (n × F_s)
    // for both (M_r = 0 here since μr = 0).
    const Vec3 m1 = cr(g.arm1 * n, -1.0 * f.force_on_2);
    const Vec3 m2 = cr(-g.arm2 * n, f.force_on_2);
    CHECK(dist(f.moment_on_1, m1) < 1e-12 * R * mu * P);
    CHECK(dist(f.moment_on_2, m2) < 1e-12 * R * mu * P);
    // Sign with words: piece 1 is dragged along +t at its top, so it spins about n × t.
    CHECK(dt3(f.moment_on_1, cr(n, t)) > 0.0);
  }
  CHECK(slid);
  CHECK(len(h.shear_force) == Approx(mu * P).epsilon(1e-12));

  // Reversal: the spring unloads elastically by ks du per step from the sliding value, then slides the other way.
  const Vec3 rel_back = -1.0 * rel;
  for (int k = 1; k <= 200; ++k) {
    const ContactForces f = rolling_linear_update(p, g, rel_back, {}, h, dt);
    const double fs_along_t = std::min(-mu * P + ks * k * du, mu * P);
    CHECK(dist(h.shear_force, fs_along_t * t) < 1e-9 * mu * P);
    if (k == 1) CHECK_FALSE(f.slip);
  }
  CHECK(dt3(h.shear_force, t) == Approx(mu * P).epsilon(1e-12));
}

TEST_CASE("ball-wall shear: the wall force opposes the wall's motion, moment on the ball is arm n x (-F)",
          "[physics][contact]") {
  MaterialPair m;
  m.emod = 1e8;
  m.kratio = 2.0;
  m.friction = 0.3;
  const double R = 1e-3;
  const RollingLinearParams p = resolve_ball_wall(m, R, 1.0 / sphere_mass(R, kRho));
  const double kn = kPi * m.emod * R, ks = kn / m.kratio;
  const double P = 0.02, delta = P / kn;
  const Vec3 n{0.0, 0.0, -1.0};  // ball above a floor: normal from the ball (1) to the wall (2)
  const ContactGeometry g{n, delta, R - 0.5 * delta, 0.0};
  const Vec3 vwall{2e-3, 0.0, 0.0};
  const double dt = 1e-6;
  ContactHistory h;
  const Vec3 rel = contact_relative_velocity(g, {}, {}, vwall, {});
  for (int k = 1; k <= 10; ++k) {
    const ContactForces f = rolling_linear_update(p, g, rel, {}, h, dt);
    const Vec3 fs_expected{-ks * vwall.x * dt * k, 0.0, 0.0};  // far below μP = 6e-3 N
    CHECK(dist(f.force_on_2, P * n + fs_expected) < 1e-12 * P);
    CHECK_FALSE(f.slip);
    const Vec3 m_ball = cr(g.arm1 * n, -1.0 * f.force_on_2);  // the ball's bottom is dragged along +x
    CHECK(dist(f.moment_on_1, m_ball) < 1e-12 * R * P);
    CHECK(f.moment_on_1.y < 0.0);  // ẑ-down arm × (+x drag) → spin about −y
  }
}

// ---------------------------------------------------------------------------------------------------------
// 3. Rolling resistance (docs/physics.md §1.4, §9 (c)): M_r = −kr θ_b until μr R̄ F_n^l, then slips at the limit.
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("rolling moment grows as ks Rbar^2 theta up to mu_r Rbar Fn and opposes w2 - w1", "[physics][contact]") {
  MaterialPair m;
  m.emod = 1e8;
  m.kratio = 2.0;
  m.friction = 0.5;
  m.rolling_friction = 0.3;
  const double R = 1e-3;
  const double kn = kPi * m.emod * R / 2.0, ks = kn / m.kratio;
  const double rbar = R / 2.0, kr = ks * rbar * rbar, mur = m.rolling_friction;
  const RollingLinearParams p = resolve_ball_ball(m, R, R, 1.0, 1.0);
  const double P = 0.01, delta = P / kn;
  const Vec3 n{0.0, 0.0, 1.0};
  const ContactGeometry g{n, delta, R - 0.5 * delta, R - 0.5 * delta};
  const double M_lim = mur * rbar * P;
  const double dt = 1e-6;

  SECTION("bending: pure rolling of two equal balls (w1 = -w2), no shear") {
    const Vec3 b = unit(Vec3{std::cos(0.7), std::sin(0.7), 0.0});  // bending axis in the contact plane
    const double Omega = 2.0;                                         // rad/s: θ = 2e-6 rad per step
    const double theta_lim = M_lim / kr;                              // ≈ 1.5e-4 rad: ~76 steps
    REQUIRE(theta_lim > 20 * Omega * dt);
    const Vec3 w1 = (-0.5 * Omega) * b, w2 = (0.5 * Omega) * b;
    const Vec3 rel = contact_relative_velocity(g, {}, w1, {}, w2);
    REQUIRE(len(rel) < 1e-15);  // rolling without slip at the contact point
    ContactHistory h;
    bool slipped = false;
    for (int k = 1; k <= 300; ++k) {
      const ContactForces f = rolling_linear_update(p, g, rel, w2 - w1, h, dt);
      const double theta = k * Omega * dt;
      const double M = std::min(kr * theta, M_lim);
      CHECK(dist(h.rolling_moment, -M * b) < 1e-9 * M_lim);
      CHECK(dist(f.moment_on_2, -M * b) < 1e-9 * M_lim);  // no shear force, so only M_r
      CHECK(dist(f.moment_on_1, M * b) < 1e-9 * M_lim);
      CHECK(dt3(f.moment_on_2, w2 - w1) < 0.0);  // opposes the relative rotation
      CHECK(len(h.shear_force) < 1e-15);
      if (std::fabs(kr * theta - M_lim) > 1e-6 * M_lim) CHECK(f.rolling_slip == (kr * theta > M_lim));
      slipped = slipped || f.rolling_slip;
    }
    CHECK(slipped);
    CHECK(len(h.rolling_moment) == Approx(M_lim).epsilon(1e-12));
  }

  SECTION("twist about n produces no rolling moment; only the bending part of a mixed rotation counts") {
    ContactHistory h;
    for (int k = 0; k < 50; ++k) rolling_linear_update(p, g, {}, Vec3{0.0, 0.0, 5.0}, h, dt);
    CHECK(len(h.rolling_moment) == 0.0);
    const Vec3 mixed{1.0, -0.5, 7.0};  // bending part (1, −0.5, 0)
    ContactHistory h2;
    const int steps = 10;
    for (int k = 0; k < steps; ++k) rolling_linear_update(p, g, {}, mixed, h2, dt);
    const Vec3 expected = (-kr * steps * dt) * Vec3{1.0, -0.5, 0.0};
    REQUIRE(len(expected) < M_lim);
    CHECK(dist(h2.rolling_moment, expected) < 1e-12 * len(expected));
    CHECK(h2.rolling_moment.z == 0.0);
  }

  SECTION("mu_r = 0 (linear model) gives no rolling moment and clears a stored one") {
    MaterialPair lin = m;
    lin.rolling_friction = 0.0;
    const RollingLinearParams q = resolve_ball_ball(lin, R, R, 1.0, 1.0);
    ContactHistory h;
    h.rolling_moment = {1e-7, -2e-7, 0.0};
    const Vec3 w1{0.0, -3.0, 0.0}, w2{0.0, 3.0, 0.0};
    const ContactForces f = rolling_linear_update(q, g, contact_relative_velocity(g, {}, w1, {}, w2), w2 - w1, h, dt);
    CHECK(len(h.rolling_moment) == 0.0);
    CHECK(len(f.moment_on_1) == 0.0);
    CHECK(len(f.moment_on_2) == 0.0);
  }

  SECTION("unequal balls: the limit is mu_r Rbar Fn with Rbar = R1 R2/(R1+R2), not min(R1, R2)") {
    const double R1 = 1e-3, R2 = 3e-3, rb = R1 * R2 / (R1 + R2);
    const RollingLinearParams q = resolve_ball_ball(m, R1, R2, 1.0, 1.0);
    const double kn2 = kPi * m.emod * R1 * R1 / (R1 + R2);
    const double P2 = 0.01, d2 = P2 / kn2;
    const ContactGeometry g2{n, d2, R1 - 0.5 * d2, R2 - 0.5 * d2};
    ContactHistory h;
    const Vec3 spin{0.0, 50.0, 0.0};
    for (int k = 0; k < 400; ++k) rolling_linear_update(q, g2, {}, spin, h, dt);
    CHECK(h.rolling_moment.y == Approx(-mur * rb * P2).epsilon(1e-12));
  }
}

// ---------------------------------------------------------------------------------------------------------
// 4. Transport of the history vectors through a rigid rotation of the pair (docs/physics.md §1.1, Q2).
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("transport keeps |Fs|, |Mr|, keeps them in the contact plane and rotates them with the pair",
          "[physics][contact]") {
  const Vec3 n0 = unit(Vec3{0.2, -0.3, 0.9});
  // A pair rotating rigidly with angular velocity Ω: both pieces spin with Ω, the normal turns with Ω.
  // Per step: rotation vector θ = Ω Δt; tilt = n_old × n_new (the part of θ normal to n), twist =
  // ½ Δt (ω1 + ω2)·n = Δt Ω·n (the part along n).
  struct Case {
    const char* name;
    Vec3 axis;
  };
  const Vec3 perp = unit(cr(n0, Vec3{1.0, 0.0, 0.0}));
  // Step angles: 1e-5 and 2e-4 rad (quasi-static range) and 2e-3 rad (beyond |a| = 1e-3, where a first-order
  // transport would need an exact rotation; the second-order one of docs/physics.md §1.1 must stay accurate).
  for (const double step_angle : {1e-5, 2e-4, 2e-3}) {
    for (const Case& c : {Case{"tilt only (axis in the contact plane)", perp}, Case{"twist only (axis = n)", n0},
                          Case{"general axis", unit(Vec3{0.7, 0.4, -0.2})}}) {
      INFO(c.name << ", step " << step_angle << " rad");
      const double total = 0.2;  // rad
      const int steps = static_cast<int>(std::lround(total / step_angle));
      // Two history vectors in the initial contact plane (not parallel to each other or to the axis).
      const Vec3 e1 = unit(cr(n0, Vec3{0.3, 1.0, -0.4}));
      const Vec3 e2 = cr(n0, e1);
      const Vec3 fs0 = 0.7e-3 * e1 + 0.4e-3 * e2;
      const Vec3 mr0 = -2e-7 * e1 + 5e-7 * e2;
      Vec3 fs = fs0, mr = mr0;
      Vec3 n_old = n0;
      double worst_norm = 0.0, worst_plane = 0.0;
      for (int k = 1; k <= steps; ++k) {
        const Vec3 n_new = rotate(n0, c.axis, k * step_angle);
        const Vec3 tilt = cr(n_old, n_new);
        const double twist = step_angle * dt3(c.axis, n_new);
        const Vec3 b = frame_rotation(n_new, tilt, twist);
        transport_to_contact_plane(fs, n_new, b);
        transport_to_contact_plane(mr, n_new, b);
        worst_norm = std::max({worst_norm, std::fabs(len(fs) / len(fs0) - 1.0), std::fabs(len(mr) / len(mr0) - 1.0)});
        worst_plane = std::max({worst_plane, std::fabs(dt3(fs, n_new)) / len(fs), std::fabs(dt3(mr, n_new)) / len(mr)});
        n_old = n_new;
      }
      // |Fs|, |Mr| kept to 1e-12 (rounding) in the quasi-static range. A frame rotation of |b| per step may
      // change |v| by O(|b|⁴) per step (second-order expansion; re-projection after the tilt), so the bound
      // grows as steps·|b|⁴: 1e-12 at 1e-5 rad, 2.6e-12 at 2e-4 rad, 1.6e-9 at 2e-3 rad per step.
      const double norm_bound = 1e-12 + steps * std::pow(step_angle, 4);
      CHECK(worst_norm < norm_bound);
      CHECK(worst_plane < 1e-12);
      const Vec3 fs_exact = rotate(fs0, c.axis, steps * step_angle), mr_exact = rotate(mr0, c.axis, steps * step_angle);
      CHECK(dist(fs, fs_exact) / len(fs0) < 1e-6);
      CHECK(dist(mr, mr_exact) / len(mr0) < 1e-6);
      // Not vacuous: the vectors did turn (0.2 rad about an axis partly out of the plane: > 0.05 relative).
      CHECK(dist(fs_exact, fs0) / len(fs0) > 0.05);
    }
  }
}

TEST_CASE("transport: zero vector stays zero; a vector along the tilt axis is unchanged", "[physics][contact]") {
  Vec3 z{};
  transport_to_contact_plane(z, {0.0, 0.0, 1.0}, frame_rotation({0.0, 0.0, 1.0}, {1e-3, 0.0, 0.0}, 1e-3));
  CHECK(len(z) == 0.0);
  // n turns from z towards y about the x axis: a vector along x is on the rotation axis.
  const double a = 1e-4;
  const Vec3 n_new{0.0, -std::sin(a), std::cos(a)};
  Vec3 v{2.0, 0.0, 0.0};
  transport_to_contact_plane(v, n_new, frame_rotation(n_new, cr(Vec3{0.0, 0.0, 1.0}, n_new), 0.0));
  CHECK(dist(v, Vec3{2.0, 0.0, 0.0}) < 1e-15);
  // A vector along y (normal to the axis) turns with the normal: y → (0, cos a, sin a).
  Vec3 y{0.0, 1.0, 0.0};
  transport_to_contact_plane(y, n_new, frame_rotation(n_new, cr(Vec3{0.0, 0.0, 1.0}, n_new), 0.0));
  CHECK(dist(y, Vec3{0.0, std::cos(a), std::sin(a)}) < 1e-12);
}

// ---------------------------------------------------------------------------------------------------------
// 5. Dashpots (docs/physics.md §1.2): cn = 2 βn sqrt(m_c kn), cs = 2 βs sqrt(m_c ks); F_n = kn δ − cn U̇_n.
// ---------------------------------------------------------------------------------------------------------
TEST_CASE("dashpots: cn = 2 beta_n sqrt(m_c kn), Fn = kn delta - cn un, mode 1 clips tension", "[physics][contact]") {
  MaterialPair m;
  m.emod = 1e8;
  m.kratio = 2.0;
  m.friction = 0.5;
  m.rolling_friction = 0.2;
  m.normal_damping_ratio = 0.3;
  m.shear_damping_ratio = 0.2;
  const double R1 = 1e-3, R2 = 0.8e-3;
  const double m1 = sphere_mass(R1, kRho), m2 = sphere_mass(R2, kRho);
  const double mc = m1 * m2 / (m1 + m2);
  const double kn = kPi * m.emod * R2 * R2 / (R1 + R2), ks = kn / m.kratio;
  const double cn = 2.0 * 0.3 * std::sqrt(mc * kn), cs = 2.0 * 0.2 * std::sqrt(mc * ks);
  const RollingLinearParams p = resolve_ball_ball(m, R1, R2, 1.0 / m1, 1.0 / m2);
  CHECK(p.normal_dashpot == Approx(cn).epsilon(1e-13));
  CHECK(p.shear_dashpot == Approx(cs).epsilon(1e-13));
  // Ball–wall: m_c = m_ball, kn = π E* R.
  const RollingLinearParams w = resolve_ball_wall(m, R1, 1.0 / m1);
  CHECK(w.normal_dashpot == Approx(2.0 * 0.3 * std::sqrt(m1 * kPi * m.emod * R1)).epsilon(1e-13));
  CHECK(w.shear_dashpot == Approx(2.0 * 0.2 * std::sqrt(m1 * kPi * m.emod * R1 / m.kratio)).epsilon(1e-13));

  const double P = 0.01, delta = P / kn;
  const Vec3 n = unit(Vec3{1.0, 1.0, 0.5});
  const ContactGeometry g{n, delta, R1 - 0.5 * delta, R2 - 0.5 * delta};
  const double dt = 1e-7;

  SECTION("approach adds cn |un|, separation subtracts it; the spring part is reported separately") {
    for (double un : {-0.05, 0.02}) {
      ContactHistory h;
      const ContactForces f = rolling_linear_update(p, g, un * n, {}, h, dt);
      CHECK(dt3(f.force_on_2, n) == Approx(kn * delta - cn * un).epsilon(1e-12));
      CHECK(f.normal_force_spring == Approx(kn * delta).epsilon(1e-12));
      CHECK(len(f.force_on_2 - dt3(f.force_on_2, n) * n) < 1e-15);
    }
  }

  SECTION("fast separation: mode 0 keeps the tensile total, modes 1 and 3 clip it at zero") {
    const double un = 3.0 * kn * delta / cn;  // kn δ − cn un = −2 kn δ < 0
    for (int mode : {kDashpotFull, kDashpotNoTension, kDashpotNoSlipShear, kDashpotNoTensionNoSlip}) {
      INFO("dashpot mode " << mode);
      RollingLinearParams q = p;
      q.dashpot_mode = mode;
      ContactHistory h;
      const ContactForces f = rolling_linear_update(q, g, un * n, {}, h, dt);
      const double expected = (mode & kDashpotNoTension) ? 0.0 : kn * delta - cn * un;
      CHECK(dt3(f.force_on_2, n) == Approx(expected).margin(1e-15));
    }
  }

  SECTION("shear dashpot: Fs = -ks us dt - cs us; mode 2 drops the dashpot while slipping") {
    const Vec3 t = unit(cr(n, Vec3{0.0, 0.0, 1.0}));
    const double V = 1e-3;  // ks V dt ≪ μ kn δ: elastic
    ContactHistory h;
    const ContactForces f = rolling_linear_update(p, g, V * t, {}, h, dt);
    CHECK(dist(f.force_on_2, P * n - (ks * V * dt + cs * V) * t) < 1e-12 * P);
    CHECK_FALSE(f.slip);
    // Slipping (large increment): the spring sits at μ kn δ; mode 0 adds the dashpot, mode 2 does not.
    const double Vbig = 10.0 * m.friction * P / (ks * dt);
    for (int mode : {kDashpotFull, kDashpotNoSlipShear}) {
      INFO("dashpot mode " << mode);
      RollingLinearParams q = p;
      q.dashpot_mode = mode;
      ContactHistory hs;
      const ContactForces fs = rolling_linear_update(q, g, Vbig * t, {}, hs, dt);
      CHECK(fs.slip);
      const double tang = m.friction * P + (mode == kDashpotNoSlipShear ? 0.0 : cs * Vbig);
      CHECK(dist(fs.force_on_2, P * n - tang * t) < 1e-12 * tang);
    }
  }

  SECTION("the shear and rolling limits use the spring normal force, not the dashpot-augmented one") {
    const Vec3 t = unit(cr(n, Vec3{0.0, 0.0, 1.0}));
    const double un = -0.05;  // approach: total normal force larger than kn δ
    ContactHistory h;
    const ContactForces f = rolling_linear_update(p, g, un * n + 1e3 * t, 1e5 * t, h, dt);
    CHECK(f.slip);
    CHECK(f.rolling_slip);
    CHECK(len(h.shear_force) == Approx(m.friction * kn * delta).epsilon(1e-12));
    CHECK(len(h.rolling_moment) == Approx(m.rolling_friction * (R1 * R2 / (R1 + R2)) * kn * delta).epsilon(1e-12));
  }
}
