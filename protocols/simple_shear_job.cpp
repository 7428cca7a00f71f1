/// The simple shear job (job.kind = "simple_shear"): specimen preparation in the stacked-ring cell
/// (protocols/simple_shear.hpp) → laminar shear to the target strain with full records → summary, series,
/// outputs (protocols/simple_shear_outputs.hpp). Not resumable yet (no checkpoint): SIGTERM ends it.
#include <cmath>
#include <cstdio>

#include "protocols/job.hpp"
#include "protocols/job_common.hpp"
#include "protocols/simple_shear.hpp"
#include "protocols/simple_shear_outputs.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/errors.hpp"
#include "runtime/grain_size.hpp"

namespace grainlab {

namespace {

struct ShearJobInputs {
  std::string sand_file;
  SandAsset sand;
  RingGenesisSpec genesis;
  SimpleShearSpec shear;
  double inertial_number = 1e-4, cloud_void_ratio = 0.75, scale = 5.0, truncate_low = 0.2, truncate_high = 0.98;
  double servo_speed_factor = 10.0;
  ShearOutputOptions outputs;
  HealthSettings health;
  double progress_interval = 5.0;
  double wall_time_limit = 0.0;  ///< s of shearing, 0: none
};

MaterialPair wall_pair(ConfigReader& cfg, const std::string& name, double emod, double friction) {
  MaterialPair m;
  m.emod = cfg.number("shear." + name + "_emod", emod, Range::positive(), "Pa");
  m.kratio = cfg.number("shear." + name + "_kratio", 5.0, Range::positive(), "-");
  m.friction = cfg.number("shear." + name + "_friction", friction, Range::non_negative(), "-");
  return m;
}

ShearJobInputs read_inputs(ConfigReader& cfg) {
  ShearJobInputs in;
  in.sand_file = config_relative_path(cfg, cfg.string("sand.file", "cuxhaven_sand.toml"));
  in.sand = load_sand_asset(in.sand_file);
  RingGenesisSpec& g = in.genesis;
  ShearCellSpec& c = g.cell;
  c.radius = cfg.number("shear.radius", 0.035, Range::positive(), "m");
  c.height = cfg.number("shear.height", 0.0286, Range::positive(), "m");
  c.rings = static_cast<std::uint32_t>(cfg.integer("shear.rings", 10, 2, 100));
  c.ring_width = cfg.number("shear.ring_width", 0.005, Range::positive(), "m");
  c.facets_around = static_cast<std::uint32_t>(cfg.integer("shear.facets_around", 128, 8, 4096));
  c.headroom = cfg.number("shear.headroom", 0.25, Range::closed(0.0, 2.0), "- (fraction of shear.height)");
  in.scale = cfg.number("shear.scale", 5.0, Range::positive(), "-");
  in.truncate_low = cfg.number("shear.truncate_low", 0.20, Range::half_open(0.0, 1.0), "-");
  in.truncate_high = cfg.number("shear.truncate_high", in.sand.sampling.trunc_hi, Range{0.0, 1.0, false, true}, "-");
  if (!(in.truncate_low < in.truncate_high))
    throw InputError(cfg.source() + ": key 'shear.truncate_low': must be smaller than shear.truncate_high");
  in.cloud_void_ratio = cfg.number("shear.cloud_void_ratio", 0.75, Range{0.43, 5.0, true, true}, "- (sets the grain count)");
  g.seed = static_cast<std::uint64_t>(cfg.integer("job.seed", 1, 0, INT64_MAX));
  g.density = in.sand.density;
  g.overlap_ratio_limit = cfg.number("shear.overlap_ratio_limit", 0.02, Range::positive(), "-");
  g.packing_friction = cfg.number("shear.packing_friction", 0.10, Range::non_negative(), "-");
  g.packing_rolling_friction = cfg.number("shear.packing_rolling_friction", 0.5, Range::non_negative(), "-");
  g.isotropic_stress = cfg.number("shear.isotropic_stress", 200e3, Range::positive(), "Pa");
  g.vertical_stress = cfg.number("shear.vertical_stress", 200e3, Range::positive(), "Pa");
  g.stress_tolerance = cfg.number("shear.stress_tolerance", 0.01, Range{0.0, 1.0, false, true}, "-");
  g.ratio_limit = cfg.number("shear.ratio_limit", 1e-4, Range::positive(), "-");
  g.max_wall_speed = cfg.number("shear.max_wall_speed", 0.0, Range::non_negative(), "m/s (0: from I = 1e-3)");
  g.local_damping = cfg.number("damping.local", 0.7, Range::half_open(0.0, 1.0), "-");
  g.max_steps_per_stage = static_cast<std::uint64_t>(cfg.integer("shear.max_steps_per_stage", 2000000, 1, INT64_MAX));
  g.ball_ball = cfg.has("contact.ball_ball") ? read_material_pair(cfg, "contact.ball_ball", "rrlinear") : in.sand.ball_ball;
  g.ball_ring = wall_pair(cfg, "ring", 1.5e9, 0.1);
  g.ball_cap = wall_pair(cfg, "cap", 1.5e9, 0.42);
  g.diameters = sample_diameters(in.sand.gsd, ring_cell_solid_volume(c, in.cloud_void_ratio), in.scale, in.truncate_low,
                                 in.truncate_high, g.seed);

  SimpleShearSpec& s = in.shear;
  s.vertical_stress = g.vertical_stress;
  s.max_shear_strain = cfg.number("shear.max_shear_strain", 0.40, Range{0.0, 2.0, false, true}, "-");
  s.record_strain_increment = cfg.number("shear.record_strain_increment", 0.0025, Range{0.0, 0.1, false, true}, "-");
  if (s.record_strain_increment >= s.max_shear_strain)
    throw InputError(cfg.source() + ": key 'shear.record_strain_increment': must be smaller than shear.max_shear_strain");
  in.inertial_number = cfg.number("shear.inertial_number", 1e-4, Range{0.0, 1e-2, false, true}, "-");
  s.shear_velocity = cfg.number("shear.velocity", 0.0, Range::non_negative(), "m/s (0: from shear.inertial_number)");
  if (cfg.has("shear.velocity") && cfg.has("shear.inertial_number") && s.shear_velocity > 0.0)
    throw InputError(cfg.source() + ": keys 'shear.velocity' and 'shear.inertial_number': give one of them");
  if (cfg.has("shear.full_records")) s.full_records = cfg.numbers("shear.full_records", "-");
  for (std::size_t k = 0; k < s.full_records.size(); ++k)
    if (!(s.full_records[k] >= 0.0) || (k > 0 && !(s.full_records[k] > s.full_records[k - 1])))
      throw InputError(cfg.source() + ": key 'shear.full_records': strains must be ≥ 0 and strictly ascending");
  s.sphere_radius = cfg.number("shear.sphere_radius", 0.010, Range::positive(), "m");
  s.column_radius = cfg.number("shear.column_radius", 0.0, Range::non_negative(), "m (0: d50)");
  s.cap_servo.relaxation = cfg.number("shear.servo_relaxation", 0.5, Range{0.0, 1.0, false, true}, "-");
  in.servo_speed_factor = cfg.number("shear.servo_speed_factor", 10.0, Range{1.0, 1000.0, true, true}, "-");
  if (cfg.has("shear.force_chain_records")) in.outputs.force_chain_records = cfg.numbers("shear.force_chain_records", "-");
  in.outputs.hdf5 = cfg.boolean("output.hdf5", true);
  in.outputs.plots = cfg.boolean("output.plots", true);
  in.outputs.vtk = cfg.boolean("output.vtk", true);
  in.health = read_health_settings(cfg);
  in.progress_interval = cfg.number("output.progress_interval", 5.0, Range::positive(), "s");
  in.wall_time_limit = cfg.number("output.wall_time_limit", 0.0, Range::non_negative(), "s (0: none)");
  if (s.sphere_radius > 0.5 * c.height)
    throw InputError(cfg.source() + ": key 'shear.sphere_radius' (" + std::to_string(s.sphere_radius) +
                     " m): must be at most half of shear.height (" + std::to_string(0.5 * c.height) + " m)");
  return in;
}

std::string stage_line(const RingStage& s) {
  return s.name + ": " + (s.converged ? "converged" : "FAILED") + " after " + std::to_string(s.steps) + " steps (" +
         s.message + ")";
}

}  // namespace

int run_simple_shear_job(ConfigReader& cfg, const JobOptions& opt) {
  ShearJobInputs in = read_inputs(cfg);
  cfg.reject_unknown_keys();
  if (opt.check_only) return 0;  // `grainlab run --check`: every input read and valid, nothing written
  if (report_if_finished(opt.out_dir)) return 0;
  const double d50 = sample_gradation(in.genesis.diameters).d50;
  const double density = in.genesis.density;
  write_resolved_config(cfg, opt.out_dir);
  JsonObject manifest = start_manifest("simple_shear", cfg, opt);
  manifest.set("sand", in.sand.name).set("gsd_assumed", in.sand.gsd.assumed)
      .set("seed", static_cast<std::int64_t>(in.genesis.seed))
      .set("grains", static_cast<std::int64_t>(in.genesis.diameters.size())).set("d50", d50).set("scale", in.scale)
      .set("truncate_low", in.truncate_low).set("rings", static_cast<std::int64_t>(in.genesis.cell.rings))
      .set("cell_radius", in.genesis.cell.radius).set("cell_height", in.genesis.cell.height)
      .set("vertical_stress", in.shear.vertical_stress).set("max_shear_strain", in.shear.max_shear_strain);
  auto write_manifest = [&]() { write_file_atomically(opt.out_dir + "/manifest.json", manifest.str()); };
  write_manifest();
  const auto t0 = JobClock::now();
  ProgressReporter reporter("simple_shear", opt.progress, in.progress_interval);
  try {
    reporter.print("preparing the specimen: " + std::to_string(in.genesis.diameters.size()) + " grains in " +
                   std::to_string(in.genesis.cell.rings) + " rings");
    RingSpecimen sp = build_ring_specimen(in.genesis, [&](const std::string& stage, std::uint64_t steps, double err,
                                                          double ratio) {
      if (!reporter.due()) return;
      char b[160];
      std::snprintf(b, sizeof b, "%s: %llu steps, criterion %.3g, R_avg %.2e, %s", stage.c_str(),
                    static_cast<unsigned long long>(steps), err, ratio, format_duration(seconds_since(t0)).c_str());
      reporter.print(b);
    });
    const double preparation_seconds = seconds_since(t0);
    std::vector<std::string> stages;
    for (const RingStage& s : sp.stages) {
      stages.push_back(stage_line(s));
      reporter.print(stages.back());
    }
    std::string joined;
    for (const std::string& l : stages) joined += (joined.empty() ? "" : "; ") + l;
    manifest.set("preparation_stages", joined).set("preparation_seconds", preparation_seconds)
        .set("consolidated_void_ratio", sp.void_ratio).set("consolidated_height", sp.height)
        .set("consolidated_radius", sp.radius).set("consolidated_vertical_stress", sp.vertical_stress)
        .set("consolidated_radial_stress", sp.radial_stress);
    if (!sp.ok) {
      manifest.set("status", "failed").set("exit_reason", "specimen preparation: " + sp.stages.back().message)
          .set("wall_seconds", seconds_since(t0));
      write_manifest();
      std::fprintf(stderr, "[simple_shear] specimen preparation did not meet its criteria: %s\n",
                   sp.stages.back().message.c_str());
      return 4;
    }
    Simulation& sim = *sp.simulation;
    SimpleShearSpec& spec = in.shear;
    if (!(spec.shear_velocity > 0.0))
      spec.shear_velocity = shear_velocity_for_inertial_number(in.inertial_number, spec.vertical_stress, density, d50,
                                                               sp.height);
    spec.cap_servo.max_speed = in.servo_speed_factor * spec.shear_velocity;
    SimpleShearTest test(sim, sp.cell, spec, d50, density);
    manifest.set("shear_velocity", spec.shear_velocity).set("target_inertial_number", in.inertial_number)
        .set("timestep", sim.timestep()).set("sphere_radius", spec.sphere_radius);
    write_manifest();

    const auto& fields = shear_record_fields();
    std::vector<SeriesColumn> columns;
    for (const ShearRecordField& f : fields) columns.push_back({f.name, f.unit});
    SeriesWriter series(opt.out_dir + "/series.tsv", columns);
    std::vector<ShearRecord> records;
    std::vector<ShearSnapshot> snapshots;
    std::vector<vtk::PvdEntry> pvd;
    HealthMonitor health(in.health, "simple_shear");
    auto write_record = [&]() {
      records.push_back(test.record());
      std::vector<double> row;
      for (const ShearRecordField& f : fields) row.push_back(f.get(records.back()));
      series.write_row(row);
    };
    auto full_record = [&]() {
      snapshots.push_back(test.full_record());
      if (in.outputs.vtk) write_shear_frame(opt.out_dir, sim, snapshots.back(), static_cast<int>(snapshots.size() - 1), pvd);
    };
    write_record();
    if (test.full_record_due()) full_record();
    const auto t_shear = JobClock::now();
    const std::uint64_t first_step = sim.step_count();
    bool out_of_time = false;
    while (!test.finished()) {
      if (in.wall_time_limit > 0.0 && sim.step_count() % 100 == 0 && seconds_since(t_shear) > in.wall_time_limit) {
        out_of_time = true;
        break;
      }
      test.step();
      health.after_step(sim);
      const bool full = test.full_record_due();
      if (test.record_due() || full) write_record();
      if (full) full_record();
      if (reporter.due()) {
        const double g = test.shear_strain(), el = seconds_since(t_shear);
        const double left = g > 0.0 ? (spec.max_shear_strain - g) * el / g : NAN;
        char b[200];
        std::snprintf(b, sizeof b, "shear: gamma %.2f %% of %.0f %%  tau %.1f kPa  sigma_v %.1f kPa  e %.4f  "
                      "%.0f steps/s  time left %s", 100.0 * g, 100.0 * spec.max_shear_strain, records.back().tau / 1e3,
                      records.back().sigma_v / 1e3, records.back().void_ratio,
                      static_cast<double>(sim.step_count() - first_step) / el, format_duration(left).c_str());
        reporter.print(b);
      }
    }
    if (records.back().gamma < test.shear_strain()) write_record();
    const bool last_full = !snapshots.empty() && snapshots.back().gamma < test.shear_strain() - 1e-9 &&
                           spec.full_records.size() > 0 && spec.full_records.back() <= test.shear_strain() + 1e-9 &&
                           snapshots.size() < spec.full_records.size();
    if (last_full) full_record();
    const double shear_seconds = seconds_since(t_shear);
    const ShearSummary sum = summarize_simple_shear(records, spec.vertical_stress);
    const std::vector<std::string> files =
        write_simple_shear_outputs(opt.out_dir, test, records, snapshots, sum, d50, in.outputs, manifest.str());
    char reason[160];
    std::snprintf(reason, sizeof reason, "output.wall_time_limit (%.0f s) reached at gamma = %.4f before shear.max_shear_strain; outputs written up to there",
                  in.wall_time_limit, test.shear_strain());
    manifest.set("status", out_of_time ? "incomplete" : "finished")
        .set("exit_reason", out_of_time ? std::string(reason) : std::string("reached the maximum shear strain"))
        .set("final_gamma", test.shear_strain())
        .set("e0", sum.e0).set("final_void_ratio", sum.final_void_ratio)
        .set("peak_stress_ratio", sum.peak_stress_ratio).set("peak_gamma", sum.peak_gamma)
        .set("Z0", sum.Z0).set("Z_final", sum.Z_final).set("inertial_number", sum.mean_inertial_number)
        .set("max_inertial_number", sum.max_inertial_number).set("max_sigma_v_error", sum.max_sigma_v_error)
        .set("max_grains_outside", [&] {
          double m = 0.0;
          for (const ShearRecord& r : records) m = std::max(m, r.grains_outside);
          return static_cast<std::int64_t>(m);
        }())
        .set("steps", static_cast<std::int64_t>(sim.step_count()))
        .set("shear_steps", static_cast<std::int64_t>(sim.step_count() - first_step))
        .set("shear_seconds", shear_seconds).set("records", static_cast<std::int64_t>(records.size()))
        .set("full_records", static_cast<std::int64_t>(snapshots.size())).set("files", [&] {
          std::string j;
          for (const std::string& f : files) j += (j.empty() ? "" : " ") + f;
          return j;
        }())
        .set("state_hash", hex64(sim.state_hash()))
        .set("peak_resident_bytes", static_cast<std::int64_t>(peak_resident_bytes()))
        .set("wall_seconds", seconds_since(t0)).set("finished_utc", utc_timestamp());
    for (int k = 0; k < 5; ++k) {
      const std::string tag = std::to_string(static_cast<int>(std::lround(100.0 * kShearSummaryStrains[k])));
      manifest.set("tau_at_" + tag + "_percent", sum.tau_at[k])
          .set("non_coaxiality_deg_at_" + tag + "_percent", sum.non_coaxiality_at[k])
          .set("theta_sigma_deg_at_" + tag + "_percent", sum.theta_sigma_at[k]);
    }
    {  // zone void ratios (e_zone/e_tot, bottom first) and column shapes at every full record
      const ParticleColumns cols = shear_columns(test, d50);
      for (const ShearSnapshot& snap : snapshots) {
        const ShearRecord* rec = &records.front();
        for (const ShearRecord& r : records)
          if (std::abs(r.gamma - snap.gamma) < std::abs(rec->gamma - snap.gamma)) rec = &r;
        char tag[8];
        std::snprintf(tag, sizeof tag, "%03d", static_cast<int>(std::lround(100.0 * snap.gamma)));
        std::string zones, shear, kink;
        for (double z : rec->zone_e) zones += (zones.empty() ? "" : " ") + std::to_string(z);
        for (const ColumnShape& c : column_shapes(test, cols, snap, d50)) {
          shear += (shear.empty() ? "" : " ") + std::to_string(c.max_local_shear);
          kink += (kink.empty() ? "" : " ") + std::to_string(c.max_deviation);
        }
        manifest.set(std::string("zone_e_norm_at_") + tag, zones).set(std::string("void_ratio_at_") + tag, rec->void_ratio)
            .set(std::string("Z_at_") + tag, rec->Z).set(std::string("column_max_local_shear_at_") + tag, shear)
            .set(std::string("column_max_deviation_m_at_") + tag, kink);
      }
    }
    write_manifest();
    std::fprintf(stderr, "[simple_shear] finished: %zu grains  e0 %.3f  e_end %.3f  max tau/sigma_v %.3f at gamma %.1f %%  "
                         "I %.1e  prep %s  shear %s  -> %s\n",
                 in.genesis.diameters.size(), sum.e0, sum.final_void_ratio, sum.peak_stress_ratio,
                 100.0 * sum.peak_gamma, sum.mean_inertial_number, format_duration(preparation_seconds).c_str(),
                 format_duration(shear_seconds).c_str(), opt.out_dir.c_str());
    if (out_of_time) {
      std::fprintf(stderr, "[simple_shear] %s\n", reason);
      return 4;
    }
  } catch (const std::exception& e) {
    manifest.set("status", "failed").set("exit_reason", e.what()).set("wall_seconds", seconds_since(t0));
    write_manifest();
    throw;
  }
  return 0;
}

}  // namespace grainlab
