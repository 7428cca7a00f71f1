#pragma once
/// @file bench_common.hpp
/// @brief Shared set-up of the Google Benchmark programs: the dense-box throughput case
/// (bench/README.md) built exactly as protocols/box_job.cpp builds it, warmed up once per
/// process and per particle count, and handed to the benchmarks as a read-only prototype.
///
/// Packings: `dense_<N>.txt` is looked up in $GRAINLAB_BENCH_DATA (if set), then
/// <source>/assets/bench, then the benchmark data directory that the project's machines keep beside the
/// source tree (find_packing; bench/README.md). A missing file makes the benchmark
/// SkipWithError, never fail the process.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "runtime/phases.hpp"
#include "runtime/config.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/packing_io.hpp"
#include "runtime/parallel.hpp"
#include "runtime/simulation.hpp"

#ifndef GRAINLAB_SOURCE_DIR
#error "GRAINLAB_SOURCE_DIR must be defined (bench/CMakeLists.txt passes the source directory)"
#endif

namespace grainlab::bench {

namespace fs = std::filesystem;

/// Particle counts of the case and the warm-up steps the README prescribes for each.
constexpr std::int64_t kSmall = 10000;
constexpr std::int64_t kLarge = 100000;
inline std::uint64_t warmup_steps_for(std::int64_t n) { return n <= kSmall ? 500 : 100; }

/// Path of dense_<n>.txt, or "" if no candidate location holds it.
inline std::string find_packing(std::int64_t n) {
  const std::string name = "dense_" + std::to_string(n) + ".txt";
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("GRAINLAB_BENCH_DATA"); env && *env) candidates.push_back(fs::path(env) / name);
  const fs::path src(GRAINLAB_SOURCE_DIR);
  candidates.push_back(src / "assets" / "bench" / name);
  candidates.push_back(src / ".." / "shared" / "bench" / name);
  for (const fs::path& p : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return fs::weakly_canonical(p, ec).string();
  }
  return {};
}

/// A warmed-up dense box: the Simulation plus what the benchmarks report next to their timings.
struct DenseBox {
  std::unique_ptr<Simulation> sim;
  std::string packing_file;
  std::uint64_t warmup_steps = 0;
  double coordination = 0.0;           ///< Z = 2C/N after the warm-up
  double contacts_per_particle = 0.0;  ///< C/N (active ball–ball contacts)
  std::uint64_t wall_contacts = 0;     ///< active ball–wall contacts
};

/// Build the case from the job definition (assets/bench/dense_box.toml, read with the same readers as
/// box_job.cpp so the two can never drift apart), with the packing at `packing_file`.
inline std::unique_ptr<Simulation> make_dense_box(const std::string& packing_file) {
  const std::string config = (fs::path(GRAINLAB_SOURCE_DIR) / "assets" / "bench" / "dense_box.toml").string();
  ConfigReader cfg = ConfigReader::from_file(config);
  const double density = cfg.number("packing.density", 2650.0, Range::positive(), "kg/m^3");
  const double wall_speed = cfg.number("box.wall_speed", 0.0, Range{}, "m/s (inward positive)");
  MaterialTable mat;
  mat.ball_ball = {read_material_pair(cfg, "contact.ball_ball", "rrlinear")};
  mat.ball_wall = {read_material_pair(cfg, "contact.ball_wall", "linear")};
  const Packing packing = read_packing_text(packing_file);
  double mean_radius = 0.0;
  for (double r : packing.radii) mean_radius += r;
  mean_radius /= static_cast<double>(packing.radii.size());
  const SimulationSettings settings = read_simulation_settings(cfg, mean_radius);

  ParticleStore store;
  for (std::size_t k = 0; k < packing.radii.size(); ++k) store.add(packing.centres[k], packing.radii[k], density);
  auto sim = std::make_unique<Simulation>(std::move(store), mat, settings);
  const double L = packing.box_edge;
  const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const Vec3& a : axes) {
    sim->add_plane(Vec3{}, a, wall_speed * a);   // lower face, normal into the box
    sim->add_plane(L * a, -a, -wall_speed * a);  // upper face
  }
  return sim;
}

/// The warmed-up prototype for `n` particles, built on first use (all threads) and cached for the
/// process. Returns nullptr after state.SkipWithError if the packing cannot be found or loaded.
inline const DenseBox* dense_box(std::int64_t n, benchmark::State& state) {
  static std::map<std::int64_t, std::unique_ptr<DenseBox>> cache;
  static std::map<std::int64_t, std::string> errors;
  if (auto it = cache.find(n); it != cache.end()) return it->second.get();
  if (auto it = errors.find(n); it != errors.end()) {
    state.SkipWithError(it->second.c_str());
    return nullptr;
  }
  std::string error;
  const std::string file = find_packing(n);
  if (file.empty()) {
    error = "packing dense_" + std::to_string(n) +
            ".txt not found (set GRAINLAB_BENCH_DATA to its directory, or put it in assets/bench)";
  } else {
    try {
      auto box = std::make_unique<DenseBox>();
      box->packing_file = file;
      box->sim = make_dense_box(file);
      if (static_cast<std::int64_t>(box->sim->particles().size()) != n)
        throw std::runtime_error(file + " holds " + std::to_string(box->sim->particles().size()) + " spheres, expected " +
                                 std::to_string(n));
      box->warmup_steps = warmup_steps_for(n);
      std::fprintf(stderr, "[bench] %s: %lld spheres, warming up %llu steps ...\n", file.c_str(),
                   static_cast<long long>(n), static_cast<unsigned long long>(box->warmup_steps));
      box->sim->run(box->warmup_steps);
      const Diagnostics d = compute_diagnostics(*box->sim);
      box->coordination = d.coordination;
      box->contacts_per_particle = d.contacts_per_particle;
      box->wall_contacts = d.wall_contacts;
      std::fprintf(stderr, "[bench]   done: Z = %.3f, %llu ball-ball candidates, %llu rebuilds\n", d.coordination,
                   static_cast<unsigned long long>(box->sim->ball_contacts().size()),
                   static_cast<unsigned long long>(box->sim->rebuild_count()));
      return (cache[n] = std::move(box)).get();
    } catch (const std::exception& e) {
      error = std::string("setting up the dense box failed: ") + e.what();
    }
  }
  errors[n] = error;
  state.SkipWithError(errors[n].c_str());
  return nullptr;
}

/// Counters every benchmark reports: the case size, the worker threads actually allowed, contact density.
inline void report_case(benchmark::State& state, const DenseBox& box) {
  const auto& bc = box.sim->ball_contacts();
  const double n = static_cast<double>(box.sim->particles().size());
  state.counters["threads_used"] = static_cast<double>(available_threads());
  state.counters["Z"] = box.coordination;
  state.counters["contacts_per_particle"] = box.contacts_per_particle;
  state.counters["candidates_per_particle"] = static_cast<double>(bc.size()) / n;
}

// ---- The passes exactly as Simulation runs them: the runtime's phase functions (runtime/phases.hpp).

/// `with_records`: also the per-contact records (Simulation writes them only on steps that asked for them).
inline void ball_ball_pass_all(const ParticleView& pv, const MaterialTableView& mat, BallBallContacts& bc, double dt,
                               bool with_records) {
  compute_ball_ball_forces(pv, mat, false, with_records, bc, dt);
}

inline void ball_plane_pass_all(const ParticleView& pv, const MaterialTableView& mat,
                                const std::vector<PlaneWall>& planes, BallWallContacts& wc, double dt) {
  compute_ball_plane_forces(pv, planes, mat, false, wc, dt);
}


/// Active (closed) ball–ball contacts after the last force pass.
inline std::uint64_t active_ball_contacts(const BallBallContacts& bc) {
  std::uint64_t n = 0;
  for (double o : bc.overlap) n += o >= 0.0;
  return n;
}

/// Arguments of every benchmark: N in {10k, 100k} and threads in {1, 2} (use with ->Apply(case_args)).
/// No per-benchmark MinTime: --benchmark_min_time (default 0.5 s) applies, so a quick check can lower it.
inline void case_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"N", "threads"});
  for (std::int64_t n : {kSmall, kLarge})
    for (std::int64_t t : {1, 2}) b->Args({n, t});
}

}  // namespace grainlab::bench
