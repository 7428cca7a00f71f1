/// The triaxial job (job.kind = "triaxial"): specimen (from a file, a cache, an earlier attempt of this run,
/// or built by genesis) → shearing to the target axial strain → summary, series, outputs. Resumable: the
/// specimen is kept in the run directory as soon as it exists, shearing writes checkpoints, and SIGTERM/SIGINT
/// end the run with a checkpoint and exit code 75.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <unistd.h>

#include "protocols/job.hpp"
#include "protocols/job_common.hpp"
#include "protocols/specimen.hpp"
#include "protocols/triaxial.hpp"
#include "protocols/triaxial_outputs.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"
#include "runtime/servo.hpp"

namespace grainlab {

namespace {

namespace fs = std::filesystem;

struct TriaxialJobInputs {
  CubeGenesisInputs genesis;
  MaterialPair test_ball_ball, test_ball_wall;  ///< the contact set this run shears with
  std::string specimen_file;   ///< use this specimen instead of building one
  std::string cache_dir;       ///< share built specimens between runs (sweeps)
  TriaxialSpec spec;           ///< axial_strain_rate and servo v_max filled in once d50 is known
  double inertial_number = 1e-4;
  double servo_speed_factor = 10.0;
  double critical_from = 0.15;
  double dilatancy_window = 0.01;
  std::vector<std::string> measured;
  TriaxialOutputOptions outputs;
  HealthSettings health;
  double progress_interval = 5.0;
  CheckpointSettings checkpoint;  ///< of the shearing stage
};

TriaxialJobInputs read_inputs(ConfigReader& cfg) {
  TriaxialJobInputs in;
  TriaxialSpec& s = in.spec;
  s.confining_stress = cfg.number("triaxial.confining_stress", 300e3, Range::positive(), "Pa");
  s.intermediate_stress = cfg.number("triaxial.intermediate_stress", 0.0, Range::non_negative(), "Pa (0: from b_value)");
  s.b_value = cfg.number("triaxial.b_value", 0.0, Range::closed(0.0, 1.0), "-");
  if (s.intermediate_stress > 0.0 && cfg.has("triaxial.b_value") && s.b_value > 0.0)
    throw InputError(cfg.source() + ": keys 'triaxial.intermediate_stress' and 'triaxial.b_value': give one of them");
  s.max_axial_strain = cfg.number("triaxial.max_axial_strain", 0.20, Range{0.0, 0.6, false, true}, "-");
  s.record_strain_increment = cfg.number("triaxial.record_strain_increment", 1e-3, Range{0.0, 0.05, false, true}, "-");
  if (s.record_strain_increment >= s.max_axial_strain)
    throw InputError(cfg.source() + ": key 'triaxial.record_strain_increment': must be smaller than triaxial.max_axial_strain");
  in.inertial_number = cfg.number("triaxial.inertial_number", 1e-4, Range{0.0, 1e-2, false, true}, "-");
  s.axial_strain_rate = cfg.number("triaxial.axial_strain_rate", 0.0, Range::non_negative(), "1/s (0: from triaxial.inertial_number)");
  if (cfg.has("triaxial.axial_strain_rate") && cfg.has("triaxial.inertial_number") && s.axial_strain_rate > 0.0)
    throw InputError(cfg.source() + ": keys 'triaxial.axial_strain_rate' and 'triaxial.inertial_number': give one of them");
  s.lateral_servo.relaxation = cfg.number("triaxial.servo_relaxation", 0.5, Range{0.0, 1.0, false, true}, "-");
  s.lateral_servo.max_speed = cfg.number("triaxial.servo_max_speed", 0.0, Range::non_negative(), "m/s (0: factor × axial wall speed)");
  in.servo_speed_factor = cfg.number("triaxial.servo_speed_factor", 10.0, Range{1.0, 1000.0, true, true}, "-");
  in.critical_from = cfg.number("triaxial.critical_state_from", 0.15, Range{0.0, 1.0, true, false}, "-");
  in.dilatancy_window = cfg.number("triaxial.dilatancy_window", 0.01, Range{0.0, 0.2, false, true}, "-");
  if (in.critical_from >= s.max_axial_strain)
    throw InputError(cfg.source() + ": key 'triaxial.critical_state_from' (" + std::to_string(in.critical_from) +
                     "): must be smaller than triaxial.max_axial_strain (" + std::to_string(s.max_axial_strain) + ")");
  in.genesis = read_cube_genesis_inputs(cfg, s.confining_stress);
  in.test_ball_ball = in.genesis.spec.ball_ball;
  in.test_ball_wall = in.genesis.spec.ball_wall;
  // "sand": build (or share) the specimen with the sand's calibrated set whatever this run's contact.* keys say, then
  // install this run's set and re-equilibrate before shearing, so that runs differing only in contact parameters
  // (sweeps, calibration) start from one specimen.
  if (cfg.string("specimen.genesis_contact", "test", {"test", "sand"}) == "sand")
    in.genesis.spec.ball_ball = in.genesis.sand.ball_ball;
  in.specimen_file = config_relative_path(cfg, cfg.string("specimen.file", ""));
  in.cache_dir = config_relative_path(cfg, cfg.string("specimen.cache_dir", ""));
  for (const std::string& f : cfg.strings("measured.files")) in.measured.push_back(config_relative_path(cfg, f));
  for (const std::string& f : in.measured) read_measured_curve(f);  // validate before any work
  in.outputs.hdf5 = cfg.boolean("output.hdf5", true);
  in.outputs.plots = cfg.boolean("output.plots", true);
  in.outputs.particles = cfg.boolean("output.final_particles", true);
  in.health = read_health_settings(cfg);
  in.progress_interval = cfg.number("output.progress_interval", 5.0, Range::positive(), "s");
  in.checkpoint = read_checkpoint_settings(cfg);
  if (!in.specimen_file.empty() && !fs::is_regular_file(in.specimen_file))
    throw InputError(cfg.source() + ": key 'specimen.file': no such file '" + in.specimen_file + "'");
  return in;
}

/// Everything that fixes the shearing trajectory: a checkpoint resumes only a run with the same.
bool same_pair(const MaterialPair& a, const MaterialPair& b) {
  return a.kn == b.kn && a.ks == b.ks && a.emod == b.emod && a.kratio == b.kratio && a.friction == b.friction &&
         a.rolling_friction == b.rolling_friction && a.normal_damping_ratio == b.normal_damping_ratio &&
         a.shear_damping_ratio == b.shear_damping_ratio && a.dashpot_mode == b.dashpot_mode;
}

std::string shear_fingerprint(const std::string& specimen_fp, const TriaxialSpec& s, const MaterialPair& bb,
                              const MaterialPair& bw) {
  BlobWriter w;
  w.put_string(specimen_fp);
  for (const MaterialPair* m : {&bb, &bw})
    w.put(m->kn).put(m->ks).put(m->emod).put(m->kratio).put(m->friction).put(m->rolling_friction)
        .put(m->normal_damping_ratio).put(m->shear_damping_ratio).put(m->dashpot_mode);
  w.put(s.confining_stress).put(s.intermediate_stress).put(s.b_value).put(s.axial_strain_rate).put(s.max_axial_strain)
      .put(s.record_strain_increment).put(s.lateral_servo.relaxation).put(s.lateral_servo.max_speed)
      .put(s.lateral_servo.gain_interval);
  return hex64(fnv1a64(w.bytes().data(), w.bytes().size()));
}

std::string encode_state(const TriaxialState& st) {
  BlobWriter w;
  w.put(std::uint32_t{2});
  for (double v : st.initial_edge) w.put(v);
  w.put(st.solid_volume).put(st.next_record_strain).put(st.last_record_eps_a).put(st.last_record_eps_x)
      .put(st.last_record_time).put(st.initial_q).put(st.last_record_q).put(st.last_record_eps_v)
      .put(static_cast<int>(st.has_record));
  w.put_string(encode_servo_state(st.servo_x)).put_string(encode_servo_state(st.servo_y));
  return w.bytes();
}

TriaxialState decode_state(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " triaxial.state");
  if (r.get<std::uint32_t>() != 2) throw InputError(file + ": unknown triaxial state version (written by another grainlab)");
  TriaxialState st;
  for (double& v : st.initial_edge) v = r.get<double>();
  st.solid_volume = r.get<double>();
  st.next_record_strain = r.get<double>();
  st.last_record_eps_a = r.get<double>();
  st.last_record_eps_x = r.get<double>();
  st.last_record_time = r.get<double>();
  st.initial_q = r.get<double>();
  st.last_record_q = r.get<double>();
  st.last_record_eps_v = r.get<double>();
  st.has_record = r.get<int>() != 0;
  st.servo_x = decode_servo_state(r.get_string(), file + " servo x");
  st.servo_y = decode_servo_state(r.get_string(), file + " servo y");
  return st;
}

std::string encode_records(const std::vector<TriaxialRecord>& records) {
  BlobWriter w;
  const auto& fields = triaxial_record_fields();
  w.put(static_cast<std::uint64_t>(fields.size())).put(static_cast<std::uint64_t>(records.size()));
  for (const TriaxialRecord& r : records)
    for (const RecordField& f : fields) w.put(r.*f.member);
  return w.bytes();
}

std::vector<TriaxialRecord> decode_records(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " triaxial.records");
  const auto& fields = triaxial_record_fields();
  if (r.get<std::uint64_t>() != fields.size()) throw InputError(file + ": triaxial records of another layout");
  std::vector<TriaxialRecord> out(r.get<std::uint64_t>());
  for (TriaxialRecord& rec : out)
    for (const RecordField& f : fields) rec.*f.member = r.get<double>();
  return out;
}

/// Copy the run's specimen into the cache atomically (runs sharing the cache may publish it at once).
void publish_to_cache(const std::string& specimen_path, const std::string& cache_path) {
  fs::create_directories(fs::path(cache_path).parent_path());
  copy_file_atomically(specimen_path, cache_path);
}

}  // namespace

int run_triaxial_job(ConfigReader& cfg, const JobOptions& opt) {
  TriaxialJobInputs in = read_inputs(cfg);
  cfg.reject_unknown_keys();
  if (opt.check_only) return 0;
  require_job_memory("triaxial", in.genesis.spec.diameters.size(), opt);
  if (report_if_finished(opt.out_dir, cfg)) return 0;

  const std::string specimen_fp = specimen_fingerprint(in.genesis);
  const std::string run_specimen = opt.out_dir + "/specimen.h5";
  const std::string series_path = opt.out_dir + "/series.tsv";
  const std::string cache_path = in.cache_dir.empty() ? "" : in.cache_dir + "/specimen-" + specimen_fp + ".h5";
  // d50 and ρ of the grains fix the loading rate and the inertial number (docs/physics.md §6.4).
  const double d50 = sample_gradation(in.genesis.spec.diameters).d50;
  const double density = in.genesis.spec.density;
  TriaxialSpec& spec = in.spec;
  if (!(spec.axial_strain_rate > 0.0))
    spec.axial_strain_rate = strain_rate_for_inertial_number(in.inertial_number, spec.confining_stress, density, d50);
  const std::string shear_fp = shear_fingerprint(specimen_fp, spec, in.test_ball_ball, in.test_ball_wall);  // before v_max = 0 (auto) is resolved
  // An unfinished run directory with a checkpoint resumes from it (validated before anything is written).
  JobCheckpoint checkpoint("triaxial", opt.out_dir, in.checkpoint, shear_fp);
  std::unique_ptr<Checkpoint> resumed = checkpoint.read_previous(cfg.source());

  write_resolved_config(cfg, opt.out_dir);
  JsonObject manifest = start_manifest("triaxial", cfg, opt);
  manifest.set("sand", in.genesis.sand.name).set("gsd_assumed", in.genesis.sand.gsd.assumed)
      .set("seed", static_cast<std::int64_t>(in.genesis.spec.seed))
      .set("grains", static_cast<std::int64_t>(in.genesis.spec.diameters.size()))
      .set("d50", d50).set("confining_stress", spec.confining_stress).set("b_value", spec.b_value)
      .set("intermediate_stress", spec.intermediate_stress).set("axial_strain_rate", spec.axial_strain_rate)
      .set("target_inertial_number", in.inertial_number).set("max_axial_strain", spec.max_axial_strain);
  auto write_manifest = [&]() { write_file_atomically(opt.out_dir + "/manifest.json", manifest.str()); };
  write_manifest();

  const auto t0 = JobClock::now();
  ProgressReporter reporter("triaxial", opt.progress, in.progress_interval);
  reporter.set_status_file(opt.out_dir + "/status.json");
  JobStatus status;
  status.stage = "specimen";
  reporter.report(status);
  double preparation_seconds = 0.0;
  try {
    // ---- the specimen
    SpecimenBuild specimen;
    std::string specimen_source;
    if (!in.specimen_file.empty()) {
      specimen = read_specimen(in.specimen_file);
      specimen_source = in.specimen_file;
    } else if (fs::is_regular_file(run_specimen)) {
      specimen = read_specimen(run_specimen, specimen_fp);
      specimen_source = run_specimen + " (earlier attempt of this run)";
    } else if (!cache_path.empty() && fs::is_regular_file(cache_path)) {
      specimen = read_specimen(cache_path, specimen_fp);
      specimen_source = cache_path + " (cache)";
    } else {
      reporter.print("building the specimen: " + std::to_string(in.genesis.spec.diameters.size()) + " grains, p0 = " +
                     std::to_string(static_cast<long>(in.genesis.spec.confining_stress)) + " Pa");
      specimen = build_specimen(in.genesis, genesis_progress_reporter(reporter, t0));
      specimen_source = "built by this run";
      for (const auto& [mu, e] : specimen.tried) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "genesis: mu_pack %.4f gives e = %.4f", mu, e);
        reporter.print(buf);
      }
      if (specimen.ok()) {
        write_specimen(run_specimen, specimen, in.genesis);
        if (!cache_path.empty()) publish_to_cache(run_specimen, cache_path);
      }
    }
    preparation_seconds = seconds_since(t0);
    record_specimen(manifest, specimen, in.genesis.sand);
    manifest.set("specimen_source", specimen_source).set("specimen_fingerprint", specimen_fp)
        .set("preparation_seconds", preparation_seconds);
    if (!specimen.ok()) {
      manifest.set("status", "failed").set("exit_reason", "specimen genesis: " + specimen.failure())
          .set("wall_seconds", seconds_since(t0));
      write_manifest();
      std::fprintf(stderr, "[triaxial] specimen genesis did not meet its criteria: %s\n", specimen.failure().c_str());
      return 4;
    }

    // ---- this run's contact set on a specimen built with another one (a shared or given specimen)
    if (!resumed) {
      Simulation& ss = *specimen.specimen.simulation;
      const MaterialTable& m = ss.materials();
      if (m.ball_ball.size() != 1 || m.ball_wall.size() != 1 || !same_pair(m.ball_ball[0], in.test_ball_ball) ||
          !same_pair(m.ball_wall[0], in.test_ball_wall)) {
        MaterialTable test = m;
        test.ball_ball = {in.test_ball_ball};
        test.ball_wall = {in.test_ball_wall};
        ss.set_materials(test);
        ServoSettings servo;
        double mean_radius = 0.0;
        for (double r : ss.particles().radius) mean_radius += r / ss.particles().size();
        servo.max_speed = quasi_static_servo_speed(in.genesis.spec, mean_radius, specimen.specimen.edge[2], spec.confining_stress);
        const double p0 = spec.confining_stress;
        std::vector<PlanarServo> servos = make_box_servos(ss, BoxWalls{}, {p0, p0, p0}, servo);
        ServoStageCriteria criteria;
        criteria.stress_tolerance = in.genesis.spec.stress_tolerance;
        criteria.ratio_limit = in.genesis.spec.ratio_limit;
        criteria.max_steps = in.genesis.spec.max_steps_per_stage;
        reporter.print("installing this run's contact set on the specimen and re-equilibrating at sigma3");
        const ServoStageReport r = run_servo_stage(ss, servos, criteria);
        for (const PlanarServo& sv : servos) sv.stop(ss);
        manifest.set("reequilibration_steps", static_cast<std::int64_t>(r.last.steps));
        if (!r.converged()) {
          manifest.set("status", "failed").set("exit_reason", "re-equilibration with this run's contact set: " + r.message)
              .set("wall_seconds", seconds_since(t0));
          write_manifest();
          std::fprintf(stderr, "[triaxial] re-equilibration did not converge: %s\n", r.message.c_str());
          return 4;
        }
      }
    }

    // ---- shearing
    std::unique_ptr<Simulation> sim_owner;
    std::unique_ptr<TriaxialTest> test;
    std::vector<TriaxialRecord> records;
    HealthMonitor health(in.health, "triaxial");
    const std::vector<RecordField>& fields = triaxial_record_fields();
    std::vector<SeriesColumn> columns;
    for (const RecordField& f : fields) columns.push_back({f.name, f.unit});
    if (!(spec.lateral_servo.max_speed > 0.0))
      spec.lateral_servo.max_speed = in.servo_speed_factor * 0.5 * spec.axial_strain_rate * specimen.specimen.edge[2];
    std::unique_ptr<SeriesWriter> series;
    if (resumed) {
      const std::string& file = checkpoint.path();
      records = decode_records(checkpoint.blob(*resumed, "triaxial.records"), file);
      const TriaxialState state = decode_state(checkpoint.blob(*resumed, "triaxial.state"), file);
      health.set_previous_kinetic_energy(
          BlobReader(checkpoint.blob(*resumed, "health.previous_kinetic_energy"), file).get<double>());
      truncate_to_cursor(series_path, checkpoint.blob(*resumed, "triaxial.series_bytes"), file);
      sim_owner = std::make_unique<Simulation>(std::move(resumed->simulation));
      test = std::make_unique<TriaxialTest>(*sim_owner, spec, d50, density, state);
      series = std::make_unique<SeriesWriter>(SeriesWriter::append(series_path, columns.size()));
      manifest.set("resumed_from_step", static_cast<std::int64_t>(sim_owner->step_count()));
      reporter.print("resuming shearing at step " + std::to_string(sim_owner->step_count()) + " from " + file);
      resumed.reset();
    } else {
      sim_owner = std::move(specimen.specimen.simulation);
      test = std::make_unique<TriaxialTest>(*sim_owner, spec, d50, density);
      series = std::make_unique<SeriesWriter>(series_path, columns);
    }
    Simulation& sim = *sim_owner;
    manifest.set("axial_wall_speed", test->axial_wall_speed()).set("lateral_servo_max_speed", spec.lateral_servo.max_speed)
        .set("timestep", sim.timestep());
    write_manifest();
    auto write_record = [&](const TriaxialRecord& r) {
      records.push_back(r);
      std::vector<double> row;
      for (const RecordField& f : fields) row.push_back(r.*f.member);
      series->write_row(row);
    };
    auto save_checkpoint = [&]() {
      health.check(sim, false);  // never store a state that fails the checks
      CheckpointBlobs b;
      b["triaxial.state"] = encode_state(test->state());
      b["triaxial.records"] = encode_records(records);
      b["triaxial.series_bytes"] = file_cursor(series_path);
      b["health.previous_kinetic_energy"] = BlobWriter().put(health.previous_kinetic_energy()).bytes();
      checkpoint.write(sim, b);
    };
    if (records.empty()) write_record(test->record());
    const auto t_shear = JobClock::now();
    const std::uint64_t first_step = sim.step_count();
    const double eps_at_start = test->axial_strain();
    while (!test->finished()) {
      test->step();
      health.after_step(sim);
      if (test->record_due()) write_record(test->record());
      const CheckpointDue due = checkpoint.due(sim.step_count());
      if (due != CheckpointDue::no) save_checkpoint();
      if (due == CheckpointDue::write_and_stop) {
        status.stage = "shear";
        status.progress = std::min(1.0, std::max(0.0, test->axial_strain() / spec.max_axial_strain));
        return checkpoint.stop(sim, manifest, reporter, status, seconds_since(t0));
      }
      if (reporter.due()) {
        const double eps = test->axial_strain(), elapsed = seconds_since(t_shear);
        status.stage = "shear";
        status.step = sim.step_count();
        status.progress = std::min(1.0, std::max(0.0, eps / spec.max_axial_strain));
        reporter.report(status);
        const double rate = static_cast<double>(sim.step_count() - first_step) / elapsed;
        const double left = time_left_seconds(eps, eps_at_start, spec.max_axial_strain, elapsed);
        char buf[200];
        std::snprintf(buf, sizeof buf, "shear: eps_a %.2f %% of %.0f %%  q %.1f kPa  eps_v %.2f %%  %.0f steps/s  "
                      "time left %s", 100.0 * eps, 100.0 * spec.max_axial_strain, records.back().q / 1e3,
                      100.0 * records.back().eps_v, rate, format_duration(left).c_str());
        reporter.print(buf);
      }
    }
    if (records.back().eps_a < test->axial_strain()) write_record(test->record());
    const double shear_seconds = seconds_since(t_shear);
    const TriaxialSummary sum = summarize_triaxial(records, in.critical_from, in.dilatancy_window);
    std::vector<MeasuredCurve> measured;
    for (const std::string& f : in.measured) measured.push_back(read_measured_curve(f));
    const TriaxialOutputReport out = write_triaxial_outputs(opt.out_dir, sim, records, sum, measured, in.outputs,
                                                            manifest.str());
    const Diagnostics d = compute_diagnostics(sim);
    manifest.set("status", "finished").set("exit_reason", "reached the maximum axial strain")
        .set("e0", sum.e0).set("peak_q", sum.peak_q).set("peak_axial_strain", sum.peak_axial_strain)
        .set("phi_peak_deg", sum.phi_peak_deg).set("phi_cs_deg", sum.phi_cs_deg)
        .set("dilatancy_angle_deg", sum.dilatancy_angle_deg).set("e50_pa", sum.e50)
        .set("initial_poisson_ratio", sum.initial_poisson_ratio).set("eps_v_at_10_percent", sum.eps_v_at_10)
        .set("max_contraction", sum.max_contraction)
        .set("contraction_to_dilation_axial_strain", sum.contraction_to_dilation_strain)
        .set("critical_state_dilatancy_deg", sum.critical_state_dilatancy_deg)
        .set("e_cs", sum.e_cs).set("p_cs", sum.p_cs).set("e_cs_sphere", sum.e_cs_sphere).set("p_cs_sphere", sum.p_cs_sphere)
        .set("e0_sphere", records.front().void_ratio_sphere)
        .set("final_void_ratio", sum.final_void_ratio).set("inertial_number", sum.mean_inertial_number)
        .set("max_inertial_number", sum.max_inertial_number)
        .set("max_lateral_stress_error", sum.max_lateral_stress_error).set("final_Z", d.coordination)
        .set("final_Z_mechanical", d.mechanical_coordination).set("steps", static_cast<std::int64_t>(sim.step_count()))
        .set("shear_steps", static_cast<std::int64_t>(sim.step_count() - first_step))
        .set("shear_seconds", shear_seconds)
        .set("particle_steps_per_second",
             static_cast<double>(sim.particles().size()) * static_cast<double>(sim.step_count() - first_step) / shear_seconds)
        .set("records", static_cast<std::int64_t>(records.size())).set("state_hash", hex64(sim.state_hash()))
        .set("peak_resident_bytes", static_cast<std::int64_t>(peak_resident_bytes()))
        .set("wall_seconds", seconds_since(t0)).set("finished_utc", utc_timestamp());
    for (std::size_t k = 0; k < out.misfits.size(); ++k)
      manifest.set("misfit_q_" + measured[k].name, out.misfits[k].q_nrmse)
          .set("misfit_eps_v_" + measured[k].name, out.misfits[k].eps_v_nrmse);
    write_manifest();
    status.state = "finished";
    status.stage = "shear";
    status.progress = 1.0;
    status.step = sim.step_count();
    reporter.report(status);
    checkpoint.remove();
    std::fprintf(stderr, "[triaxial] finished: e0 %.3f  peak q %.1f kPa at eps_a %.1f %%  phi_peak %.1f deg  "
                         "phi_cs %.1f deg  psi_max %.1f deg  I %.1e  prep %s  shear %s  -> %s\n",
                 sum.e0, sum.peak_q / 1e3, 100.0 * sum.peak_axial_strain, sum.phi_peak_deg, sum.phi_cs_deg,
                 sum.dilatancy_angle_deg, sum.mean_inertial_number, format_duration(preparation_seconds).c_str(),
                 format_duration(shear_seconds).c_str(), opt.out_dir.c_str());
  } catch (const StopRequested& e) {  // during the specimen build: nothing to checkpoint, a rerun rebuilds
    return end_interrupted(opt.out_dir, manifest, reporter, status, e, seconds_since(t0));
  } catch (const std::exception& e) {
    record_failure(opt.out_dir, manifest, reporter, status, e, seconds_since(t0));
    throw;
  }
  return 0;
}

}  // namespace grainlab
