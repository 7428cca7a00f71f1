// The oedometer job (job.kind = "oedometer", docs/physics.md §6.2): cylinder genesis at the target height, then
// the loading stages; run directory with manifest.json, config.resolved.toml, series.tsv and stages.tsv.
// Resumable: a checkpoint is written as soon as the specimen is seated (so a rerun never rebuilds it), then
// periodically during loading and on SIGTERM/SIGINT (exit code 75); a stop during genesis ends without one.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <utility>

#include "protocols/genesis.hpp"
#include "protocols/job.hpp"
#include "protocols/job_common.hpp"
#include "protocols/oedometer.hpp"
#include "protocols/specimen.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

namespace fs = std::filesystem;

namespace {

/// Default stages (Q25): 12.5 → 800 kPa doubling, then unloading back to 12.5 kPa.
std::vector<double> default_stages() {
  std::vector<double> s;
  for (double p = 12.5e3; p <= 800e3 * 1.0001; p *= 2.0) s.push_back(p);
  for (int k = static_cast<int>(s.size()) - 2; k >= 0; --k) s.push_back(s[static_cast<std::size_t>(k)]);
  return s;
}

/// What the job keeps of its genesis: the cell and V_s the loading needs, and the record the manifest shows
/// (a resumed run has the checkpoint, not the GenesisResult).
struct SeatedSpecimen {
  CylinderCell cell;
  double solid_volume = 0.0;  ///< m³
  double height = 0.0;        ///< seated height, m
  double void_ratio = 0.0;
  double seconds = 0.0;       ///< wall time of the genesis, s
  bool ok = false;
  std::string builds;         ///< grain count and seated height of each build
  std::vector<std::pair<std::string, std::uint64_t>> stage_steps;
};


std::string encode_specimen(const SeatedSpecimen& s) {
  BlobWriter w;
  w.put(std::uint32_t{1});
  w.put(s.cell.bottom).put(s.cell.top).put(s.cell.side).put(s.cell.radius).put(s.cell.facets_around);
  w.put(s.solid_volume).put(s.height).put(s.void_ratio).put(s.seconds);
  w.put_bool(s.ok);
  w.put_string(s.builds).put(static_cast<std::uint64_t>(s.stage_steps.size()));
  for (const auto& [name, steps] : s.stage_steps) w.put_string(name).put(steps);
  return w.bytes();
}

SeatedSpecimen decode_specimen(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " oedometer.specimen");
  if (r.get<std::uint32_t>() != 1)
    throw InputError(file + ": unknown oedometer specimen record (written by another grainlab)");
  SeatedSpecimen s;
  s.cell.bottom = r.get<std::uint32_t>();
  s.cell.top = r.get<std::uint32_t>();
  s.cell.side = r.get<std::uint32_t>();
  s.cell.radius = r.get<double>();
  s.cell.facets_around = r.get<std::uint32_t>();
  s.solid_volume = r.get<double>();
  s.height = r.get<double>();
  s.void_ratio = r.get<double>();
  s.seconds = r.get<double>();
  s.ok = r.get_bool();
  s.builds = r.get_string();
  s.stage_steps.resize(r.get<std::uint64_t>());
  for (auto& [name, steps] : s.stage_steps) {
    name = r.get_string();
    steps = r.get<std::uint64_t>();
  }
  return s;
}

void put_state(BlobWriter& w, const OedometerState& s) {
  w.put(s.step).put(s.time).put(s.stage).put(s.sigma_top).put(s.sigma_bottom).put(s.sigma_a).put(s.height)
      .put(s.eps_a).put(s.void_ratio).put(s.sigma_r).put(s.k0).put(s.ratio_average);
}

OedometerState get_state(BlobReader& r) {
  OedometerState s;
  s.step = r.get<std::uint64_t>();
  s.time = r.get<double>();
  s.stage = r.get<int>();
  for (double* v : {&s.sigma_top, &s.sigma_bottom, &s.sigma_a, &s.height, &s.eps_a, &s.void_ratio, &s.sigma_r, &s.k0,
                    &s.ratio_average})
    *v = r.get<double>();
  return s;
}

std::string encode_progress(const OedometerProgressState& st) {
  BlobWriter w;
  w.put(std::uint32_t{1});
  w.put(st.initial_height).put(st.solid_volume).put(st.mean_diameter).put(st.grain_density);
  put_state(w, st.result.initial);
  w.put(static_cast<std::uint64_t>(st.result.stages.size()));
  for (const OedometerStage& s : st.result.stages) {
    w.put(s.target);
    w.put_bool(s.loading);
    put_state(w, s.end);
    w.put(s.modulus).put(s.steps);
    w.put_bool(s.converged);
    w.put_bool(s.stress_met);
    w.put_bool(s.ratio_met);
    w.put_string(s.message);
  }
  w.put_bool(st.result.ok);
  w.put_string(st.result.message);
  const ServoStageProgress& p = st.stage_last;
  w.put(st.stage_steps).put(p.steps).put(p.max_stress_error).put(p.ratio_average);
  w.put_bool(p.stresses_converged);
  w.put_bool(p.ratio_converged);
  w.put_string(encode_servo_state(st.servo));
  return w.bytes();
}

OedometerProgressState decode_progress(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " oedometer.state");
  if (r.get<std::uint32_t>() != 1)
    throw InputError(file + ": unknown oedometer state version (written by another grainlab)");
  OedometerProgressState st;
  st.initial_height = r.get<double>();
  st.solid_volume = r.get<double>();
  st.mean_diameter = r.get<double>();
  st.grain_density = r.get<double>();
  st.result.initial = get_state(r);
  st.result.stages.resize(r.get<std::uint64_t>());
  for (OedometerStage& s : st.result.stages) {
    s.target = r.get<double>();
    s.loading = r.get_bool();
    s.end = get_state(r);
    s.modulus = r.get<double>();
    s.steps = r.get<std::uint64_t>();
    s.converged = r.get_bool();
    s.stress_met = r.get_bool();
    s.ratio_met = r.get_bool();
    s.message = r.get_string();
  }
  st.result.ok = r.get_bool();
  st.result.message = r.get_string();
  ServoStageProgress& p = st.stage_last;
  st.stage_steps = r.get<std::uint64_t>();
  p.steps = r.get<std::uint64_t>();
  p.max_stress_error = r.get<double>();
  p.ratio_average = r.get<double>();
  p.stresses_converged = r.get_bool();
  p.ratio_converged = r.get_bool();
  st.servo = decode_servo_state(r.get_string(), file + " oedometer plate servo");
  return st;
}

}  // namespace

int run_oedometer_job(ConfigReader& cfg, const JobOptions& opt) {
  // ---- read and validate everything first
  const auto seed = static_cast<std::uint64_t>(cfg.integer("job.seed", 1, 0, INT64_MAX));
  std::string sand_file;
  const SandAsset sand = load_job_sand(cfg, sand_file);

  const double diameter = cfg.number("oedometer.diameter", 0.1, Range::positive(), "m");
  const double height = cfg.number("oedometer.height", 0.03, Range::positive(), "m");
  const double scale = cfg.number("oedometer.scale", 10.0, Range::positive(), "-");
  const double lo = cfg.number("oedometer.truncate_low", sand.sampling.trunc_lo, Range::half_open(0.0, 1.0), "-");
  const double hi = cfg.number("oedometer.truncate_high", sand.sampling.trunc_hi, Range{0.0, 1.0, false, true}, "-");
  if (!(lo < hi))
    throw InputError(cfg.source() + ": key 'oedometer.truncate_low': must be smaller than oedometer.truncate_high");
  const double e_guess = cfg.number("oedometer.expected_void_ratio", 0.65, Range::positive(), "-");
  const double height_tolerance = cfg.number("oedometer.height_tolerance", 0.03, Range::positive(), "-");

  CylinderGenesisSpec gen;
  gen.radius = 0.5 * diameter;
  gen.density = sand.density;
  gen.seating_stress = cfg.number("oedometer.seating_stress", 10e3, Range::positive(), "Pa");
  gen.cloud_porosity = cfg.number("oedometer.cloud_porosity", 0.6, Range{0.0, 1.0, false, false}, "-");
  gen.overlap_ratio_limit = cfg.number("oedometer.overlap_ratio_limit", 0.25, Range::positive(), "-");
  gen.packing_friction = cfg.number("oedometer.packing_friction", 0.15, Range::non_negative(), "-");
  gen.packing_rolling_friction = cfg.number("oedometer.packing_rolling_friction", 0.5, Range::non_negative(), "-");
  gen.ratio_limit = cfg.number("oedometer.genesis_ratio_limit", 1e-4, Range::positive(), "-");
  gen.max_wall_speed = cfg.number("oedometer.genesis_max_wall_speed", 0.0, Range::non_negative(), "m/s (0: from I = 1e-3)");
  gen.servo_relaxation = cfg.number("oedometer.genesis_servo_relaxation", 0.5, Range{0.0, 1.0, false, true}, "-");
  gen.max_steps_per_stage =
      static_cast<std::uint64_t>(cfg.integer("oedometer.genesis_max_steps_per_stage", 2000000, 1, INT64_MAX));
  gen.facets_around = static_cast<std::uint32_t>(cfg.integer("oedometer.facets_around", 0, 0, 4096));
  if (gen.facets_around != 0 && gen.facets_around < 16)
    throw InputError(cfg.source() + ": key 'oedometer.facets_around': must be 0 (automatic) or >= 16");
  gen.local_damping = cfg.number("damping.local", 0.7, Range::half_open(0.0, 1.0), "-");
  gen.seed = seed;
  gen.stress_tolerance = cfg.number("oedometer.stress_tolerance", 0.01, Range{0.0, 1.0, false, true}, "-");

  OedometerSpec spec;
  if (cfg.has("oedometer.stages")) {
    spec.stages = cfg.numbers("oedometer.stages", "Pa");
    if (spec.stages.empty())
      throw InputError(cfg.source() + ": key 'oedometer.stages': the stage list is empty (give at least one axial "
                                      "stress in Pa)");
  } else {
    spec.stages = default_stages();
  }
  spec.stress_tolerance = gen.stress_tolerance;
  spec.ratio_limit = cfg.number("oedometer.ratio_limit", 1e-3, Range::positive(), "-");
  spec.max_steps_per_stage =
      static_cast<std::uint64_t>(cfg.integer("oedometer.max_steps_per_stage", 500000, 1, INT64_MAX));
  spec.check_interval = static_cast<std::uint64_t>(cfg.integer("oedometer.check_interval", 100, 1, 1000000));
  spec.servo_relaxation = cfg.number("oedometer.servo_relaxation", 0.5, Range{0.0, 1.0, false, true}, "-");
  spec.servo_max_speed = cfg.number("oedometer.servo_max_speed", 0.0, Range::non_negative(), "m/s (0: from I = 1e-3)");
  validate_oedometer_spec(spec, cfg.source());  // names the key, e.g. a stage ≤ 0 Pa
  // Test contact set: the sand's calibrated set; ring and plates linear, E*_w 700 MPa, κ 5, μ_w 0 (Q11).
  gen.ball_ball = cfg.has("contact.ball_ball") ? read_material_pair(cfg, "contact.ball_ball", "rrlinear", sand.ball_ball) : sand.ball_ball;
  read_compaction_contact(cfg, "oedometer", gen.ball_ball, gen.packing_friction, gen.packing_rolling_friction);
  MaterialPair wall_default;
  wall_default.emod = 700e6;
  wall_default.kratio = 5.0;
  gen.ball_wall = cfg.has("contact.ball_wall") ? read_material_pair(cfg, "contact.ball_wall", "linear", wall_default) : wall_default;
  std::vector<MeasuredCompression> measured;
  for (const std::string& f : cfg.strings("measured.files"))
    measured.push_back(read_measured_compression(config_relative_path(cfg, f)));
  const CheckpointSettings checkpoint_settings = read_checkpoint_settings(cfg);
  cfg.reject_unknown_keys();
  if (opt.check_only) return 0;  // `grainlab run --check`: every input read and valid, nothing written
  // The grains of the first build (the ring at H0 and the expected void ratio; the height search corrects it once).
  require_job_memory("oedometer", sample_diameters(sand.gsd, kPi * gen.radius * gen.radius * height / (1.0 + e_guess),
                                                   scale, lo, hi, seed).size(), opt);
  if (report_if_finished(opt.out_dir, cfg)) return 0;
  // An unfinished run directory with a checkpoint resumes from it (validated before anything is written).
  JobCheckpoint checkpoint("oedometer", opt.out_dir, checkpoint_settings, trajectory_fingerprint(cfg, {sand_file}));
  std::unique_ptr<Checkpoint> resumed = checkpoint.read_previous(cfg.source());

  write_resolved_config(cfg, opt.out_dir);
  JsonObject manifest = start_manifest("oedometer", cfg, opt);
  manifest.set("sand", sand.name).set("gsd_assumed", sand.gsd.assumed).set("seed", static_cast<std::int64_t>(seed))
      .set("diameter", diameter).set("target_height", height).set("scale", scale)
      .set("packing_friction", gen.packing_friction).set("seating_stress", gen.seating_stress)
      .set("stages", static_cast<std::int64_t>(spec.stages.size()));
  auto write_manifest = [&]() { write_file_atomically(opt.out_dir + "/manifest.json", manifest.str()); };
  write_manifest();

  const auto t0 = JobClock::now();
  auto seconds = [&] { return seconds_since(t0); };
  ProgressReporter reporter("oedometer", opt.progress, 2.0);
  reporter.set_status_file(opt.out_dir + "/status.json");
  JobStatus status;
  status.stage = "genesis";
  reporter.report(status);
  const std::string series_path = opt.out_dir + "/series.tsv";
  const double n_stages = static_cast<double>(spec.stages.size());
  try {
    std::unique_ptr<Simulation> sim_owner;
    std::unique_ptr<OedometerTest> test;
    std::unique_ptr<SeriesWriter> series;
    SeatedSpecimen seated;
    auto record_seated = [&](std::size_t grains) {
      manifest.set("grains", static_cast<std::int64_t>(grains))
          .set("facets_around", static_cast<std::int64_t>(seated.cell.facets_around))
          .set("genesis_builds", seated.builds).set("genesis_ok", seated.ok).set("genesis_seconds", seated.seconds)
          .set("initial_height", seated.height).set("initial_void_ratio", seated.void_ratio)
          .set("initial_relative_density", (sand.e_max - seated.void_ratio) / (sand.e_max - sand.e_min))
          .set("initial_relative_density_simulated_limits",
               (sand.sim_e_max - seated.void_ratio) / (sand.sim_e_max - sand.sim_e_min))
          .set("height_within_tolerance", std::fabs(seated.height - height) <= height_tolerance * height);
      for (const auto& [name, steps] : seated.stage_steps) manifest.set("genesis_steps_" + name, steps);
    };
    const bool resuming = static_cast<bool>(resumed);
    if (resuming) {
      const std::string& file = checkpoint.path();
      seated = decode_specimen(checkpoint.blob(*resumed, "oedometer.specimen"), file);
      const OedometerProgressState state = decode_progress(checkpoint.blob(*resumed, "oedometer.state"), file);
      truncate_to_cursor(series_path, checkpoint.blob(*resumed, "oedometer.series_bytes"), file);
      sim_owner = std::make_unique<Simulation>(std::move(resumed->simulation));
      resumed.reset();
      test = std::make_unique<OedometerTest>(*sim_owner, seated.cell, spec, state);
      series = std::make_unique<SeriesWriter>(SeriesWriter::append(series_path, oedometer_series_columns().size()));
      record_seated(sim_owner->particles().size());
      manifest.set("resumed_from_step", static_cast<std::int64_t>(sim_owner->step_count()));
      reporter.print("resuming loading stage " + std::to_string(test->stage() + 1) + " at step " +
                     std::to_string(sim_owner->step_count()) + " from " + file);
    } else {
      // ---- genesis: fill the ring so that the seated height is about H0 (one bounded correction, §6.2)
      const SieveTable& table = sand.gsd;
      const GrainSampler sampler = [&](double solid) { return sample_diameters(table, solid, scale, lo, hi, seed); };
      CylinderHeightSearch search = build_cylinder_specimen_at_height(gen, height, e_guess, height_tolerance, sampler,
                                                                      genesis_progress_reporter(reporter, t0));
      GenesisResult& g = search.specimen;
      seated.cell = g.cylinder;
      seated.solid_volume = g.solid_volume;
      seated.height = g.edge[2];
      seated.void_ratio = g.void_ratio;
      seated.seconds = seconds();
      seated.ok = g.ok;
      for (std::size_t b = 0; b < search.heights.size(); ++b) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "%s%zu grains: H %.5g m", b ? "; " : "", search.grains[b], search.heights[b]);
        seated.builds += buf;
      }
      for (const GenesisStage& st : g.stages) seated.stage_steps.emplace_back(st.name, st.steps);
      record_seated(g.simulation->particles().size());
      std::fprintf(stderr, "[oedometer] genesis %s: %s; e0 = %.4f, %.0f s\n", g.ok ? "done" : "FAILED",
                   seated.builds.c_str(), g.void_ratio, seated.seconds);
      if (!g.ok) {
        const std::string why = "genesis: " + g.stages.back().name + ": " + g.stages.back().message;
        manifest.set("status", "failed").set("exit_reason", why).set("wall_seconds", seconds())
            .set("finished_utc", utc_timestamp());
        write_manifest();
        status.state = "failed";
        status.last_error = why;
        reporter.report(status);
        std::fprintf(stderr, "grainlab: protocol criterion not reached: %s\n", why.c_str());
        return 4;
      }
      sim_owner = std::move(g.simulation);
      test = std::make_unique<OedometerTest>(*sim_owner, seated.cell, seated.solid_volume, spec);
      series = std::make_unique<SeriesWriter>(series_path, oedometer_series_columns());
      series->write_row(oedometer_series_row(test->result().initial));
    }
    write_manifest();

    // ---- loading stages
    Simulation& sim = *sim_owner;
    auto save_checkpoint = [&]() {
      CheckpointBlobs b;
      b["oedometer.specimen"] = encode_specimen(seated);
      b["oedometer.state"] = encode_progress(test->state());
      b["oedometer.series_bytes"] = file_cursor(series_path);
      checkpoint.write(sim, b);
    };
    if (!resuming) save_checkpoint();  // the seated specimen: a rerun resumes here instead of rebuilding it
    status.stage = "loading";
    int shown_stage = -2;
    const OedometerSample sample = [&](const OedometerState& s) {
      series->write_row(oedometer_series_row(s));
      if (s.stage == shown_stage && !reporter.due()) return;
      shown_stage = s.stage;
      status.step = s.step;
      status.progress = static_cast<double>(s.stage) / n_stages;
      reporter.report(status);
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "stage %d: step %llu  sigma_top %.4g Pa  eps_a %.4g  e %.4f  K0 %.3f  R_avg %.2e  %.0f s",
                    s.stage + 1, static_cast<unsigned long long>(s.step), s.sigma_top, s.eps_a, s.void_ratio, s.k0,
                    s.ratio_average, seconds());
      reporter.print(buf);
    };
    while (!test->finished()) {
      test->step(sample);
      const CheckpointDue due = checkpoint.due(sim.step_count());
      if (due != CheckpointDue::no) save_checkpoint();
      if (due == CheckpointDue::write_and_stop) {
        status.progress = std::min(1.0, static_cast<double>(test->stage()) / n_stages);
        return checkpoint.stop(sim, manifest, reporter, status, seconds());
      }
    }
    const OedometerResult& r = test->result();
    write_oedometer_outputs(opt.out_dir, r, measured);

    const Diagnostics d = compute_diagnostics(sim);
    double m_load = 0.0, m_unload = 0.0;  // last loading and first unloading modulus (the summary's stiffnesses)
    for (std::size_t k = 0; k < r.stages.size(); ++k) {
      if (r.stages[k].loading) m_load = r.stages[k].modulus;
      else if (m_unload == 0.0) m_unload = r.stages[k].modulus;
    }
    manifest.set("status", r.ok ? "finished" : "failed").set("exit_reason", r.message)
        .set("stages_completed", static_cast<std::int64_t>(r.ok ? r.stages.size() : r.stages.size() - 1))
        .set("final_sigma_a", r.stages.empty() ? 0.0 : r.stages.back().end.sigma_a)
        .set("final_eps_a", r.stages.empty() ? 0.0 : r.stages.back().end.eps_a)
        .set("final_void_ratio", r.stages.empty() ? 0.0 : r.stages.back().end.void_ratio)
        .set("last_loading_modulus", m_load).set("first_unloading_modulus", m_unload)
        .set("Z", d.coordination).set("Z_mechanical", d.mechanical_coordination)
        .set("steps", static_cast<std::int64_t>(sim.step_count())).set("state_hash", hex64(sim.state_hash()))
        .set("wall_seconds", seconds())
        .set("peak_resident_bytes", static_cast<std::int64_t>(peak_resident_bytes()))
        .set("finished_utc", utc_timestamp());
    for (std::size_t k = 0; k < r.stages.size(); ++k) {
      const OedometerStage& s = r.stages[k];
      const std::string p = "stage" + std::to_string(k + 1) + "_";
      manifest.set(p + "target", s.target).set(p + "sigma_a", s.end.sigma_a).set(p + "eps_a", s.end.eps_a)
          .set(p + "e", s.end.void_ratio).set(p + "K0", s.end.k0).set(p + "M", s.modulus)
          .set(p + "steps", s.steps).set(p + "converged", s.converged);
    }
    write_manifest();
    status.state = r.ok ? "finished" : "failed";
    status.step = sim.step_count();
    status.progress = r.ok ? 1.0 : status.progress;
    status.last_error = r.ok ? "" : r.message;
    reporter.report(status);
    if (!r.ok) {  // the checkpoint stays: a rerun ends the same way without recomputing
      std::fprintf(stderr, "grainlab: protocol criterion not reached: %s\n", r.message.c_str());
      return 4;
    }
    checkpoint.remove();  // the finished run does not need it
    std::fprintf(stderr, "[oedometer] finished: %zu stages, e %.4f -> %.4f, %.0f s, %s\n", r.stages.size(),
                 seated.void_ratio, r.stages.back().end.void_ratio, seconds(), opt.out_dir.c_str());
  } catch (const StopRequested& e) {  // during genesis: nothing to checkpoint, a rerun rebuilds (same seed)
    return end_interrupted(opt.out_dir, manifest, reporter, status, e, seconds());
  } catch (const std::exception& e) {
    record_failure(opt.out_dir, manifest, reporter, status, e, seconds());
    throw;
  }
  return 0;
}

}  // namespace grainlab
