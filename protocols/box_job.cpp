#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "protocols/job.hpp"
#include "grainlab/build_info.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/packing_io.hpp"
#include "runtime/run_directory.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

bool already_finished(const std::string& dir) {
  std::ifstream in(dir + "/manifest.json");
  std::stringstream s;
  s << in.rdbuf();
  return s.str().find("\"status\": \"finished\"") != std::string::npos;
}

/// Mean compressive stress on the two walls of one axis (walls 2a and 2a+1), Pa: compression positive.
double axis_stress(const Simulation& sim, int axis, double area) {
  double s = 0.0;
  for (int k = 0; k < 2; ++k) {
    const std::uint32_t w = static_cast<std::uint32_t>(2 * axis + k);
    s += -dot(sim.wall_load(w).force, sim.plane(w).normal);
  }
  return 0.5 * s / area;
}

}  // namespace

int run_box_job(ConfigReader& cfg, const JobOptions& opt) {
  // ---- read and validate everything before any work starts
  const auto steps = static_cast<std::uint64_t>(cfg.integer("job.steps", 4500, 1, 1000000000000));
  const auto warmup = static_cast<std::uint64_t>(cfg.integer("job.warmup_steps", 500, 0, 1000000000000));
  if (warmup >= steps) throw InputError(cfg.source() + ": key 'job.warmup_steps': must be smaller than job.steps = " + std::to_string(steps));
  std::string packing_file = cfg.string("packing.file", "");
  if (packing_file.empty()) throw InputError(cfg.source() + ": key 'packing.file' is required (text packing '# N L' then 'x y z r' lines, m)");
  if (fs::path(packing_file).is_relative() && !cfg.base_directory().empty())
    packing_file = (fs::path(cfg.base_directory()) / packing_file).string();
  const double density = cfg.number("packing.density", 2650.0, Range::positive(), "kg/m^3");
  const double wall_speed = cfg.number("box.wall_speed", 0.0, Range{}, "m/s (inward positive)");
  MaterialTable mat;
  mat.ball_ball = {read_material_pair(cfg, "contact.ball_ball", "rrlinear")};
  mat.ball_wall = {read_material_pair(cfg, "contact.ball_wall", "linear")};
  const auto series_interval = static_cast<std::uint64_t>(cfg.integer("output.series_interval", 100, 1, 1000000000));
  const double progress_interval = cfg.number("output.progress_interval", 2.0, Range::positive(), "s");
  Packing packing = read_packing_text(packing_file);
  double mean_radius = 0.0;
  for (double r : packing.radii) mean_radius += r;
  mean_radius /= static_cast<double>(packing.radii.size());
  SimulationSettings settings = read_simulation_settings(cfg, mean_radius);
  cfg.reject_unknown_keys();

  if (already_finished(opt.out_dir)) {
    std::fprintf(stderr, "grainlab: %s holds a finished run; not recomputed (remove it or choose --out to run again)\n",
                 opt.out_dir.c_str());
    return 0;
  }
  fs::create_directories(opt.out_dir);
  {
    std::ostringstream s;
    s << "# resolved configuration of this run (defaults included), SI units\n" << cfg.resolved() << "\n";
    write_file_atomically(opt.out_dir + "/config.resolved.toml", s.str());
  }
  JsonObject manifest;
  manifest.set("status", "running")
      .set("job", "box")
      .set("version", build_info::version)
      .set("build_type", build_info::build_type)
      .set("compiler", build_info::compiler)
      .set("config", cfg.source())
      .set("packing_file", packing_file)
      .set("started_utc", utc_timestamp())
      .set("threads", static_cast<std::int64_t>(opt.threads))
      .set("units", "SI")
      .set("sign_convention", "compression positive for stresses and strains")
      .set("particles", static_cast<std::int64_t>(packing.radii.size()));
  write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());

  const auto t_start = Clock::now();
  try {
    ParticleStore store;
    for (std::size_t k = 0; k < packing.radii.size(); ++k) store.add(packing.centres[k], packing.radii[k], density);
    const auto n_particles = static_cast<double>(packing.radii.size());
    const double L = packing.box_edge;
    packing = Packing{};  // the store holds the spheres now
    Simulation sim(std::move(store), mat, settings);
    const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (const Vec3& a : axes) {
      sim.add_plane(Vec3{}, a, wall_speed * a);          // lower face, normal into the box
      sim.add_plane(L * a, -a, -wall_speed * a);         // upper face
    }
    SeriesWriter series(opt.out_dir + "/series.tsv",
                        {{"step", "-"}, {"time", "s"}, {"timestep", "s"}, {"kinetic_energy", "J"}, {"Z", "-"},
                         {"Z_walls", "-"}, {"Z_mechanical", "-"}, {"contacts_per_particle", "-"},
                         {"ratio_average", "-"}, {"ratio_pfc4", "-"}, {"max_overlap_ratio", "-"},
                         {"mean_overlap_ratio", "-"}, {"sigma_xx", "Pa"}, {"sigma_yy", "Pa"}, {"sigma_zz", "Pa"},
                         {"void_ratio", "-"}});
    auto record = [&]() {
      const Diagnostics d = compute_diagnostics(sim);
      const double lx = sim.plane(1).point.x - sim.plane(0).point.x;
      const double ly = sim.plane(3).point.y - sim.plane(2).point.y;
      const double lz = sim.plane(5).point.z - sim.plane(4).point.z;
      series.write_row({static_cast<double>(sim.step_count()), sim.time(), sim.timestep(), d.kinetic_energy,
                        d.coordination, d.coordination_with_walls, d.mechanical_coordination,
                        d.contacts_per_particle, d.ratio_average, d.ratio_pfc4, d.max_overlap_ratio,
                        d.mean_overlap_ratio, axis_stress(sim, 0, ly * lz), axis_stress(sim, 1, lx * lz),
                        axis_stress(sim, 2, lx * ly), void_ratio(lx * ly * lz, d.solid_volume)});
      return d;
    };

    auto last_progress = Clock::now();
    Clock::time_point t_timed = t_start;
    double timed_seconds = 0.0;
    for (std::uint64_t s = 0; s < steps; ++s) {
      if (s == warmup) t_timed = Clock::now();
      sim.step();
      if (sim.step_count() % series_interval == 0) record();
      if (opt.progress && seconds_since(last_progress) >= progress_interval) {
        last_progress = Clock::now();
        const double elapsed = seconds_since(t_start);
        const double rate = static_cast<double>(s + 1) / elapsed;
        std::fprintf(stderr, "[box] step %llu/%llu (%.1f %%)  %.0f steps/s  %.2e particle-steps/s  time left %.0f s\n",
                     static_cast<unsigned long long>(s + 1), static_cast<unsigned long long>(steps),
                     100.0 * static_cast<double>(s + 1) / static_cast<double>(steps), rate,
                     rate * n_particles, static_cast<double>(steps - s - 1) / rate);
      }
    }
    timed_seconds = seconds_since(t_timed);
    const Diagnostics d = compute_diagnostics(sim);
    const double timed_steps = static_cast<double>(steps - warmup);
    manifest.set("status", "finished")
        .set("exit_reason", "completed the requested steps")
        .set("steps", static_cast<std::int64_t>(sim.step_count()))
        .set("warmup_steps", static_cast<std::int64_t>(warmup))
        .set("simulated_time", sim.time())
        .set("timestep", sim.timestep())
        .set("neighbor_rebuilds", static_cast<std::int64_t>(sim.rebuild_count()))
        .set("neighbor_pairs_per_particle", static_cast<double>(sim.ball_contacts().size()) / n_particles)
        .set("wall_seconds", seconds_since(t_start))
        .set("timed_seconds", timed_seconds)
        .set("particle_steps_per_second", n_particles * timed_steps / timed_seconds)
        .set("peak_resident_bytes", static_cast<std::int64_t>(peak_resident_bytes()))
        .set("final_Z", d.coordination)
        .set("final_contacts_per_particle", d.contacts_per_particle)
        .set("final_kinetic_energy", d.kinetic_energy)
        .set("finished_utc", utc_timestamp());
    write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
    std::fprintf(stderr, "[box] finished: %llu steps, %.3g particle-steps/s, Z = %.3f, run directory %s\n",
                 static_cast<unsigned long long>(sim.step_count()),
                 n_particles * timed_steps / timed_seconds, d.coordination,
                 opt.out_dir.c_str());
  } catch (const std::exception& e) {
    manifest.set("status", "failed").set("exit_reason", e.what()).set("wall_seconds", seconds_since(t_start));
    write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
    throw;
  }
  return 0;
}

}  // namespace grainlab
