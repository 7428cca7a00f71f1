/// @file bench_step.cpp
/// @brief Gather + integrate of the warmed-up dense box, and the full Simulation::step() (rebuilds,
/// force passes, wall loads, gather + integrate, wall motion) at 1 and 2 threads.
///
/// BM_Step runs a fixed number of steps from a copy of the warmed-up prototype, so every run does the
/// same deterministic work (same neighbour rebuilds, whatever the thread count); items = particle-steps,
/// so items_per_second is the particle-steps per second of bench/README.md.
#include <benchmark/benchmark.h>

#include "bench/bench_common.hpp"

namespace {

using namespace grainlab;
using namespace grainlab::bench;

/// gather_and_integrate over all balls with the deterministic max-displacement reduction, as step() runs
/// it. The contact results stay those of the prototype's last force pass; the particles are a private
/// copy, so their state drifts under constant loads across iterations (which does not change the work).
void BM_GatherIntegrate(benchmark::State& state) {
  const DenseBox* box = dense_box(state.range(0), state);
  if (!box) return;
  ThreadLimit limit(static_cast<std::size_t>(state.range(1)));
  const Simulation& sim = *box->sim;
  ParticleStore particles = sim.particles();
  const ParticleView pv = particles.view();
  const IntegrationParams ip{sim.timestep(), sim.settings().local_damping, sim.settings().gravity, 0.0,
                            sim.settings().damping_predictor};
  for (auto _ : state) {
    benchmark::DoNotOptimize(integrate_balls(pv, sim.ball_contacts(), sim.wall_contacts(), sim.mesh_contacts(), ip));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pv.count));
  report_case(state, *box);
}

/// The full cycle on a copy of the prototype.
void BM_Step(benchmark::State& state) {
  const DenseBox* box = dense_box(state.range(0), state);
  if (!box) return;
  Simulation sim = *box->sim;  // copied before the limit: the copy itself is not measured anyway
  ThreadLimit limit(static_cast<std::size_t>(state.range(1)));
  const std::uint64_t rebuilds0 = sim.rebuild_count();
  for (auto _ : state) sim.step();
  const auto n = static_cast<std::int64_t>(sim.particles().size());
  state.SetItemsProcessed(state.iterations() * n);
  report_case(state, *box);
  const double steps = static_cast<double>(state.iterations());
  state.counters["rebuilds"] = static_cast<double>(sim.rebuild_count() - rebuilds0);
  state.counters["steps_per_rebuild"] =
      sim.rebuild_count() > rebuilds0 ? steps / static_cast<double>(sim.rebuild_count() - rebuilds0) : steps;
  sim.run(1);  // one more step (not timed) with the contact records that compute_diagnostics reads
  state.counters["Z_end"] = compute_diagnostics(sim).coordination;
}

BENCHMARK(BM_GatherIntegrate)->Apply(case_args)->Unit(benchmark::kMillisecond)->UseRealTime();

// Fixed step counts: enough to span several neighbour rebuilds (about one per 100 steps in this case),
// and identical work on every run. About 2.5 s (10k) and 5 s (100k) per case at one thread.
BENCHMARK(BM_Step)
    ->ArgNames({"N", "threads"})
    ->Args({kSmall, 1})
    ->Args({kSmall, 2})
    ->Iterations(1000)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Step)
    ->ArgNames({"N", "threads"})
    ->Args({kLarge, 1})
    ->Args({kLarge, 2})
    ->Iterations(200)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
