// The oedometer job (job.kind = "oedometer", docs/physics.md §6.2): cylinder genesis at the target height, then
// the loading stages; run directory with manifest.json, config.resolved.toml, series.tsv, stages.tsv, results.h5 and
// ParaView frames of the seated specimen and every stage's end (vtk/, oedometer.pvd).
// Resumable: a checkpoint is written as soon as the specimen is seated (so a rerun never rebuilds it), then
// periodically during loading and on SIGTERM/SIGINT (exit code 75); a stop during genesis ends without one.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <utility>

#include "protocols/driver.hpp"
#include "protocols/genesis.hpp"
#include "protocols/oedometer.hpp"
#include "protocols/record_fields.hpp"
#include "protocols/results_file.hpp"
#include "protocols/specimen.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/fields.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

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

}  // namespace

// The checkpoint records of the job, one field list each (runtime/fields.hpp).
template <>
struct Fields<SeatedSpecimen> {
  static constexpr std::uint32_t version = 1;
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("cell", x.cell...);
    v("solid_volume", x.solid_volume...);
    v("height", x.height...);
    v("void_ratio", x.void_ratio...);
    v("seconds", x.seconds...);
    v("ok", x.ok...);
    v("builds", x.builds...);
    v("stage_steps", x.stage_steps...);
  }
};
template <>
struct Fields<CylinderCell> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("bottom", x.bottom...);
    v("top", x.top...);
    v("side", x.side...);
    v("radius", x.radius...);
    v("facets_around", x.facets_around...);
  }
};
template <>
struct Fields<OedometerState> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("step", x.step...);
    v("time", x.time...);
    v("stage", x.stage...);
    v("sigma_top", x.sigma_top...);
    v("sigma_bottom", x.sigma_bottom...);
    v("sigma_a", x.sigma_a...);
    v("height", x.height...);
    v("eps_a", x.eps_a...);
    v("void_ratio", x.void_ratio...);
    v("sigma_r", x.sigma_r...);
    v("k0", x.k0...);
    v("ratio_average", x.ratio_average...);
  }
};
template <>
struct Fields<OedometerStage> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("target", x.target...);
    v("loading", x.loading...);
    v("end", x.end...);
    v("modulus", x.modulus...);
    v("steps", x.steps...);
    v("converged", x.converged...);
    v("stress_met", x.stress_met...);
    v("ratio_met", x.ratio_met...);
    v("message", x.message...);
  }
};
template <>
struct Fields<OedometerResult> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("initial", x.initial...);
    v("stages", x.stages...);
    v("ok", x.ok...);
    v("message", x.message...);
  }
};
template <>
struct Fields<ServoStageProgress> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("steps", x.steps...);
    v("max_stress_error", x.max_stress_error...);
    v("ratio_average", x.ratio_average...);
    v("stresses_converged", x.stresses_converged...);
    v("ratio_converged", x.ratio_converged...);
  }
};
template <>
struct Fields<OedometerProgressState> {
  static constexpr std::uint32_t version = 1;
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("initial_height", x.initial_height...);
    v("solid_volume", x.solid_volume...);
    v("mean_diameter", x.mean_diameter...);
    v("grain_density", x.grain_density...);
    v("result", x.result...);
    v("stage_steps", x.stage_steps...);
    v("stage_last", x.stage_last...);
    v("servo", nested(x.servo)...);
  }
};

namespace {

/// Everything the job reads from its config, validated.
struct OedometerJobInputs {
  std::uint64_t seed = 1;
  std::string sand_file;
  SandAsset sand;
  double diameter = 0.1, height = 0.03, scale = 10.0, lo = 0.0, hi = 1.0, e_guess = 0.65,
         height_tolerance = 0.03;  ///< m, -
  CylinderGenesisSpec gen;
  OedometerSpec spec;
  std::vector<MeasuredCompression> measured;
  CheckpointSettings checkpoint;
  bool hdf5 = true, vtk = true;  ///< output.hdf5 (results.h5, results.xmf), output.vtk (vtk/*.vtp, oedometer.pvd)
};

OedometerJobInputs read_inputs(ConfigReader& cfg) {
  OedometerJobInputs in;
  const auto seed = in.seed = static_cast<std::uint64_t>(cfg.integer("job.seed", 1, 0, INT64_MAX));
  in.sand = load_job_sand(cfg, in.sand_file);
  const SandAsset& sand = in.sand;

  in.diameter = cfg.number("oedometer.diameter", 0.1, Range::positive(), "m");
  in.height = cfg.number("oedometer.height", 0.03, Range::positive(), "m");
  in.scale = cfg.number("oedometer.scale", 10.0, Range::positive(), "-");
  in.lo = cfg.number("oedometer.truncate_low", sand.sampling.trunc_lo, Range::half_open(0.0, 1.0), "-");
  in.hi = cfg.number("oedometer.truncate_high", sand.sampling.trunc_hi, Range{0.0, 1.0, false, true}, "-");
  if (!(in.lo < in.hi))
    throw InputError(cfg.source() + ": key 'oedometer.truncate_low': must be smaller than oedometer.truncate_high");
  in.e_guess = cfg.number("oedometer.expected_void_ratio", 0.65, Range::positive(), "-");
  in.height_tolerance = cfg.number("oedometer.height_tolerance", 0.03, Range::positive(), "-");

  CylinderGenesisSpec& gen = in.gen;
  gen.radius = 0.5 * in.diameter;
  gen.density = sand.density;
  gen.seating_stress = cfg.number("oedometer.seating_stress", 10e3, Range::positive(), "Pa");
  gen.cloud_porosity = cfg.number("oedometer.cloud_porosity", 0.6, Range{0.0, 1.0, false, false}, "-");
  gen.overlap_ratio_limit = cfg.number("oedometer.overlap_ratio_limit", 0.25, Range::positive(), "-");
  gen.packing_friction = cfg.number("oedometer.packing_friction", 0.15, Range::non_negative(), "-");
  gen.packing_rolling_friction = cfg.number("oedometer.packing_rolling_friction", 0.5, Range::non_negative(), "-");
  gen.ratio_limit = cfg.number("oedometer.genesis_ratio_limit", 1e-4, Range::positive(), "-");
  gen.max_wall_speed = cfg.number("oedometer.genesis_max_wall_speed", 0.0, Range::non_negative(), "m/s (0: from I = 1e-3)");
  gen.servo_relaxation = cfg.number("oedometer.genesis_servo_relaxation", 0.5, Range{0.0, 1.0, false, true}, "-");
  // Read only when given: the resolved config (and with it the checkpoint fingerprint) of earlier runs stays the same.
  if (cfg.has("oedometer.genesis_servo_gain_boost_max"))
    gen.servo_gain_boost_max = cfg.number("oedometer.genesis_servo_gain_boost_max", 1.0, Range::closed(1.0, 1e4), "-");
  gen.max_steps_per_stage =
      static_cast<std::uint64_t>(cfg.integer("oedometer.genesis_max_steps_per_stage", 2000000, 1, INT64_MAX));
  gen.facets_around = static_cast<std::uint32_t>(cfg.integer("oedometer.facets_around", 0, 0, 4096));
  if (gen.facets_around != 0 && gen.facets_around < 16)
    throw InputError(cfg.source() + ": key 'oedometer.facets_around': must be 0 (automatic) or >= 16");
  gen.local_damping = cfg.number("damping.local", 0.7, Range::half_open(0.0, 1.0), "-");
  gen.seed = seed;
  gen.stress_tolerance = cfg.number("oedometer.stress_tolerance", 0.01, Range{0.0, 1.0, false, true}, "-");

  OedometerSpec& spec = in.spec;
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
  gen.ball_wall = cfg.has("contact.ball_wall") ? read_material_pair(cfg, "contact.ball_wall", "linear", wall_default)
                                               : wall_default;
  for (const std::string& f : cfg.strings("measured.files"))
    in.measured.push_back(read_measured_compression(config_relative_path(cfg, f)));
  in.checkpoint = read_checkpoint_settings(cfg);
  in.hdf5 = cfg.boolean("output.hdf5", true);
  in.vtk = cfg.boolean("output.vtk", true);
  return in;
}

/// The oedometer as the driver runs it: cylinder genesis at the target height, then the loading stages.
class OedometerJob final : public LabTest {
 public:
  explicit OedometerJob(ConfigReader& cfg) : in_(read_inputs(cfg)) {
    settings_.inputs = trajectory_fingerprint(cfg, {in_.sand_file});
    settings_.checkpoint = in_.checkpoint;
    settings_.series = field_columns(oedometer_record_fields());
    settings_.results = {in_.hdf5, "oedometer (rigid ring, fixed bottom plate, stress-controlled top plate)",
                         static_cast<std::int64_t>(in_.seed), ""};
  }
  std::string name() const override { return "oedometer"; }
  /// The grains of the first build: the ring at H0 and the expected void ratio (the height search corrects it once).
  std::size_t grains() const override {
    const double solid = kPi * in_.gen.radius * in_.gen.radius * in_.height / (1.0 + in_.e_guess);
    return sample_diameters(in_.sand.gsd, solid, in_.scale, in_.lo, in_.hi, in_.seed).size();
  }
  void describe(JsonObject& m) const override {
    set_sand_fields(m, in_.sand, in_.seed);
    m["diameter"] = in_.diameter;
    m["target_height"] = in_.height;
    m["scale"] = in_.scale;
    m["packing_friction"] = in_.gen.packing_friction;
    m["seating_stress"] = in_.gen.seating_stress;
    m["stages"] = static_cast<std::int64_t>(in_.spec.stages.size());
  }

  std::optional<Ending> start(RunContext& run, Resumed* resumed) override {
    run.status.stage = "genesis";
    if (resumed) {
      const std::string& file = resumed->file();
      seated_ = decode<SeatedSpecimen>(resumed->blob("oedometer.specimen"), file + " oedometer.specimen");
      const auto state = decode<OedometerProgressState>(resumed->blob("oedometer.state"), file + " oedometer.state");
      sim_ = std::make_unique<Simulation>(resumed->take_simulation());
      test_ = std::make_unique<OedometerTest>(*sim_, seated_.cell, in_.spec, state);
      record_seated(run, sim_->particles().size());
    } else if (auto failed = build(run)) {
      return failed;
    }
    run.status.stage = "loading";
    sample_ = [this, &run](const OedometerState& s) {
      run.series->write_row(field_row(s, oedometer_record_fields()));
      last_ = s;
      if (s.stage == shown_stage_) return;
      shown_stage_ = s.stage;  // a line at every new stage, others on the driver's schedule
      run.status.step = s.step;
      run.status.progress = progress(run).fraction;
      run.reporter.report(run.status);
      run.reporter.print(progress(run).line);
    };
    return std::nullopt;
  }
  bool begin(RunContext& run) override {
    run.series->write_row(field_row(test_->result().initial, oedometer_record_fields()));
    if (in_.vtk) write_vtk_frame(run.options.out_dir, oedometer_frame_stem(-1), *sim_);
    return true;  // the seated specimen: a rerun resumes here instead of rebuilding it
  }
  Simulation& simulation() override { return *sim_; }
  bool finished() const override { return test_->finished(); }
  void step(RunContext& run) override {
    const std::size_t ended = test_->stage();
    test_->step(sample_);
    // the frame of a stage that ended at this step (a function of the stage alone, so a resumed run writes the same)
    if (in_.vtk && test_->stage() > ended)
      write_vtk_frame(run.options.out_dir, oedometer_frame_stem(static_cast<int>(ended)), *sim_);
  }
  CheckpointBlobs state() const override {
    return {{"oedometer.specimen", encode(seated_)}, {"oedometer.state", encode(test_->state())}};
  }
  Progress progress(const RunContext& run) const override {
    const OedometerState& s = last_;
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "stage %d: step %llu  sigma_top %.4g Pa  eps_a %.4g  e %.4f  K0 %.3f  R_avg %.2e  %.0f s",
                  s.stage + 1, static_cast<unsigned long long>(s.step), s.sigma_top, s.eps_a, s.void_ratio, s.k0,
                  s.ratio_average, run.seconds());
    const double stages = static_cast<double>(in_.spec.stages.size());
    return {std::min(1.0, static_cast<double>(test_->stage()) / stages), buf};
  }
  Ending finish(RunContext& run) override;

 private:
  std::optional<Ending> build(RunContext& run);
  void record_seated(RunContext& run, std::size_t grains) const;

  OedometerJobInputs in_;
  SeatedSpecimen seated_;
  std::unique_ptr<Simulation> sim_;
  std::unique_ptr<OedometerTest> test_;
  OedometerSample sample_;
  OedometerState last_;
  int shown_stage_ = -2;
};

void OedometerJob::record_seated(RunContext& run, std::size_t grains) const {
  const SandAsset& sand = in_.sand;
  const SeatedSpecimen& seated = seated_;
  run.manifest["grains"] = static_cast<std::int64_t>(grains);
  run.manifest["facets_around"] = static_cast<std::int64_t>(seated.cell.facets_around);
  run.manifest["genesis_builds"] = seated.builds;
  run.manifest["genesis_ok"] = seated.ok;
  run.manifest["genesis_seconds"] = seated.seconds;
  run.manifest["initial_height"] = seated.height;
  run.manifest["initial_void_ratio"] = seated.void_ratio;
  run.manifest["initial_relative_density"] = (sand.e_max - seated.void_ratio) / (sand.e_max - sand.e_min);
  run.manifest["initial_relative_density_simulated_limits"] =
      (sand.sim_e_max - seated.void_ratio) / (sand.sim_e_max - sand.sim_e_min);
  run.manifest["height_within_tolerance"] = std::fabs(seated.height - in_.height) <= in_.height_tolerance * in_.height;
  for (const auto& [name, steps] : seated.stage_steps) run.manifest["genesis_steps_" + name] = steps;
}

/// Genesis: fill the ring so that the seated height is about H0 (one bounded correction, docs/physics.md §6.2).
std::optional<Ending> OedometerJob::build(RunContext& run) {
  const OedometerJobInputs& in = in_;
  const GrainSampler sampler = [&in](double solid) {
    return sample_diameters(in.sand.gsd, solid, in.scale, in.lo, in.hi, in.seed);
  };
  CylinderHeightSearch search =
      build_cylinder_specimen_at_height(in.gen, in.height, in.e_guess, in.height_tolerance, sampler,
                                        genesis_progress_reporter(run.reporter, run.started));
  GenesisResult& g = search.specimen;
  seated_.cell = g.cylinder;
  seated_.solid_volume = g.solid_volume;
  seated_.height = g.edge[2];
  seated_.void_ratio = g.void_ratio;
  seated_.seconds = run.seconds();
  seated_.ok = g.ok;
  for (std::size_t b = 0; b < search.heights.size(); ++b) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s%zu grains: H %.5g m", b ? "; " : "", search.grains[b], search.heights[b]);
    seated_.builds += buf;
  }
  for (const GenesisStage& st : g.stages) seated_.stage_steps.emplace_back(st.name, st.steps);
  record_seated(run, g.simulation->particles().size());
  std::fprintf(stderr, "[oedometer] genesis %s: %s; e0 = %.4f, %.0f s\n", g.ok ? "done" : "FAILED",
               seated_.builds.c_str(), g.void_ratio, seated_.seconds);
  if (!g.ok) return Ending::not_reached("genesis: " + g.stages.back().name + ": " + g.stages.back().message);
  sim_ = std::move(g.simulation);
  test_ = std::make_unique<OedometerTest>(*sim_, seated_.cell, seated_.solid_volume, in.spec);
  return std::nullopt;
}

Ending OedometerJob::finish(RunContext& run) {
  const Simulation& sim = *sim_;
  const OedometerResult& r = test_->result();
  write_oedometer_outputs(run.options.out_dir, sim, r, in_.measured, in_.hdf5 ? &run.results_file() : nullptr, in_.vtk);
  const Diagnostics d = compute_diagnostics(sim);
  double m_load = 0.0, m_unload = 0.0;  // last loading and first unloading modulus (the summary's stiffnesses)
  for (std::size_t k = 0; k < r.stages.size(); ++k) {
    if (r.stages[k].loading)
      m_load = r.stages[k].modulus;
    else if (m_unload == 0.0)
      m_unload = r.stages[k].modulus;
  }
  run.manifest["stages_completed"] = static_cast<std::int64_t>(r.ok ? r.stages.size() : r.stages.size() - 1);
  run.manifest["final_sigma_a"] = r.stages.empty() ? 0.0 : r.stages.back().end.sigma_a;
  run.manifest["final_eps_a"] = r.stages.empty() ? 0.0 : r.stages.back().end.eps_a;
  run.manifest["final_void_ratio"] = r.stages.empty() ? 0.0 : r.stages.back().end.void_ratio;
  run.manifest["last_loading_modulus"] = m_load;
  run.manifest["first_unloading_modulus"] = m_unload;
  run.manifest["Z"] = d.coordination;
  run.manifest["Z_mechanical"] = d.mechanical_coordination;
  run.manifest["steps"] = static_cast<std::int64_t>(sim.step_count());
  for (std::size_t k = 0; k < r.stages.size(); ++k) {
    const OedometerStage& s = r.stages[k];
    const std::string p = "stage" + std::to_string(k + 1) + "_";
    run.manifest[p + "target"] = s.target;
    run.manifest[p + "sigma_a"] = s.end.sigma_a;
    run.manifest[p + "eps_a"] = s.end.eps_a;
    run.manifest[p + "e"] = s.end.void_ratio;
    run.manifest[p + "K0"] = s.end.k0;
    run.manifest[p + "M"] = s.modulus;
    run.manifest[p + "steps"] = s.steps;
    run.manifest[p + "converged"] = s.converged;
  }
  if (!r.ok) return Ending::not_reached(r.message);
  char line[512];
  std::snprintf(line, sizeof line, "[oedometer] finished: %zu stages, e %.4f -> %.4f, %.0f s, %s", r.stages.size(),
                seated_.void_ratio, r.stages.back().end.void_ratio, run.seconds(), run.options.out_dir.c_str());
  Ending e = Ending::finished(r.message);
  e.line = line;
  return e;
}

}  // namespace

std::unique_ptr<LabTest> make_oedometer_job(ConfigReader& cfg) { return std::make_unique<OedometerJob>(cfg); }

}  // namespace grainlab
