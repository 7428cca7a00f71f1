#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "protocols/job.hpp"
#include "protocols/job_common.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"
#include "runtime/health.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/packing_io.hpp"
#include "runtime/run_directory.hpp"
#include "runtime/servo.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

namespace {

namespace fs = std::filesystem;
using Clock = JobClock;

/// What fixes the trajectory of a box run (packing, density, wall speed, materials, engine settings): a
/// checkpoint resumes only a run with the same. job.steps, output.* and health.* may differ.
std::string box_inputs_fingerprint(const Packing& packing, double density, double wall_speed, const MaterialTable& mat,
                                   const SimulationSettings& st) {
  BlobWriter w;
  w.put(std::uint32_t{1});
  w.put(static_cast<std::uint64_t>(packing.radii.size())).put(packing.box_edge);
  w.put(fnv1a64(packing.centres.data(), packing.centres.size() * sizeof(Vec3)));
  w.put(fnv1a64(packing.radii.data(), packing.radii.size() * sizeof(double)));
  w.put(density).put(wall_speed);
  for (const auto* table : {&mat.ball_ball, &mat.ball_wall})
    for (const MaterialPair& m : *table)
      w.put(m.kn).put(m.ks).put(m.emod).put(m.kratio).put(m.friction).put(m.rolling_friction)
          .put(m.normal_damping_ratio).put(m.shear_damping_ratio).put(m.dashpot_mode);
  w.put(st.timestep).put(static_cast<int>(st.auto_timestep)).put(st.safety_factor).put(st.timestep_interval)
      .put(static_cast<int>(st.density_scaling)).put(st.local_damping).put(st.gravity.x).put(st.gravity.y)
      .put(st.gravity.z).put(st.skin).put(st.reorder_interval).put(st.max_step_displacement)
      .put(static_cast<int>(st.damping_predictor));
  return w.bytes();
}

std::string blob(const CheckpointBlobs& blobs, const std::string& name, const std::string& file) {
  const auto it = blobs.find(name);
  if (it == blobs.end()) throw InputError(file + ": checkpoint lacks the box job's '" + name + "' record");
  return it->second;
}

}  // namespace

int run_box_job(ConfigReader& cfg, const JobOptions& opt) {
  // ---- read and validate everything before any work starts
  const auto steps = static_cast<std::uint64_t>(cfg.integer("job.steps", 4500, 1, 1000000000000));
  const auto warmup = static_cast<std::uint64_t>(cfg.integer("job.warmup_steps", 500, 0, 1000000000000));
  if (warmup >= steps) throw InputError(cfg.source() + ": key 'job.warmup_steps': must be smaller than job.steps = " + std::to_string(steps));
  std::string packing_file = cfg.string("packing.file", "");
  if (packing_file.empty()) throw InputError(cfg.source() + ": key 'packing.file' is required (text packing '# N L' then 'x y z r' lines, m)");
  packing_file = config_relative_path(cfg, packing_file);
  const double density = cfg.number("packing.density", 2650.0, Range::positive(), "kg/m^3");
  const double wall_speed = cfg.number("box.wall_speed", 0.0, Range{}, "m/s (inward positive)");
  MaterialTable mat;
  mat.ball_ball = {read_material_pair(cfg, "contact.ball_ball", "rrlinear")};
  mat.ball_wall = {read_material_pair(cfg, "contact.ball_wall", "linear")};
  const auto series_interval = static_cast<std::uint64_t>(cfg.integer("output.series_interval", 100, 1, 1000000000));
  const double progress_interval = cfg.number("output.progress_interval", 2.0, Range::positive(), "s");
  const auto checkpoint_interval =
      static_cast<std::uint64_t>(cfg.integer("output.checkpoint_interval", 0, 0, 1000000000000));
  const double checkpoint_seconds = cfg.number("output.checkpoint_seconds", 0.0, Range::non_negative(), "s");
  const auto stop_after = static_cast<std::uint64_t>(cfg.integer("output.stop_after_steps", 0, 0, 1000000000000));
  const HealthSettings health_settings = read_health_settings(cfg);
  Packing packing = read_packing_text(packing_file);
  double mean_radius = 0.0;
  for (double r : packing.radii) mean_radius += r;
  mean_radius /= static_cast<double>(packing.radii.size());
  SimulationSettings settings = read_simulation_settings(cfg, mean_radius);
  cfg.reject_unknown_keys();
  if (opt.check_only) return 0;
  require_job_memory("box", packing.radii.size(), opt);

  if (report_if_finished(opt.out_dir, cfg)) return 0;
  // An unfinished run directory with a checkpoint resumes from it (validated before anything is written).
  const std::string checkpoint_path = opt.out_dir + "/checkpoint.bin";
  const std::string series_path = opt.out_dir + "/series.tsv";
  std::unique_ptr<Checkpoint> resumed;
  std::uint64_t series_cursor = 0;  // bytes of series.tsv that belong to the checkpointed state
  double resumed_ke = -1.0;         // the health monitor's energy reference at the checkpoint
  if (fs::is_regular_file(checkpoint_path)) {
    resumed = std::make_unique<Checkpoint>(read_checkpoint(checkpoint_path));
    if (blob(resumed->blobs, "box.inputs", checkpoint_path) !=
        box_inputs_fingerprint(packing, density, wall_speed, mat, settings))
      throw InputError(checkpoint_path + ": written for a different packing or physics configuration than " +
                       cfg.source() + "; remove the checkpoint or choose another --out to start afresh");
    resumed_ke = BlobReader(blob(resumed->blobs, "health.previous_kinetic_energy", checkpoint_path), checkpoint_path)
                     .get<double>();
    const std::string cursor = blob(resumed->blobs, "box.series_bytes", checkpoint_path);
    series_cursor = BlobReader(cursor, checkpoint_path + " box.series_bytes").get<std::uint64_t>();
    std::error_code ec;
    const auto series_size = fs::file_size(series_path, ec);
    if (ec || series_size < series_cursor)
      throw InputError(series_path + ": shorter than the " + std::to_string(series_cursor) +
                       " bytes recorded in " + checkpoint_path + " (series file lost or edited); cannot resume");
    if (resumed->simulation.step_count() > steps)
      throw InputError(checkpoint_path + ": checkpoint at step " + std::to_string(resumed->simulation.step_count()) +
                       " is beyond job.steps = " + std::to_string(steps));
    std::fprintf(stderr, "grainlab: resuming %s from its checkpoint at step %llu (%s)\n", opt.out_dir.c_str(),
                 static_cast<unsigned long long>(resumed->simulation.step_count()), checkpoint_path.c_str());
  }
  write_resolved_config(cfg, opt.out_dir);
  JsonObject manifest = start_manifest("box", cfg, opt);
  manifest.set("packing_file", packing_file).set("particles", static_cast<std::int64_t>(packing.radii.size()));
  if (resumed) manifest.set("resumed_from_step", static_cast<std::int64_t>(resumed->simulation.step_count()));
  write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());

  const auto t_start = Clock::now();
  ProgressReporter reporter("box", opt.progress, progress_interval);
  reporter.set_status_file(opt.out_dir + "/status.json");
  JobStatus status;
  status.stage = "box";
  if (resumed) status.step = resumed->simulation.step_count();
  status.progress = static_cast<double>(status.step) / static_cast<double>(steps);
  reporter.report(status);
  std::uint64_t last_checkpoint_step = 0;
  bool have_checkpoint = static_cast<bool>(resumed);
  const bool resuming = static_cast<bool>(resumed);
  if (resuming) last_checkpoint_step = resumed->simulation.step_count();
  try {
    const std::string inputs = box_inputs_fingerprint(packing, density, wall_speed, mat, settings);
    const auto n_particles = static_cast<double>(packing.radii.size());
    HealthMonitor health(health_settings, "box");
    std::unique_ptr<Simulation> sim_owner;
    if (resumed) {
      sim_owner = std::make_unique<Simulation>(std::move(resumed->simulation));
      health.set_previous_kinetic_energy(resumed_ke);
      resumed.reset();
      packing = Packing{};
    } else {
      ParticleStore store;
      for (std::size_t k = 0; k < packing.radii.size(); ++k) store.add(packing.centres[k], packing.radii[k], density);
      const double L = packing.box_edge;
      packing = Packing{};  // the store holds the spheres now
      sim_owner = std::make_unique<Simulation>(std::move(store), mat, settings);
      const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
      for (const Vec3& a : axes) {
        sim_owner->add_plane(Vec3{}, a, wall_speed * a);   // lower face, normal into the box
        sim_owner->add_plane(L * a, -a, -wall_speed * a);  // upper face
      }
    }
    Simulation& sim = *sim_owner;
    // A fresh run writes the header; a resumed one drops rows written after its checkpoint and appends.
    const std::vector<SeriesColumn> columns{
        {"step", "-"},          {"time", "s"},          {"timestep", "s"},       {"kinetic_energy", "J"},
        {"Z", "-"},             {"Z_walls", "-"},       {"Z_mechanical", "-"},   {"contacts_per_particle", "-"},
        {"ratio_average", "-"}, {"ratio_pfc4", "-"},    {"max_overlap_ratio", "-"}, {"mean_overlap_ratio", "-"},
        {"sigma_xx", "Pa"},     {"sigma_yy", "Pa"},     {"sigma_zz", "Pa"},      {"void_ratio", "-"}};
    if (resuming) fs::resize_file(series_path, series_cursor);
    SeriesWriter series = resuming ? SeriesWriter::append(series_path, columns.size()) : SeriesWriter(series_path, columns);

    auto save_checkpoint = [&]() {
      health.check(sim, false);  // never store a state that fails the checks
      CheckpointBlobs blobs;
      blobs["box.inputs"] = inputs;
      blobs["box.stage"] = "box";
      blobs["box.series_bytes"] = BlobWriter().put(static_cast<std::uint64_t>(fs::file_size(series_path))).bytes();
      blobs["health.previous_kinetic_energy"] = BlobWriter().put(health.previous_kinetic_energy()).bytes();
      write_checkpoint(checkpoint_path, sim, blobs);
      have_checkpoint = true;
      last_checkpoint_step = sim.step_count();
    };
    auto record = [&]() {
      const Diagnostics d = compute_diagnostics(sim);
      const BoxWalls box;
      const double lx = box_dimension(sim, box, 0), ly = box_dimension(sim, box, 1), lz = box_dimension(sim, box, 2);
      series.write_row({static_cast<double>(sim.step_count()), sim.time(), sim.timestep(), d.kinetic_energy,
                        d.coordination, d.coordination_with_walls, d.mechanical_coordination,
                        d.contacts_per_particle, d.ratio_average, d.ratio_pfc4, d.max_overlap_ratio,
                        d.mean_overlap_ratio, box_stress(sim, box, 0), box_stress(sim, box, 1),
                        box_stress(sim, box, 2), void_ratio(lx * ly * lz, d.solid_volume)});
      return d;
    };

    auto last_checkpoint_time = Clock::now();
    const std::uint64_t first_step = sim.step_count();
    const std::uint64_t timed_from = std::max(warmup, first_step);  // a resumed run times what it runs
    Clock::time_point t_timed = t_start;
    double timed_seconds = 0.0;
    for (std::uint64_t s = first_step; s < steps; ++s) {
      if (s == timed_from) t_timed = Clock::now();
      if ((s + 1) % series_interval == 0 || s + 1 == steps) sim.request_contact_records();  // read after the step
      sim.step();
      if (sim.step_count() % series_interval == 0) record();
      health.after_step(sim);
      if (sim.step_count() < steps) {
        const bool stop = stop_requested() || (stop_after > 0 && sim.step_count() == stop_after);
        const bool periodic = (checkpoint_interval > 0 && sim.step_count() % checkpoint_interval == 0) ||
                              (checkpoint_seconds > 0.0 && seconds_since(last_checkpoint_time) >= checkpoint_seconds);
        if (stop || periodic) {
          save_checkpoint();
          last_checkpoint_time = Clock::now();
        }
        if (stop) {
          manifest.set("status", "interrupted")
              .set("exit_reason", stop_requested() ? "stop signal (SIGTERM/SIGINT); checkpoint written"
                                                   : "output.stop_after_steps reached; checkpoint written")
              .set("steps", static_cast<std::int64_t>(sim.step_count()))
              .set("checkpoint_step", static_cast<std::int64_t>(sim.step_count()))
              .set("state_hash", hex64(sim.state_hash()))
              .set("wall_seconds", seconds_since(t_start))
              .set("interrupted_utc", utc_timestamp());
          write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
          status.state = "checkpointed";
          status.step = sim.step_count();
          status.progress = static_cast<double>(sim.step_count()) / static_cast<double>(steps);
          reporter.report(status);
          std::fprintf(stderr, "[box] interrupted at step %llu: checkpoint %s written; rerun the same command to resume "
                               "(exit code %d)\n",
                       static_cast<unsigned long long>(sim.step_count()), checkpoint_path.c_str(), kExitInterrupted);
          return kExitInterrupted;
        }
      }
      if (reporter.due()) {
        const double elapsed = seconds_since(t_start);
        const double rate = static_cast<double>(s + 1 - first_step) / elapsed;
        status.step = sim.step_count();
        status.progress = static_cast<double>(s + 1) / static_cast<double>(steps);
        reporter.report(status);
        char buf[200];
        std::snprintf(buf, sizeof buf, "step %llu/%llu (%.1f %%)  %.0f steps/s  %.2e particle-steps/s  time left %.0f s",
                      static_cast<unsigned long long>(s + 1), static_cast<unsigned long long>(steps),
                      100.0 * status.progress, rate, rate * n_particles, static_cast<double>(steps - s - 1) / rate);
        reporter.print(buf);
      }
    }
    timed_seconds = seconds_since(t_timed);
    const Diagnostics d = compute_diagnostics(sim);
    const double timed_steps = static_cast<double>(steps - std::min(steps, timed_from));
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
        .set("state_hash", hex64(sim.state_hash()))
        .set("finished_utc", utc_timestamp());
    write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
    status.state = "finished";
    status.step = sim.step_count();
    status.progress = 1.0;
    reporter.report(status);
    std::fprintf(stderr, "[box] finished: %llu steps, %.3g particle-steps/s, Z = %.3f, run directory %s\n",
                 static_cast<unsigned long long>(sim.step_count()),
                 n_particles * timed_steps / timed_seconds, d.coordination,
                 opt.out_dir.c_str());
  } catch (const std::exception& e) {
    if (have_checkpoint) {
      manifest.set("checkpoint_step", static_cast<std::int64_t>(last_checkpoint_step));
      std::fprintf(stderr, "[box] the last good checkpoint (step %llu) is kept in %s\n",
                   static_cast<unsigned long long>(last_checkpoint_step), checkpoint_path.c_str());
    }
    record_failure(opt.out_dir, manifest, reporter, status, e, seconds_since(t_start));
    throw;
  }
  return 0;
}

}  // namespace grainlab
