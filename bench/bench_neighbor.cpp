/// @file bench_neighbor.cpp
/// @brief Neighbour build of the warmed-up dense box: cell binning (parallel key sort), the one-search
/// ball–ball half list, and its partner-side transpose. Items = particles.
///
/// The particles are read from the prototype as they stand after the warm-up (already in cell order,
/// as the engine keeps them), so the build sees the memory layout of a real rebuild.
#include <benchmark/benchmark.h>

#include "bench/bench_common.hpp"
#include "runtime/neighbor_search.hpp"

namespace {

using namespace grainlab;
using namespace grainlab::bench;

/// bin_particles + build_pair_rows + build_partner_rows: everything a rebuild does to find candidates.
void BM_NeighborBuild(benchmark::State& state) {
  const DenseBox* box = dense_box(state.range(0), state);
  if (!box) return;
  ThreadLimit limit(static_cast<std::size_t>(state.range(1)));
  const ParticleView pv = box->sim->particles().view();  // read only: the build never writes particles
  const double skin = box->sim->settings().skin;
  CellGrid grid;
  BallBallContacts pairs;
  for (auto _ : state) {
    bin_particles(pv, skin, grid);
    build_pair_rows(pv, grid, skin, pairs);
    build_partner_rows(pv.count, pairs);
    benchmark::DoNotOptimize(pairs.partner_contact.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pv.count));
  report_case(state, *box);
  state.counters["cells"] = static_cast<double>(grid.nx * grid.ny * grid.nz);
  state.counters["pairs_built"] = static_cast<double>(pairs.size());
}

/// Cell binning alone: bounds reduction, key computation, parallel sort, cell starts.
void BM_BinParticles(benchmark::State& state) {
  const DenseBox* box = dense_box(state.range(0), state);
  if (!box) return;
  ThreadLimit limit(static_cast<std::size_t>(state.range(1)));
  const ParticleView pv = box->sim->particles().view();
  const double skin = box->sim->settings().skin;
  CellGrid grid;
  for (auto _ : state) {
    bin_particles(pv, skin, grid);
    benchmark::DoNotOptimize(grid.cell_particles.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pv.count));
  report_case(state, *box);
}

/// Half-list build alone (one search per row into per-block buffers with per-row id sort, scan, copy) from a
/// binned grid.
void BM_BuildPairRows(benchmark::State& state) {
  const DenseBox* box = dense_box(state.range(0), state);
  if (!box) return;
  ThreadLimit limit(static_cast<std::size_t>(state.range(1)));
  const ParticleView pv = box->sim->particles().view();
  const double skin = box->sim->settings().skin;
  CellGrid grid;
  bin_particles(pv, skin, grid);
  BallBallContacts pairs;
  for (auto _ : state) {
    build_pair_rows(pv, grid, skin, pairs);
    benchmark::DoNotOptimize(pairs.owner.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pv.count));
  report_case(state, *box);
}

/// Partner-side transpose alone (serial counting sort over the candidate list).
void BM_BuildPartnerRows(benchmark::State& state) {
  const DenseBox* box = dense_box(state.range(0), state);
  if (!box) return;
  ThreadLimit limit(static_cast<std::size_t>(state.range(1)));
  const std::uint32_t n = box->sim->particles().size();
  BallBallContacts pairs;
  pairs.row_begin = box->sim->ball_contacts().row_begin;
  pairs.partner = box->sim->ball_contacts().partner;
  pairs.owner = box->sim->ball_contacts().owner;
  for (auto _ : state) {
    build_partner_rows(n, pairs);
    benchmark::DoNotOptimize(pairs.partner_contact.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  report_case(state, *box);
}

BENCHMARK(BM_NeighborBuild)->Apply(case_args)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BinParticles)->Apply(case_args)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BuildPairRows)->Apply(case_args)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_BuildPartnerRows)->Apply(case_args)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
