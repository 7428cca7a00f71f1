/// @file bench_rings.cpp
/// @brief The stacked-ring simple-shear cell at production size: 10 shear rings (CGAL meshes, 128 facets
/// around) around ~31,000 balls (d = 1.5 mm, ×5 Cuxhaven d50) in a 70 mm × 28.6 mm cylinder.
/// BM_MeshCandidates: ball–facet detection (facet grid + candidate rows), items = balls.
/// BM_StepWithRings / BM_StepWithoutRings: the full step with and without the ring walls (the issue's
/// budget is ≤ 1.5× for the rings); items = particle-steps.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>

#include "runtime/geometry/wall_mesh.hpp"
#include "runtime/parallel.hpp"
#include "runtime/simulation.hpp"

namespace {

using namespace grainlab;

constexpr double kRadius = 0.035, kHeight = 0.0286, kBall = 0.75e-3;

/// Balls on a simple cubic lattice, slightly overlapping (Z ≈ 6 as in a dense packing), inside the rings,
/// and a layer of balls touching the rings' inner faces.
std::unique_ptr<Simulation> ring_cell(bool with_rings) {
  ParticleStore store;
  const double s = 1.999 * kBall;
  for (double z = kBall; z < kHeight - kBall; z += s)
    for (double y = -kRadius; y < kRadius; y += s)
      for (double x = -kRadius; x < kRadius; x += s)
        if (std::hypot(x, y) < kRadius - 3.0 * kBall) store.add({x, y, z}, kBall, 2650.0);
  // A layer pressed onto the rings (as in a dense packing, ~2,800 balls touch the side wall).
  const int around = static_cast<int>(2.0 * 3.14159265358979 * kRadius / s);
  for (double z = kBall; z < kHeight - kBall; z += s)
    for (int k = 0; k < around; ++k) {
      const double a = 2.0 * 3.14159265358979 * k / around;
      const double rho = kRadius - 0.999 * kBall;
      store.add({rho * std::cos(a), rho * std::sin(a), z}, kBall, 2650.0);
    }
  MaterialTable mat;
  MaterialPair bb;
  bb.emod = 700e6; bb.kratio = 5.0; bb.friction = 0.42; bb.rolling_friction = 0.36;
  MaterialPair bw;
  bw.emod = 1.5e9; bw.kratio = 5.0; bw.friction = 0.1;
  mat.ball_ball = {bb};
  mat.ball_wall = {bw};
  SimulationSettings st;
  st.timestep = 2e-7;  // fixed, so both cases take the same steps (≈ 0.2 of the ring contacts' stability limit)
  st.local_damping = 0.7;
  st.skin = 0.1 * kBall;
  auto sim = std::make_unique<Simulation>(std::move(store), mat, st);
  sim->add_plane({0, 0, 0}, {0, 0, 1});
  sim->add_plane({0, 0, kHeight}, {0, 0, -1});
  if (with_rings)
    for (int k = 0; k < 10; ++k) {
      ShearRingSpec ring;
      ring.base = {0.0, 0.0, k * kHeight / 10.0};
      ring.inner_radius = kRadius;
      ring.width = 0.005;
      ring.height = kHeight / 10.0;
      ring.facets_around = 128;
      const TriangleMesh mesh = make_shear_ring_mesh(ring);
      sim->add_mesh_wall(mesh.vertices, mesh.triangles, ring.base);
      sim->set_mesh_wall_velocity(static_cast<std::uint32_t>(k), {1e-3 * k / 9.0, 0.0, 0.0});  // laminar shear
    }
  for (int s = 0; s < 50; ++s) sim->step();
  return sim;
}

void BM_MeshCandidates(benchmark::State& state) {
  const std::unique_ptr<Simulation> sim = ring_cell(true);
  ThreadLimit limit(static_cast<std::size_t>(state.range(0)));
  MeshWalls meshes = sim->mesh_walls();
  BallMeshContacts rows;
  double r_max = kBall;
  for (auto _ : state) {
    meshes.build_grid(r_max + sim->settings().skin);
    build_mesh_rows(sim->particles().view(), meshes, sim->settings().skin, rows);
    benchmark::DoNotOptimize(rows.facet.data());
  }
  state.SetItemsProcessed(state.iterations() * sim->particles().size());
  state.counters["facets"] = meshes.facet_count();
  state.counters["ball_mesh_contacts"] = rows.size();
  state.counters["balls"] = sim->particles().size();
}

void step_case(benchmark::State& state, bool with_rings) {
  const std::unique_ptr<Simulation> sim = ring_cell(with_rings);
  ThreadLimit limit(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) sim->step();
  state.SetItemsProcessed(state.iterations() * sim->particles().size());
  state.counters["balls"] = sim->particles().size();
  state.counters["mesh_contacts"] = sim->mesh_contacts().size();
}

void BM_StepWithRings(benchmark::State& state) { step_case(state, true); }
void BM_StepWithoutRings(benchmark::State& state) { step_case(state, false); }

BENCHMARK(BM_MeshCandidates)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_StepWithRings)->ArgName("threads")->Arg(1)->Arg(2)->Iterations(200)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_StepWithoutRings)->ArgName("threads")->Arg(1)->Arg(2)->Iterations(200)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
