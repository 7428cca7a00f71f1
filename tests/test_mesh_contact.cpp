// Ball–mesh contacts (docs/physics.md §3.5): closest-point features, edge/vertex ownership, one contact per
// (ball, wall) at shared edges and vertices, force against a faceted cylinder, continuous shear across facets.
#include <array>
#include <map>
#include <cmath>
#include <random>
#include <vector>

#include "runtime/diagnostics.hpp"
#include "runtime/geometry/wall_mesh.hpp"
#include "runtime/simulation.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

namespace {

using Triangles = std::vector<std::array<std::uint32_t, 3>>;

/// The inner face of a faceted cylinder about the z axis from the CGAL geometry module (n around, m high).
void faceted_cylinder(double radius, double z0, double z1, int n, int m, std::vector<Vec3>& v, Triangles& t) {
  const TriangleMesh mesh = make_cylinder_mesh({0.0, 0.0, z0}, radius, z1 - z0, GrainSide::inside,
                                               static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(m));
  v = mesh.vertices;
  t = mesh.triangles;
}

/// A flat square [−L, L]² at height z split into a k × k grid of squares, two triangles each.
void flat_grid(double half, double z, int k, std::vector<Vec3>& v, Triangles& t) {
  v.clear();
  t.clear();
  for (int j = 0; j <= k; ++j)
    for (int i = 0; i <= k; ++i) v.push_back({-half + 2 * half * i / k, -half + 2 * half * j / k, z});
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < k; ++i) {
      const auto p = static_cast<std::uint32_t>(j * (k + 1) + i);
      const auto s = static_cast<std::uint32_t>(k + 1);
      t.push_back({p, p + 1, p + 1 + s});
      t.push_back({p, p + 1 + s, p + s});
    }
}

struct OneBall {
  double radius = 1e-3, density = 2650.0, emod = 1e8, friction = 0.5;
  Simulation make(const Vec3& x, const Vec3& gravity, double damping = 0.7) const {
    ParticleStore s;
    s.add(x, radius, density);
    MaterialTable mat;
    MaterialPair m;
    m.emod = emod;
    m.kratio = 2.0;
    m.friction = friction;
    mat.ball_ball = {m};
    mat.ball_wall = {m};
    SimulationSettings st;
    st.auto_timestep = true;
    st.skin = 0.2 * radius;
    st.local_damping = damping;
    st.gravity = gravity;
    return Simulation(std::move(s), mat, st);
  }
  double mass() const { return density * 4.0 / 3.0 * kPi * radius * radius * radius; }
};

}  // namespace

TEST_CASE("closest point on a triangle reports the right feature and distance", "[mesh_contact]") {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  CHECK(closest_point_on_triangle({0.2, 0.2, 1}, a, b, c).feature == kFeatureFace);
  CHECK(closest_point_on_triangle({0.5, -1, 0.3}, a, b, c).feature == kFeatureEdge0);
  CHECK(closest_point_on_triangle({1, 1, 0.3}, a, b, c).feature == kFeatureEdge1);
  CHECK(closest_point_on_triangle({-1, 0.5, 0.3}, a, b, c).feature == kFeatureEdge2);
  CHECK(closest_point_on_triangle({-1, -1, 0}, a, b, c).feature == kFeatureVertex0);
  CHECK(closest_point_on_triangle({2, -0.5, 0}, a, b, c).feature == kFeatureVertex1);
  CHECK(closest_point_on_triangle({-0.5, 2, 0}, a, b, c).feature == kFeatureVertex2);
  // Distance against dense sampling of the triangle.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 p{u(rng), u(rng), u(rng)};
    const double d = norm(closest_point_on_triangle(p, a, b, c).point - p);
    double best = INFINITY;
    for (int i = 0; i <= 200; ++i)
      for (int j = 0; i + j <= 200; ++j) best = std::min(best, norm(Vec3{i / 200.0, j / 200.0, 0} - p));
    REQUIRE(d <= best + 1e-12);
    REQUIRE(d >= best - 0.01);
  }
}

TEST_CASE("every shared edge and vertex of a mesh has exactly one owner", "[mesh_contact]") {
  std::vector<Vec3> v;
  Triangles t;
  faceted_cylinder(0.05, 0.0, 0.03, 64, 4, v, t);
  MeshWalls meshes;
  meshes.add(v, t, 0, {});
  std::vector<int> vertex_owners(v.size(), 0);
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> edge_owners, edge_uses;
  for (const FacetRef& f : meshes.facets)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t p = f.vertex[k], q = f.vertex[(k + 1) % 3];
      const auto key = std::make_pair(std::min(p, q), std::max(p, q));
      ++edge_uses[key];
      edge_owners[key] += (f.owner_mask >> k) & 1u;
      vertex_owners[f.vertex[k]] += (f.owner_mask >> (3 + k)) & 1u;
    }
  for (int o : vertex_owners) REQUIRE(o == 1);
  int shared = 0;
  for (const auto& [key, owners] : edge_owners) {
    REQUIRE(owners == 1);
    shared += edge_uses[key] == 2;
  }
  CHECK(shared == 64 * 4 * 3 - 64);  // interior edges of an open 64 × 4 cylinder band
}

TEST_CASE("a ball on a shared convex edge or vertex gets exactly one contact of the true overlap", "[mesh_contact]") {
  // A ball outside the faceted cylinder, pressed onto a vertical edge (convex from outside) and onto a vertex.
  std::vector<Vec3> v;
  Triangles t;
  const double Rc = 0.01;
  faceted_cylinder(Rc, -0.005, 0.005, 16, 2, v, t);
  OneBall ball;
  const double overlap = 1e-6;
  for (double z : {0.0013, 0.0}) {  // 0.0: on the ring of vertices at mid-height
    const Vec3 x{Rc + ball.radius - overlap, 0.0, z};  // vertex 0 of every ring lies at angle 0
    Simulation sim = ball.make(x, {});
    sim.add_mesh_wall(v, t, {});
    sim.run(1);  // with the contact records, which diagnostics read
    const Diagnostics d = compute_diagnostics(sim);
    REQUIRE(d.wall_contacts == 1);
    REQUIRE(sim.mesh_wall_load(0).contacts == 1);
    const double kn = kPi * ball.emod * ball.radius;
    REQUIRE(norm(sim.mesh_wall_load(0).force) == Approx(kn * overlap).epsilon(1e-6));
    // the force on the wall points radially outward (away from the ball... the ball is outside: inward)
    REQUIRE(sim.mesh_wall_load(0).force.x < 0.0);
  }
}

TEST_CASE("a ball pressed against a 64-facet cylinder feels the applied force everywhere, edges included", "[mesh_contact]") {
  // Ball inside the cylinder, pushed outward by a radial body force m g; after damping the wall carries
  // exactly m g whether the ball sits mid-facet, on a vertical edge, on a ring of vertices or on a vertex.
  std::vector<Vec3> v;
  Triangles t;
  const double Rc = 0.02, g = 50.0;
  faceted_cylinder(Rc, -0.004, 0.004, 64, 4, v, t);
  OneBall ball;
  const double step = 2.0 * kPi / 64.0;
  for (double angle : {0.0, 0.25 * step, 0.5 * step, 7.0 * step, 7.5 * step, 0.9 * step}) {
    for (double z : {0.0, 0.001, 0.002}) {  // z = 0 and 0.002: rings of vertices
      const Vec3 er{std::cos(angle), std::sin(angle), 0.0};
      // start just inside the inscribed polygon (no initial overlap) and let the body force press it on
      Simulation sim = ball.make((Rc * std::cos(kPi / 64.0) - ball.radius - 1e-7) * er + Vec3{0, 0, z}, g * er);
      sim.add_mesh_wall(v, t, {});
      sim.run(3000);
      INFO("angle " << angle << " z " << z);
      const WallLoad& load = sim.mesh_wall_load(0);
      REQUIRE(load.contacts == 1);
      REQUIRE(norm(load.force) == Approx(ball.mass() * g).epsilon(0.01));
      REQUIRE(dot(load.force, er) > 0.99 * ball.mass() * g);
      REQUIRE(load.radial_force == Approx(dot(load.force, er)).epsilon(1e-3));
    }
  }
}

TEST_CASE("a ball dragged across many facets keeps a continuous shear force at the sliding limit", "[mesh_contact]") {
  // Flat 32 × 32-square mesh (0.25 mm squares) moving at constant speed under a ball pressed down by gravity: the shear force
  // rises to μ m g and stays there across facet boundaries (no jump, no reset of the history).
  std::vector<Vec3> v;
  Triangles t;
  flat_grid(0.004, 0.0, 32, v, t);
  OneBall ball;
  const double g = 20.0;
  Simulation sim = ball.make({-0.0025, -0.0011, ball.radius - 1e-7}, {0, 0, -g}, 0.7);
  sim.add_mesh_wall(v, t, {}, {0.0, 0.0, 0.0});
  sim.run(2000);  // settle
  // Hold the ball in x (it would be dragged along) by resetting its velocity, move the mesh in +x.
  sim.set_mesh_wall_velocity(0, {0.05, 0.0, 0.0});
  const double limit = ball.friction * ball.mass() * g;
  double previous = 0.0, max_jump = 0.0;
  int sliding_steps = 0, facets_crossed = 0;
  double x_wall = 0.0;
  for (int s = 0; s < 6000; ++s) {
    ParticleStore& p = sim.particles_for_setup();
    p.vx[0] = 0.0; p.vy[0] = 0.0; p.wx[0] = 0.0; p.wy[0] = 0.0; p.wz[0] = 0.0;
    sim.step();
    x_wall += 0.05 * sim.timestep();
    const double ft = std::hypot(sim.mesh_wall_load(0).force.x, sim.mesh_wall_load(0).force.y);
    // The spring reaches the limit within a step (ks V Δt ≫ μ m g); from then on it must stay there.
    if (ft > 0.99 * limit && previous > 0.99 * limit) {
      ++sliding_steps;
      max_jump = std::max(max_jump, std::fabs(ft - previous));
    }
    if (s > 10) REQUIRE(ft > 0.99 * limit);  // a history reset at a facet boundary would drop it to ~0
    previous = ft;
    REQUIRE(sim.mesh_wall_load(0).contacts == 1);
  }
  facets_crossed = static_cast<int>(x_wall / (0.008 / 32));
  INFO("wall moved " << x_wall << " m, " << facets_crossed << " squares");
  REQUIRE(facets_crossed >= 2);
  REQUIRE(sliding_steps > 1000);
  REQUIRE(previous == Approx(limit).epsilon(0.01));
  REQUIRE(max_jump < 0.01 * limit);
  // the force on the wall opposes... the ball drags the wall back: force on the wall along −x
  REQUIRE(sim.mesh_wall_load(0).force.x < 0.0);
}

TEST_CASE("a mesh wall with a radial rate changes its radius and moves its surface at that rate", "[mesh_contact]") {
  std::vector<Vec3> v;
  Triangles t;
  const double Rc = 0.01, rate = -0.02;
  faceted_cylinder(Rc, 0.0, 0.004, 32, 2, v, t);
  OneBall ball;
  Simulation sim = ball.make({0.0, 0.0, 0.002}, {});
  sim.add_mesh_wall(v, t, {});
  sim.set_mesh_wall_radial_rate(0, rate, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0});
  sim.run(200);
  const double change = rate * sim.time();
  REQUIRE(sim.mesh_wall(0).radius_change == Approx(change).epsilon(1e-9));
  for (const Vec3& p : sim.mesh_walls().vertices) REQUIRE(std::hypot(p.x, p.y) == Approx(Rc + change).epsilon(1e-9));
  const Vec3 q{0.5 * Rc, 0.0, 0.001};
  const Vec3 u = mesh_surface_velocity(sim.mesh_wall(0), q);
  REQUIRE(u.x == Approx(rate));
  REQUIRE(u.y == Approx(0.0).margin(1e-15));
}

TEST_CASE("a mesh wall group moves with its prescribed velocity, except along fixed axes", "[mesh_contact]") {
  std::vector<Vec3> v;
  Triangles t;
  faceted_cylinder(0.01, 0.0, 0.004, 16, 1, v, t);
  OneBall ball;
  Simulation sim = ball.make({0.0, 0.0, 0.002}, {});
  sim.add_mesh_wall(v, t, {0.0, 0.0, 0.0});
  sim.set_mesh_wall_fixed_axes(0, false, false, true);
  sim.set_mesh_wall_velocity(0, {0.01, -0.02, 0.5});
  sim.run(100);
  const Vec3 moved = sim.mesh_wall(0).reference_point;
  REQUIRE(moved.x == Approx(0.01 * sim.time()));
  REQUIRE(moved.y == Approx(-0.02 * sim.time()));
  REQUIRE(moved.z == 0.0);
  REQUIRE(sim.mesh_walls().vertices[0].x == Approx(v[0].x + 0.01 * sim.time()));
}
