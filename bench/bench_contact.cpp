/// @file bench_contact.cpp
/// @brief Contact force passes of the warmed-up dense box, run as Simulation::compute_contact_forces
/// runs them: ball_ball_force_pass over all owners and ball_plane_force_pass over all wall candidates,
/// each through parallel_for_blocks. Items = contact-list entries (candidates) the pass visits.
///
/// Positions and velocities stay those of the prototype; the contact lists (history, overlaps, loads)
/// are private copies, so the shear and rolling histories keep evolving from iteration to iteration as
/// in a run with the bodies held at one configuration (the mix of elastic / sliding contacts stays
/// realistic).
#include <benchmark/benchmark.h>

#include <vector>

#include "bench/bench_common.hpp"

namespace {

using namespace grainlab;
using namespace grainlab::bench;

/// The pass of an ordinary step (per-ball sums, no per-contact records) or, with `with_records`, of a step
/// whose contacts are read afterwards.
void ball_ball_force_pass_case(benchmark::State& state, bool with_records) {
  const DenseBox* box = dense_box(state.range(0), state);
  if (!box) return;
  ThreadLimit limit(static_cast<std::size_t>(state.range(1)));
  const Simulation& sim = *box->sim;
  const ParticleView pv = sim.particles().view();  // the pass only reads particles
  const MaterialTableView mat = sim.materials().view();
  BallBallContacts bc = sim.ball_contacts();
  const double dt = sim.timestep();
  for (auto _ : state) {
    ball_ball_pass_all(pv, mat, bc, dt, with_records);
    benchmark::ClobberMemory();
  }
  const auto candidates = static_cast<std::int64_t>(bc.size());
  const auto closed = static_cast<double>(active_ball_contacts(bc));
  state.SetItemsProcessed(state.iterations() * candidates);
  report_case(state, *box);
  state.counters["candidates"] = static_cast<double>(candidates);
  state.counters["active_fraction"] = candidates ? closed / static_cast<double>(candidates) : 0.0;
  // Closed contacts per second, the figure other codes usually quote for a force pass.
  state.counters["active_contacts_rate"] =
      benchmark::Counter(closed * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_BallBallForcePass(benchmark::State& state) { ball_ball_force_pass_case(state, false); }
void BM_BallBallForcePassWithRecords(benchmark::State& state) { ball_ball_force_pass_case(state, true); }

void BM_BallPlaneForcePass(benchmark::State& state) {
  const DenseBox* box = dense_box(state.range(0), state);
  if (!box) return;
  ThreadLimit limit(static_cast<std::size_t>(state.range(1)));
  const Simulation& sim = *box->sim;
  const ParticleView pv = sim.particles().view();
  const MaterialTableView mat = sim.materials().view();
  std::vector<PlaneWall> planes;
  for (std::uint32_t w = 0; w < sim.wall_count(); ++w) planes.push_back(sim.plane(w));
  BallWallContacts wc = sim.wall_contacts();
  const double dt = sim.timestep();
  for (auto _ : state) {
    ball_plane_pass_all(pv, mat, planes, wc, dt);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(wc.size()));
  report_case(state, *box);
  state.counters["wall_candidates"] = static_cast<double>(wc.size());
  state.counters["wall_contacts"] = static_cast<double>(box->wall_contacts);
}

BENCHMARK(BM_BallBallForcePass)->Apply(case_args)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BallBallForcePassWithRecords)->Apply(case_args)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BallPlaneForcePass)->Apply(case_args)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
