// The oedometer job (job.kind = "oedometer", physics.md §6.2): cylinder genesis at the target height, then
// the loading stages; run directory with manifest.json, config.resolved.toml, series.tsv and stages.tsv.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>

#include "grainlab/build_info.hpp"
#include "protocols/genesis.hpp"
#include "protocols/job.hpp"
#include "protocols/job_common.hpp"
#include "protocols/oedometer.hpp"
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

}  // namespace

int run_oedometer_job(ConfigReader& cfg, const JobOptions& opt) {
  using Clock = std::chrono::steady_clock;
  // ---- read and validate everything first
  const auto seed = static_cast<std::uint64_t>(cfg.integer("job.seed", 1, 0, INT64_MAX));
  std::string sand_file = cfg.string("sand.file", "cuxhaven_sand.toml");
  if (fs::path(sand_file).is_relative() && !cfg.base_directory().empty())
    sand_file = (fs::path(cfg.base_directory()) / sand_file).string();
  const SandAsset sand = load_sand_asset(sand_file);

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
  gen.ball_ball = cfg.has("contact.ball_ball") ? read_material_pair(cfg, "contact.ball_ball", "rrlinear") : sand.ball_ball;
  MaterialPair wall_default;
  wall_default.emod = 700e6;
  wall_default.kratio = 5.0;
  gen.ball_wall = cfg.has("contact.ball_wall") ? read_material_pair(cfg, "contact.ball_wall", "linear") : wall_default;
  std::vector<MeasuredCompression> measured;
  for (const std::string& f : cfg.strings("measured.files"))
    measured.push_back(read_measured_compression(config_relative_path(cfg, f)));
  cfg.reject_unknown_keys();
  if (opt.check_only) return 0;  // `grainlab run --check`: every input read and valid, nothing written

  fs::create_directories(opt.out_dir);
  {
    std::ostringstream s;
    s << "# resolved configuration of this run (defaults included), SI units\n" << cfg.resolved() << "\n";
    write_file_atomically(opt.out_dir + "/config.resolved.toml", s.str());
  }
  JsonObject manifest;
  manifest.set("status", "running").set("job", "oedometer").set("version", build_info::version)
      .set("config", cfg.source()).set("sand", sand.name).set("gsd_assumed", sand.gsd.assumed)
      .set("seed", static_cast<std::int64_t>(seed)).set("threads", static_cast<std::int64_t>(opt.threads))
      .set("diameter", diameter).set("target_height", height).set("scale", scale)
      .set("packing_friction", gen.packing_friction).set("seating_stress", gen.seating_stress)
      .set("stages", static_cast<std::int64_t>(spec.stages.size())).set("units", "SI")
      .set("sign_convention", "compression positive for stresses and strains").set("started_utc", utc_timestamp());
  write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());

  const auto t0 = Clock::now();
  auto last = Clock::now();
  auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  const GenesisProgress progress = [&](const std::string& stage, std::uint64_t steps, double err, double ratio) {
    if (!opt.progress || std::chrono::duration<double>(Clock::now() - last).count() < 2.0) return;
    last = Clock::now();
    std::fprintf(stderr, "[oedometer] genesis %s: step %llu  criterion %.3g  R_avg %.2e  %.0f s\n", stage.c_str(),
                 static_cast<unsigned long long>(steps), err, ratio, seconds());
  };

  // ---- genesis: fill the ring so that the seated height is about H0 (one bounded correction, §6.2)
  const SieveTable& table = sand.gsd;
  const GrainSampler sampler = [&](double solid) { return sample_diameters(table, solid, scale, lo, hi, seed); };
  CylinderHeightSearch search =
      build_cylinder_specimen_at_height(gen, height, e_guess, height_tolerance, sampler, progress);
  GenesisResult& g = search.specimen;
  const double genesis_seconds = seconds();
  std::string builds;
  for (std::size_t b = 0; b < search.heights.size(); ++b) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s%zu grains: H %.5g m", b ? "; " : "", search.grains[b], search.heights[b]);
    builds += buf;
  }
  manifest.set("grains", static_cast<std::int64_t>(g.simulation->particles().size()))
      .set("facets_around", static_cast<std::int64_t>(g.cylinder.facets_around))
      .set("genesis_builds", builds).set("genesis_ok", g.ok).set("genesis_seconds", genesis_seconds)
      .set("initial_height", g.edge[2]).set("initial_void_ratio", g.void_ratio)
      .set("initial_relative_density", (sand.e_max - g.void_ratio) / (sand.e_max - sand.e_min))
      .set("initial_relative_density_simulated_limits",
           (sand.sim_e_max - g.void_ratio) / (sand.sim_e_max - sand.sim_e_min))
      .set("height_within_tolerance", std::fabs(g.edge[2] - height) <= height_tolerance * height);
  for (const GenesisStage& s : g.stages) manifest.set("genesis_steps_" + s.name, s.steps);
  std::fprintf(stderr, "[oedometer] genesis %s: %s; e0 = %.4f, %.0f s\n", g.ok ? "done" : "FAILED", builds.c_str(),
               g.void_ratio, genesis_seconds);
  if (!g.ok) {
    const std::string why = "genesis: " + g.stages.back().name + ": " + g.stages.back().message;
    manifest.set("status", "failed").set("exit_reason", why).set("wall_seconds", seconds())
        .set("finished_utc", utc_timestamp());
    write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
    std::fprintf(stderr, "grainlab: protocol criterion not reached: %s\n", why.c_str());
    return 4;
  }

  // ---- loading stages
  Simulation& sim = *g.simulation;
  SeriesWriter series(opt.out_dir + "/series.tsv", oedometer_series_columns());
  int shown_stage = -2;
  const OedometerResult r = run_oedometer(sim, g.cylinder, g.solid_volume, spec, [&](const OedometerState& s) {
    series.write_row(oedometer_series_row(s));
    if (!opt.progress) return;
    if (s.stage == shown_stage && std::chrono::duration<double>(Clock::now() - last).count() < 2.0) return;
    shown_stage = s.stage;
    last = Clock::now();
    std::fprintf(stderr, "[oedometer] stage %d: step %llu  sigma_top %.4g Pa  eps_a %.4g  e %.4f  K0 %.3f  R_avg %.2e  %.0f s\n",
                 s.stage + 1, static_cast<unsigned long long>(s.step), s.sigma_top, s.eps_a, s.void_ratio, s.k0,
                 s.ratio_average, seconds());
  });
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
      .set("steps", static_cast<std::int64_t>(sim.step_count())).set("wall_seconds", seconds())
      .set("peak_resident_bytes", static_cast<std::int64_t>(peak_resident_bytes()))
      .set("finished_utc", utc_timestamp());
  for (std::size_t k = 0; k < r.stages.size(); ++k) {
    const OedometerStage& s = r.stages[k];
    const std::string p = "stage" + std::to_string(k + 1) + "_";
    manifest.set(p + "target", s.target).set(p + "sigma_a", s.end.sigma_a).set(p + "eps_a", s.end.eps_a)
        .set(p + "e", s.end.void_ratio).set(p + "K0", s.end.k0).set(p + "M", s.modulus)
        .set(p + "steps", s.steps).set(p + "converged", s.converged);
  }
  write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
  if (!r.ok) {
    std::fprintf(stderr, "grainlab: protocol criterion not reached: %s\n", r.message.c_str());
    return 4;
  }
  std::fprintf(stderr, "[oedometer] finished: %zu stages, e %.4f -> %.4f, %.0f s, %s\n", r.stages.size(),
               g.void_ratio, r.stages.back().end.void_ratio, seconds(), opt.out_dir.c_str());
  return 0;
}

}  // namespace grainlab
