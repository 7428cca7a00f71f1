#include <cmath>
#include <cstdio>

#include "protocols/job.hpp"
#include "protocols/job_common.hpp"
#include "protocols/specimen.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/diagnostics.hpp"

namespace grainlab {

/// Reports a genesis build's progress (stage, criterion, R_avg) on the job's reporter.
GenesisProgress genesis_progress_reporter(ProgressReporter& reporter, JobClock::time_point t0) {
  return [&reporter, t0](const std::string& stage, std::uint64_t steps, double err, double ratio) {
    // A build keeps no checkpoint: a stop request ends it here (the job then exits with code 75).
    if (stop_requested())
      throw StopRequested("stop signal (SIGTERM/SIGINT) during genesis stage " + stage + " at step " +
                          std::to_string(steps) + "; no checkpoint of a build in progress, a rerun restarts it");
    if (!reporter.due()) return;
    JobStatus st;
    st.stage = "genesis " + stage;
    st.progress = NAN;  // a build's length is not known in advance
    st.step = steps;
    reporter.report(st);
    char buf[160];
    std::snprintf(buf, sizeof buf, "genesis %s: step %llu  criterion %.3g  R_avg %.2e  %s elapsed", stage.c_str(),
                  static_cast<unsigned long long>(steps), err, ratio, format_duration(seconds_since(t0)).c_str());
    reporter.print(buf);
  };
}

InteriorVoidRatio record_specimen(JsonObject& manifest, const SpecimenBuild& b, const SandAsset& sand) {
  const GenesisResult& r = b.specimen;
  const InteriorVoidRatio interior = interior_void_ratio(r);
  const double dr_lab = (sand.e_max - r.void_ratio) / (sand.e_max - sand.e_min);
  const double dr_sim = (sand.sim_e_max - r.void_ratio) / (sand.sim_e_max - sand.sim_e_min);
  manifest.set("packing_friction", b.packing_friction)
      .set("void_ratio", r.void_ratio)
      .set("relative_density", dr_lab)
      .set("relative_density_lab_limits", dr_lab)
      .set("relative_density_simulated_limits", dr_sim)
      .set("mean_stress", r.mean_stress)
      .set("sigma_xx", r.wall_stress[0]).set("sigma_yy", r.wall_stress[1]).set("sigma_zz", r.wall_stress[2])
      .set("edge_x", r.edge[0]).set("edge_y", r.edge[1]).set("edge_z", r.edge[2])
      .set("max_overlap_ratio_rearrangement", r.max_overlap_ratio)
      .set("void_ratio_sphere", interior.void_ratio).set("sphere_radius", interior.radius)
      .set("sphere_grains", static_cast<std::int64_t>(interior.grains)).set("sphere_Z", interior.coordination);
  if (b.target_mode) {
    std::string tried;
    for (const auto& [mu, e] : b.tried) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%s%.4f:%.4f", tried.empty() ? "" : "; ", mu, e);
      tried += buf;
    }
    manifest.set("target_hit", b.target_hit).set("target_search_mu_pack_to_e", tried)
        .set("target_builds", static_cast<std::int64_t>(b.tried.size()));
  }
  for (const GenesisStage& s : r.stages) manifest.set("steps_" + s.name, s.steps);
  return interior;
}

int run_genesis_job(ConfigReader& cfg, const JobOptions& opt) {
  // ---- read and validate everything first
  const CubeGenesisInputs in = read_cube_genesis_inputs(cfg, 300e3);
  cfg.reject_unknown_keys();
  if (opt.check_only) return 0;
  require_job_memory("genesis", in.spec.diameters.size(), opt);
  if (report_if_finished(opt.out_dir, cfg)) return 0;

  write_resolved_config(cfg, opt.out_dir);
  JsonObject manifest = start_manifest("genesis", cfg, opt);
  manifest.set("sand", in.sand.name).set("gsd_assumed", in.sand.gsd.assumed)
      .set("seed", static_cast<std::int64_t>(in.spec.seed))
      .set("grains", static_cast<std::int64_t>(in.spec.diameters.size()))
      .set("packing_friction", in.spec.packing_friction);
  if (in.target_mode) manifest.set("target_void_ratio", in.target.target).set("target_tolerance", in.target.tolerance);
  write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
  const auto t0 = JobClock::now();
  ProgressReporter reporter("genesis", opt.progress);
  reporter.set_status_file(opt.out_dir + "/status.json");
  JobStatus status;
  status.stage = "genesis";
  reporter.report(status);
  SpecimenBuild b;
  try {
    b = build_specimen(in, genesis_progress_reporter(reporter, t0));
  } catch (const StopRequested& e) {
    manifest.set("status", "interrupted").set("exit_reason", e.what()).set("wall_seconds", seconds_since(t0))
        .set("interrupted_utc", utc_timestamp());
    write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
    status.state = "interrupted";
    status.last_error = e.what();
    reporter.report(status);
    std::fprintf(stderr, "[genesis] interrupted: %s (exit code %d)\n", e.what(), kExitInterrupted);
    return kExitInterrupted;
  } catch (const std::exception& e) {
    record_failure(opt.out_dir, manifest, reporter, status, e, seconds_since(t0));
    throw;
  }
  for (const auto& [mu, e] : b.tried)
    std::fprintf(stderr, "[genesis] target e = %.3f: mu_pack %.4f gives e = %.4f\n", in.target.target, mu, e);
  const std::string fingerprint = specimen_fingerprint(in);
  write_specimen(opt.out_dir + "/specimen.h5", b, in);
  const Diagnostics d = compute_diagnostics(*b.specimen.simulation);
  const InteriorVoidRatio interior = record_specimen(manifest, b, in.sand);
  manifest.set("status", b.ok() ? "finished" : "failed")
      .set("exit_reason", b.ok() ? std::string("every stage met its criterion") : b.failure())
      .set("specimen_file", opt.out_dir + "/specimen.h5").set("specimen_fingerprint", fingerprint)
      .set("Z", d.coordination).set("Z_mechanical", d.mechanical_coordination)
      .set("contacts_per_particle", d.contacts_per_particle).set("ratio_average", d.ratio_average)
      .set("state_hash", hex64(b.specimen.simulation->state_hash()))
      .set("wall_seconds", seconds_since(t0)).set("finished_utc", utc_timestamp());
  write_file_atomically(opt.out_dir + "/manifest.json", manifest.str());
  status.state = b.ok() ? "finished" : "failed";
  status.progress = 1.0;
  status.last_error = b.ok() ? "" : b.failure();
  reporter.report(status);
  std::fprintf(stderr, "[genesis] %s: e = %.4f (walls; measurement sphere of %u grains: %.4f), p = %.4g Pa, %zu grains, "
               "Z = %.2f, %s\n", b.ok() ? "finished" : "FAILED", b.specimen.void_ratio, interior.grains,
               interior.void_ratio, b.specimen.mean_stress, in.spec.diameters.size(), d.coordination,
               opt.out_dir.c_str());
  if (!b.ok()) std::fprintf(stderr, "grainlab: protocol criterion not reached: %s\n", b.failure().c_str());
  return b.ok() ? 0 : 4;
}

}  // namespace grainlab
