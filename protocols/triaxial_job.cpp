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

#include "protocols/driver.hpp"
#include "protocols/record_fields.hpp"
#include "protocols/specimen.hpp"
#include "protocols/triaxial.hpp"
#include "protocols/triaxial_outputs.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"
#include "runtime/fields.hpp"
#include "runtime/servo.hpp"

namespace grainlab {

// The shearing state of a checkpoint (runtime/fields.hpp).
template <>
struct Fields<TriaxialState> {
  static constexpr std::uint32_t version = 2;
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("initial_edge", x.initial_edge...);
    v("solid_volume", x.solid_volume...);
    v("next_record_strain", x.next_record_strain...);
    v("last_record_eps_a", x.last_record_eps_a...);
    v("last_record_eps_x", x.last_record_eps_x...);
    v("last_record_time", x.last_record_time...);
    v("initial_q", x.initial_q...);
    v("last_record_q", x.last_record_q...);
    v("last_record_eps_v", x.last_record_eps_v...);
    v("has_record", stored_as<int>(x.has_record)...);
    v("servo_x", nested(x.servo_x)...);
    v("servo_y", nested(x.servo_y)...);
  }
};

// What fixes the shearing (with the specimen and the contact sets): the shear fingerprint walks it.
template <>
struct Fields<TriaxialSpec> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("confining_stress", x.confining_stress...);
    v("intermediate_stress", x.intermediate_stress...);
    v("b_value", x.b_value...);
    v("axial_strain_rate", x.axial_strain_rate...);
    v("max_axial_strain", x.max_axial_strain...);
    v("record_strain_increment", x.record_strain_increment...);
    v("lateral_servo", x.lateral_servo...);
  }
};

namespace {

namespace fs = std::filesystem;

struct TriaxialJobInputs {
  CubeGenesisInputs genesis;
  MaterialPair test_ball_ball, test_ball_wall;  ///< the contact set this run shears with
  std::string specimen_file;   ///< use this specimen instead of building one
  SpecimenOrigin origin;       ///< seed and grain count of the specimen this run shears (the file's, if given)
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
  in.outputs.vtk = cfg.boolean("output.vtk", true);
  in.health = read_health_settings(cfg);
  in.progress_interval = cfg.number("output.progress_interval", 5.0, Range::positive(), "s");
  in.checkpoint = read_checkpoint_settings(cfg);
  if (!in.specimen_file.empty() && !fs::is_regular_file(in.specimen_file))
    throw InputError(cfg.source() + ": key 'specimen.file': no such file '" + in.specimen_file + "'");
  in.origin = in.specimen_file.empty() ? SpecimenOrigin{in.genesis.spec.seed, in.genesis.spec.diameters}
                                       : read_specimen_origin(in.specimen_file);
  return in;
}

/// Everything that fixes the shearing trajectory: a checkpoint resumes only a run with the same.
std::string shear_fingerprint(const std::string& specimen_fp, const TriaxialSpec& s, const MaterialPair& bb,
                              const MaterialPair& bw) {
  BlobWriter w;
  w.put_string(specimen_fp);
  write_value(w, bb);
  write_value(w, bw);
  write_value<BoolAs::int32>(w, s);
  return hex64(fnv1a64(w.bytes().data(), w.bytes().size()));
}

std::string encode_records(const std::vector<TriaxialRecord>& records) {
  BlobWriter w;
  const auto& fields = triaxial_record_fields();
  w.put(static_cast<std::uint64_t>(fields.size())).put(static_cast<std::uint64_t>(records.size()));
  for (const TriaxialRecord& r : records)
    for (const auto& f : fields) w.put(r.*f.member);
  return w.bytes();
}

std::vector<TriaxialRecord> decode_records(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " triaxial.records");
  const auto& fields = triaxial_record_fields();
  if (r.get<std::uint64_t>() != fields.size()) throw InputError(file + ": triaxial records of another layout");
  std::vector<TriaxialRecord> out(r.get<std::uint64_t>());
  for (TriaxialRecord& rec : out)
    for (const auto& f : fields) rec.*f.member = r.get<double>();
  return out;
}

/// Copy the run's specimen into the cache atomically (runs sharing the cache may publish it at once).
void publish_to_cache(const std::string& specimen_path, const std::string& cache_path) {
  fs::create_directories(fs::path(cache_path).parent_path());
  copy_file_atomically(specimen_path, cache_path);
}

/// The triaxial test as the driver runs it: specimen, this run's contact set, shearing.
class TriaxialJob final : public LabTest {
 public:
  explicit TriaxialJob(ConfigReader& cfg) : in_(read_inputs(cfg)) {
    specimen_fp_ = specimen_fingerprint(in_.genesis);
    // d50 and ρ of the grains fix the loading rate and the inertial number (docs/physics.md §6.4).
    d50_ = sample_gradation(in_.origin.diameters).d50;  // of the grains sheared, built or given
    density_ = in_.genesis.spec.density;
    TriaxialSpec& s = in_.spec;
    if (!(s.axial_strain_rate > 0.0))
      s.axial_strain_rate = strain_rate_for_inertial_number(in_.inertial_number, s.confining_stress, density_, d50_);
    // before v_max = 0 (auto) is resolved
    const std::string inputs = shear_fingerprint(specimen_fp_, s, in_.test_ball_ball, in_.test_ball_wall);
    settings_ = {inputs, in_.checkpoint, in_.health, in_.progress_interval, field_columns(triaxial_record_fields()),
                 {}};
    settings_.results = {in_.outputs.hdf5,
                         "triaxial (cubical cell, strain-controlled axial walls, servo-controlled lateral walls)",
                         static_cast<std::int64_t>(in_.origin.seed), ""};
  }
  std::string name() const override { return "triaxial"; }
  std::size_t grains() const override { return in_.origin.diameters.size(); }
  void describe(JsonObject& m) const override {
    const TriaxialSpec& s = in_.spec;
    set_sand_fields(m, in_.genesis.sand, in_.origin.seed);
    m["grains"] = static_cast<std::int64_t>(in_.origin.diameters.size());
    if (!in_.specimen_file.empty()) m["specimen_file"] = in_.specimen_file;
    m["d50"] = d50_;
    m["confining_stress"] = s.confining_stress;
    m["b_value"] = s.b_value;
    m["intermediate_stress"] = s.intermediate_stress;
    m["axial_strain_rate"] = s.axial_strain_rate;
    m["target_inertial_number"] = in_.inertial_number;
    m["max_axial_strain"] = s.max_axial_strain;
  }

  std::optional<Ending> start(RunContext& run, Resumed* resumed) override {
    run.status.stage = "specimen";
    std::string source;
    SpecimenBuild specimen = obtain_specimen(run, source);
    preparation_seconds_ = run.seconds();
    record_specimen(run.manifest, specimen, in_.genesis.sand);
    run.manifest["specimen_source"] = source;
    run.manifest["specimen_fingerprint"] = specimen_fp_;
    run.manifest["preparation_seconds"] = preparation_seconds_;
    if (!specimen.ok()) return Ending::not_reached("specimen genesis: " + specimen.failure());
    if (!resumed)
      if (auto failed = install_test_contacts(run, specimen)) return failed;
    TriaxialSpec& spec = in_.spec;
    if (!(spec.lateral_servo.max_speed > 0.0))
      spec.lateral_servo.max_speed = in_.servo_speed_factor * 0.5 * spec.axial_strain_rate * specimen.specimen.edge[2];
    if (resumed) {
      const std::string& file = resumed->file();
      records_ = decode_records(resumed->blob("triaxial.records"), file);
      const auto state = decode<TriaxialState>(resumed->blob("triaxial.state"), file + " triaxial.state");
      sim_ = std::make_unique<Simulation>(resumed->take_simulation());
      test_ = std::make_unique<TriaxialTest>(*sim_, spec, d50_, density_, state);
    } else {
      sim_ = std::move(specimen.specimen.simulation);
      test_ = std::make_unique<TriaxialTest>(*sim_, spec, d50_, density_);
    }
    run.manifest["axial_wall_speed"] = test_->axial_wall_speed();
    run.manifest["lateral_servo_max_speed"] = spec.lateral_servo.max_speed;
    run.manifest["timestep"] = sim_->timestep();
    run.status.stage = "shear";
    return std::nullopt;
  }
  bool begin(RunContext& run) override {
    if (records_.empty()) record(run);
    return false;
  }
  Simulation& simulation() override { return *sim_; }
  bool finished() const override { return test_->finished(); }
  void step(RunContext&) override { test_->step(); }
  Trigger record_trigger() const override {
    return Trigger::when([this] { return test_->record_due(); });
  }
  void record(RunContext& run) override {
    records_.push_back(test_->record());
    run.series->write_row(field_row(records_.back(), triaxial_record_fields()));
    if (in_.outputs.vtk) write_triaxial_frame_if_due(run.options.out_dir, *sim_, records_);
  }
  CheckpointBlobs state() const override {
    return {{"triaxial.state", encode(test_->state())}, {"triaxial.records", encode_records(records_)}};
  }
  Progress progress(const RunContext&) const override {
    const TriaxialSpec& spec = in_.spec;
    const double eps = test_->axial_strain();
    char buf[160];
    std::snprintf(buf, sizeof buf, "shear: eps_a %.2f %% of %.0f %%  q %.1f kPa  eps_v %.2f %%", 100.0 * eps,
                  100.0 * spec.max_axial_strain, records_.back().q / 1e3, 100.0 * records_.back().eps_v);
    return {std::min(1.0, std::max(0.0, eps / spec.max_axial_strain)), buf};
  }
  Ending finish(RunContext& run) override;

 private:
  SpecimenBuild obtain_specimen(RunContext& run, std::string& source) const;
  std::optional<Ending> install_test_contacts(RunContext& run, SpecimenBuild& specimen) const;

  TriaxialJobInputs in_;
  std::string specimen_fp_;
  double d50_ = 0.0, density_ = 0.0, preparation_seconds_ = 0.0;
  std::unique_ptr<Simulation> sim_;
  std::unique_ptr<TriaxialTest> test_;
  std::vector<TriaxialRecord> records_;
};

/// The specimen: a given file, an earlier attempt of this run, the cache, or built (then kept and shared).
SpecimenBuild TriaxialJob::obtain_specimen(RunContext& run, std::string& source) const {
  const std::string run_specimen = run.path("specimen.h5");
  const std::string cache_path = in_.cache_dir.empty() ? "" : in_.cache_dir + "/specimen-" + specimen_fp_ + ".h5";
  if (!in_.specimen_file.empty()) {
    source = in_.specimen_file;
    return read_specimen(in_.specimen_file);
  }
  if (fs::is_regular_file(run_specimen)) {
    source = run_specimen + " (earlier attempt of this run)";
    return read_specimen(run_specimen, specimen_fp_);
  }
  if (!cache_path.empty() && fs::is_regular_file(cache_path)) {
    source = cache_path + " (cache)";
    return read_specimen(cache_path, specimen_fp_);
  }
  run.reporter.print("building the specimen: " + std::to_string(in_.genesis.spec.diameters.size()) +
                     " grains, p0 = " + std::to_string(static_cast<long>(in_.genesis.spec.confining_stress)) + " Pa");
  SpecimenBuild specimen = build_specimen(in_.genesis, genesis_progress_reporter(run.reporter, run.started));
  source = "built by this run";
  for (const auto& [mu, e] : specimen.tried) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "genesis: mu_pack %.4f gives e = %.4f", mu, e);
    run.reporter.print(buf);
  }
  if (specimen.ok()) {
    write_specimen(run_specimen, specimen, in_.genesis);
    if (!cache_path.empty()) publish_to_cache(run_specimen, cache_path);
  }
  return specimen;
}

/// This run's contact set on a specimen built with another one (a shared or given specimen): install it and
/// re-equilibrate at σ3.
std::optional<Ending> TriaxialJob::install_test_contacts(RunContext& run, SpecimenBuild& specimen) const {
  Simulation& ss = *specimen.specimen.simulation;
  const MaterialTable& m = ss.materials();
  if (m.ball_ball.size() == 1 && m.ball_wall.size() == 1 &&
      first_difference(m.ball_ball[0], in_.test_ball_ball).empty() &&
      first_difference(m.ball_wall[0], in_.test_ball_wall).empty())
    return std::nullopt;
  MaterialTable test = m;
  test.ball_ball = {in_.test_ball_ball};
  test.ball_wall = {in_.test_ball_wall};
  ss.set_materials(test);
  ServoSettings servo;
  double mean_radius = 0.0;
  for (double r : ss.particles().radius) mean_radius += r / ss.particles().size();
  const double p0 = in_.spec.confining_stress;
  servo.max_speed = quasi_static_servo_speed(in_.genesis.spec, mean_radius, specimen.specimen.edge[2], p0);
  std::vector<PlanarServo> servos = make_box_servos(ss, BoxWalls{}, {p0, p0, p0}, servo);
  ServoStageCriteria criteria;
  criteria.stress_tolerance = in_.genesis.spec.stress_tolerance;
  criteria.ratio_limit = in_.genesis.spec.ratio_limit;
  criteria.max_steps = in_.genesis.spec.max_steps_per_stage;
  run.reporter.print("installing this run's contact set on the specimen and re-equilibrating at sigma3");
  const ServoStageReport r = run_servo_stage(ss, servos, criteria);
  for (const PlanarServo& sv : servos) sv.stop(ss);
  run.manifest["reequilibration_steps"] = static_cast<std::int64_t>(r.last.steps);
  if (!r.converged()) return Ending::not_reached("re-equilibration with this run's contact set: " + r.message);
  return std::nullopt;
}

Ending TriaxialJob::finish(RunContext& run) {
  Simulation& sim = *sim_;
  if (records_.back().eps_a < test_->axial_strain()) record(run);
  const double shear_seconds = run.loop_seconds();
  const TriaxialSummary sum = summarize_triaxial(records_, in_.critical_from, in_.dilatancy_window);
  std::vector<MeasuredCurve> measured;
  for (const std::string& f : in_.measured) measured.push_back(read_measured_curve(f));
  const TriaxialOutputReport out = write_triaxial_outputs(
      run.options.out_dir, sim, records_, sum, measured, in_.outputs, in_.outputs.hdf5 ? &run.results_file() : nullptr);
  const Diagnostics d = compute_diagnostics(sim);
  const auto shear_steps = static_cast<double>(sim.step_count() - run.loop_first_step);
  run.manifest["e0"] = sum.e0;
  run.manifest["peak_q"] = sum.peak_q;
  run.manifest["peak_axial_strain"] = sum.peak_axial_strain;
  run.manifest["phi_peak_deg"] = sum.phi_peak_deg;
  run.manifest["phi_cs_deg"] = sum.phi_cs_deg;
  run.manifest["dilatancy_angle_deg"] = sum.dilatancy_angle_deg;
  run.manifest["e50_pa"] = sum.e50;
  run.manifest["initial_poisson_ratio"] = sum.initial_poisson_ratio;
  run.manifest["eps_v_at_10_percent"] = sum.eps_v_at_10;
  run.manifest["max_contraction"] = sum.max_contraction;
  run.manifest["contraction_to_dilation_axial_strain"] = sum.contraction_to_dilation_strain;
  run.manifest["critical_state_dilatancy_deg"] = sum.critical_state_dilatancy_deg;
  run.manifest["e_cs"] = sum.e_cs;
  run.manifest["p_cs"] = sum.p_cs;
  run.manifest["e_cs_sphere"] = sum.e_cs_sphere;
  run.manifest["p_cs_sphere"] = sum.p_cs_sphere;
  run.manifest["e0_sphere"] = records_.front().void_ratio_sphere;
  run.manifest["final_void_ratio"] = sum.final_void_ratio;
  run.manifest["inertial_number"] = sum.mean_inertial_number;
  run.manifest["max_inertial_number"] = sum.max_inertial_number;
  run.manifest["max_lateral_stress_error"] = sum.max_lateral_stress_error;
  run.manifest["final_Z"] = d.coordination;
  run.manifest["final_Z_mechanical"] = d.mechanical_coordination;
  run.manifest["steps"] = static_cast<std::int64_t>(sim.step_count());
  run.manifest["shear_steps"] = static_cast<std::int64_t>(shear_steps);
  run.manifest["shear_seconds"] = shear_seconds;
  run.manifest["particle_steps_per_second"] = static_cast<double>(sim.particles().size()) * shear_steps / shear_seconds;
  run.manifest["records"] = static_cast<std::int64_t>(records_.size());
  for (std::size_t k = 0; k < out.misfits.size(); ++k) {
    run.manifest["misfit_q_" + measured[k].name] = out.misfits[k].q_nrmse;
    run.manifest["misfit_eps_v_" + measured[k].name] = out.misfits[k].eps_v_nrmse;
  }
  char line[640];
  std::snprintf(line, sizeof line,
               "[triaxial] finished: e0 %.3f  peak q %.1f kPa at eps_a %.1f %%  phi_peak %.1f deg  "
               "phi_cs %.1f deg  psi_max %.1f deg  I %.1e  prep %s  shear %s  -> %s",
               sum.e0, sum.peak_q / 1e3, 100.0 * sum.peak_axial_strain, sum.phi_peak_deg, sum.phi_cs_deg,
               sum.dilatancy_angle_deg, sum.mean_inertial_number, format_duration(preparation_seconds_).c_str(),
               format_duration(shear_seconds).c_str(), run.options.out_dir.c_str());
  Ending e = Ending::finished("reached the maximum axial strain");
  e.line = line;
  return e;
}

}  // namespace

std::unique_ptr<LabTest> make_triaxial_job(ConfigReader& cfg) { return std::make_unique<TriaxialJob>(cfg); }

}  // namespace grainlab
