#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "grainlab/build_info.hpp"
#include "protocols/genesis.hpp"
#include "protocols/job.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

namespace fs = std::filesystem;

int run_genesis_job(ConfigReader& cfg, const JobOptions& opt) {
  using Clock = std::chrono::steady_clock;
  // ---- read and validate everything first
  const auto seed = static_cast<std::uint64_t>(cfg.integer("job.seed", 1, 0, INT64_MAX));
  std::string sand_file = cfg.string("sand.file", "cuxhaven_sand.toml");
  if (fs::path(sand_file).is_relative() && !cfg.base_directory().empty())
    sand_file = (fs::path(cfg.base_directory()) / sand_file).string();
  const SandAsset sand = load_sand_asset(sand_file);
  CubeGenesisSpec spec;
  const double final_edge = cfg.number("genesis.final_edge", 5e-3, Range::positive(), "m");
  const double expected_e = cfg.number("genesis.expected_void_ratio", 0.6, Range::positive(), "-");
  const double scale = cfg.number("genesis.scale", 1.0, Range::positive(), "-");
  const double lo = cfg.number("genesis.truncate_low", sand.sampling.trunc_lo, Range::half_open(0.0, 1.0), "-");
  const double hi = cfg.number("genesis.truncate_high", sand.sampling.trunc_hi, Range{0.0, 1.0, false, true}, "-");
  if (!(lo < hi)) throw InputError(cfg.source() + ": key 'genesis.truncate_low': must be smaller than genesis.truncate_high");
  spec.density = sand.density;
  spec.cloud_porosity = cfg.number("genesis.cloud_porosity", 0.6, Range{0.0, 1.0, false, false}, "-");
  spec.overlap_ratio_limit = cfg.number("genesis.overlap_ratio_limit", 0.25, Range::positive(), "-");
  spec.packing_friction = cfg.number("genesis.packing_friction", 0.10, Range::non_negative(), "-");
  spec.packing_rolling_friction = cfg.number("genesis.packing_rolling_friction", 0.5, Range::non_negative(), "-");
  spec.confining_stress = cfg.number("genesis.confining_stress", 300e3, Range::positive(), "Pa");
  spec.stress_tolerance = cfg.number("genesis.stress_tolerance", 0.01, Range{0.0, 1.0, false, true}, "-");
  spec.ratio_limit = cfg.number("genesis.ratio_limit", 1e-4, Range::positive(), "-");
  spec.max_wall_speed = cfg.number("genesis.max_wall_speed", 0.0, Range::non_negative(), "m/s (0: from I = 1e-3)");
  spec.local_damping = cfg.number("damping.local", 0.7, Range::half_open(0.0, 1.0), "-");
  spec.max_steps_per_stage =
      static_cast<std::uint64_t>(cfg.integer("genesis.max_steps_per_stage", 2000000, 1, INT64_MAX));
  spec.seed = seed;
  const bool target_mode = cfg.has("genesis.target_void_ratio");
  VoidRatioTarget target;
  if (target_mode) {
    target.target = cfg.number("genesis.target_void_ratio", 0.55, Range::positive(), "-");
    target.tolerance = cfg.number("genesis.target_tolerance", 0.01, Range::positive(), "-");
    target.friction_low = cfg.number("genesis.target_friction_low", 0.0, Range::non_negative(), "-");
    target.friction_high = cfg.number("genesis.target_friction_high", 0.5, Range::positive(), "-");
    target.max_builds = static_cast<int>(cfg.integer("genesis.target_max_builds", 8, 1, 100));
    if (!(target.friction_low < target.friction_high))
      throw InputError(cfg.source() + ": key 'genesis.target_friction_low': must be smaller than genesis.target_friction_high");
  }
  // Test contact set: the sand's calibrated set unless given; walls frictionless, E*_w 700 MPa (Q11).
  spec.ball_ball = cfg.has("contact.ball_ball") ? read_material_pair(cfg, "contact.ball_ball", "rrlinear") : sand.ball_ball;
  MaterialPair wall_default;
  wall_default.emod = 700e6;
  wall_default.kratio = 5.0;
  spec.ball_wall = cfg.has("contact.ball_wall") ? read_material_pair(cfg, "contact.ball_wall", "linear") : wall_default;
  cfg.reject_unknown_keys();

  const double solid = solid_volume_at_void_ratio(final_edge * final_edge * final_edge, expected_e);
  spec.diameters = sample_diameters(sand.gsd, solid, scale, lo, hi, seed);

  fs::create_directories(opt.out_dir);
  {
    std::ostringstream s;
    s << "# resolved configuration of this run (defaults included), SI units\n" << cfg.resolved() << "\n";
    write_file_atomically(opt.out_dir + "/config.resolved.toml", s.str());
  }
  JsonObject manifest;
  manifest.set("status", "running").set("job", "genesis").set("version", build_info::version)
      .set("config", cfg.source()).set("sand", sand.name).set("gsd_assumed", sand.gsd.assumed)
      .set("seed", static_cast<std::int64_t>(seed)).set("threads", static_cast<std::int64_t>(opt.threads))
      .set("grains", static_cast<std::int64_t>(spec.diameters.size()))
      .set("packing_friction", spec.packing_friction).set("units", "SI")
      .set("sign_convention", "compression positive for stresses and strains").set("started_utc", utc_timestamp());
  write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
  const auto t0 = Clock::now();
  auto last = Clock::now();
  const GenesisProgress progress = [&](const std::string& stage, std::uint64_t steps, double err, double ratio) {
    if (!opt.progress || std::chrono::duration<double>(Clock::now() - last).count() < 2.0) return;
    last = Clock::now();
    std::fprintf(stderr, "[genesis] %s: step %llu  criterion %.3g  R_avg %.2e  %.0f s\n", stage.c_str(),
                 static_cast<unsigned long long>(steps), err, ratio,
                 std::chrono::duration<double>(Clock::now() - t0).count());
  };
  GenesisResult r;
  bool target_hit = true;
  if (target_mode) {
    VoidRatioSearch search = build_cube_specimen_at_void_ratio(spec, target, [&](const std::string& stage,
                                                                                 std::uint64_t steps, double err,
                                                                                 double ratio) {
      progress(stage, steps, err, ratio);
    });
    std::string tried;
    for (const auto& [mu, e] : search.tried) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%s%.4f:%.4f", tried.empty() ? "" : "; ", mu, e);
      tried += buf;
      std::fprintf(stderr, "[genesis] target e = %.3f: mu_pack %.4f gives e = %.4f\n", target.target, mu, e);
    }
    manifest.set("target_void_ratio", target.target).set("target_tolerance", target.tolerance)
        .set("target_hit", search.hit).set("target_search_mu_pack_to_e", tried)
        .set("target_builds", static_cast<std::int64_t>(search.tried.size()));
    r = std::move(search.specimen);
    target_hit = search.hit;
    for (const auto& [mu, e] : search.tried)
      if (std::fabs(e - r.void_ratio) == 0.0) manifest.set("packing_friction", mu);
  } else {
    r = build_cube_specimen(spec, progress);
  }
  const Diagnostics d = compute_diagnostics(*r.simulation);
  const double dr_lab = (sand.e_max - r.void_ratio) / (sand.e_max - sand.e_min);
  const double dr_sim = (sand.sim_e_max - r.void_ratio) / (sand.sim_e_max - sand.sim_e_min);
  const bool ok = r.ok && target_hit;
  manifest.set("status", ok ? "finished" : "failed")
      .set("exit_reason", !r.ok ? r.stages.back().message
                                : (target_hit ? std::string("every stage met its criterion")
                                              : std::string("target void ratio not reached within the builds allowed")))
      .set("void_ratio", r.void_ratio).set("relative_density", dr_lab).set("relative_density_lab_limits", dr_lab)
      .set("relative_density_simulated_limits", dr_sim).set("mean_stress", r.mean_stress)
      .set("sigma_xx", r.wall_stress[0]).set("sigma_yy", r.wall_stress[1]).set("sigma_zz", r.wall_stress[2])
      .set("edge_x", r.edge[0]).set("edge_y", r.edge[1]).set("edge_z", r.edge[2])
      .set("Z", d.coordination).set("Z_mechanical", d.mechanical_coordination)
      .set("contacts_per_particle", d.contacts_per_particle).set("ratio_average", d.ratio_average)
      .set("max_overlap_ratio_rearrangement", r.max_overlap_ratio)
      .set("wall_seconds", std::chrono::duration<double>(Clock::now() - t0).count())
      .set("finished_utc", utc_timestamp());
  for (const GenesisStage& s : r.stages) manifest.set("steps_" + s.name, s.steps);
  write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
  std::fprintf(stderr, "[genesis] %s: e = %.4f, p = %.4g Pa, %zu grains, Z = %.2f, %s\n", ok ? "finished" : "FAILED",
               r.void_ratio, r.mean_stress, spec.diameters.size(), d.coordination, opt.out_dir.c_str());
  return ok ? 0 : 3;
}

}  // namespace grainlab
