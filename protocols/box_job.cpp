#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "protocols/driver.hpp"
#include "protocols/record_fields.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/errors.hpp"
#include "runtime/fields.hpp"
#include "runtime/health.hpp"
#include "runtime/packing_io.hpp"
#include "runtime/run_directory.hpp"
#include "runtime/servo.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

namespace {

namespace fs = std::filesystem;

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
    for (const MaterialPair& m : *table) write_value(w, m);
  write_value<BoolAs::int32>(w, st);
  return w.bytes();
}

/// What one row of the box job's series.tsv is made of: the simulation, its diagnostics, the wall stresses.
struct BoxRecord {
  const Simulation& sim;
  Diagnostics d;
  double stress[3];  ///< σ_xx, σ_yy, σ_zz on the walls, Pa
  double volume;     ///< of the box, m³
};

const std::vector<RecordColumn<BoxRecord>>& box_record_fields() {
  using R = BoxRecord;
  static const std::vector<RecordColumn<R>> fields{
      {"step", "-", [](const R& r) { return static_cast<double>(r.sim.step_count()); }},
      {"time", "s", [](const R& r) { return r.sim.time(); }},
      {"timestep", "s", [](const R& r) { return r.sim.timestep(); }},
      {"kinetic_energy", "J", [](const R& r) { return r.d.kinetic_energy; }},
      {"Z", "-", [](const R& r) { return r.d.coordination; }},
      {"Z_walls", "-", [](const R& r) { return r.d.coordination_with_walls; }},
      {"Z_mechanical", "-", [](const R& r) { return r.d.mechanical_coordination; }},
      {"contacts_per_particle", "-", [](const R& r) { return r.d.contacts_per_particle; }},
      {"ratio_average", "-", [](const R& r) { return r.d.ratio_average; }},
      {"ratio_pfc4", "-", [](const R& r) { return r.d.ratio_pfc4; }},
      {"max_overlap_ratio", "-", [](const R& r) { return r.d.max_overlap_ratio; }},
      {"mean_overlap_ratio", "-", [](const R& r) { return r.d.mean_overlap_ratio; }},
      {"sigma_xx", "Pa", [](const R& r) { return r.stress[0]; }},
      {"sigma_yy", "Pa", [](const R& r) { return r.stress[1]; }},
      {"sigma_zz", "Pa", [](const R& r) { return r.stress[2]; }},
      {"void_ratio", "-", [](const R& r) { return void_ratio(r.volume, r.d.solid_volume); }}};
  return fields;
}

/// The dense-box job (bench/README.md): a packing in a box of six planar walls with a prescribed inward speed,
/// run for job.steps steps; the steps after job.warmup_steps are timed (the throughput of the manifest).
class BoxJob final : public LabTest {
 public:
  explicit BoxJob(ConfigReader& cfg) {
    steps_ = static_cast<std::uint64_t>(cfg.integer("job.steps", 4500, 1, 1000000000000));
    warmup_ = static_cast<std::uint64_t>(cfg.integer("job.warmup_steps", 500, 0, 1000000000000));
    if (warmup_ >= steps_)
      throw InputError(cfg.source() +
                       ": key 'job.warmup_steps': must be smaller than job.steps = " + std::to_string(steps_));
    packing_file_ = cfg.string("packing.file", "");
    if (packing_file_.empty())
      throw InputError(cfg.source() +
                       ": key 'packing.file' is required (text packing '# N L' then 'x y z r' lines, m)");
    packing_file_ = config_relative_path(cfg, packing_file_);
    density_ = cfg.number("packing.density", 2650.0, Range::positive(), "kg/m^3");
    wall_speed_ = cfg.number("box.wall_speed", 0.0, Range{}, "m/s (inward positive)");
    materials_.ball_ball = {read_material_pair(cfg, "contact.ball_ball", "rrlinear")};
    materials_.ball_wall = {read_material_pair(cfg, "contact.ball_wall", "linear")};
    series_interval_ = static_cast<std::uint64_t>(cfg.integer("output.series_interval", 100, 1, 1000000000));
    settings_.checkpoint = read_checkpoint_settings(cfg, 0.0);
    settings_.health = read_health_settings(cfg);
    settings_.progress_interval = cfg.number("output.progress_interval", 2.0, Range::positive(), "s");
    settings_.series = field_columns(box_record_fields());
    packing_ = read_packing_text(packing_file_);
    double mean_radius = 0.0;
    for (double r : packing_.radii) mean_radius += r;
    mean_radius /= static_cast<double>(packing_.radii.size());
    simulation_settings_ = read_simulation_settings(cfg, mean_radius);
    const SimulationSettings& settings = simulation_settings_;
    n_particles_ = static_cast<double>(packing_.radii.size());
    // What fixes the trajectory of a box run: job.steps, output.* and health.* may differ.
    settings_.inputs = box_inputs_fingerprint(packing_, density_, wall_speed_, materials_, settings);
  }
  std::string name() const override { return "box"; }
  std::size_t grains() const override { return packing_.radii.size(); }
  void describe(JsonObject& m) const override {
    m["packing_file"] = packing_file_;
    m["particles"] = static_cast<std::int64_t>(packing_.radii.size());
  }
  void check_resumable(const Checkpoint& c, const std::string& file) const override {
    if (c.simulation.step_count() > steps_)
      throw InputError(file + ": checkpoint at step " + std::to_string(c.simulation.step_count()) +
                       " is beyond job.steps = " + std::to_string(steps_));
  }

  std::optional<Ending> start(RunContext& run, Resumed* resumed) override {
    if (resumed) {
      sim_ = std::make_unique<Simulation>(resumed->take_simulation());
    } else {
      ParticleStore store;
      for (std::size_t k = 0; k < packing_.radii.size(); ++k)
        store.add(packing_.centres[k], packing_.radii[k], density_);
      sim_ = std::make_unique<Simulation>(std::move(store), materials_, simulation_settings_);
      const double L = packing_.box_edge;
      const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
      for (const Vec3& a : axes) {
        sim_->add_plane(Vec3{}, a, wall_speed_ * a);   // lower face, normal into the box
        sim_->add_plane(L * a, -a, -wall_speed_ * a);  // upper face
      }
    }
    packing_ = Packing{};  // the simulation holds the spheres now
    run.status.stage = "box";
    timed_from_ = std::max(warmup_, sim_->step_count());  // a resumed run times what it runs
    t_timed_ = run.started;
    return std::nullopt;
  }
  Simulation& simulation() override { return *sim_; }
  bool finished() const override { return sim_->step_count() >= steps_; }
  void step(RunContext&) override {
    const std::uint64_t s = sim_->step_count();
    if (s == timed_from_) t_timed_ = JobClock::now();
    if ((s + 1) % series_interval_ == 0 || s + 1 == steps_) sim_->request_contact_records();  // read after the step
    sim_->step();
  }
  Trigger record_trigger() const override { return Trigger::periodic(series_interval_); }
  void record(RunContext& run) override {
    const Simulation& sim = *sim_;
    const BoxWalls box;
    const double lx = box_dimension(sim, box, 0), ly = box_dimension(sim, box, 1), lz = box_dimension(sim, box, 2);
    const BoxRecord r{sim,
                      compute_diagnostics(sim),
                      {box_stress(sim, box, 0), box_stress(sim, box, 1), box_stress(sim, box, 2)},
                      lx * ly * lz};
    run.series->write_row(field_row(r, box_record_fields()));
  }
  CheckpointBlobs state() const override { return {{"box.stage", "box"}}; }
  Progress progress(const RunContext&) const override {
    const std::uint64_t s = sim_->step_count();
    const double fraction = static_cast<double>(s) / static_cast<double>(steps_);
    char buf[96];
    std::snprintf(buf, sizeof buf, "step %llu/%llu (%.1f %%) of %.0f particles", static_cast<unsigned long long>(s),
                  static_cast<unsigned long long>(steps_), 100.0 * fraction, n_particles_);
    return {fraction, buf};
  }
  Ending finish(RunContext& run) override {
    const Simulation& sim = *sim_;
    const double timed_seconds = seconds_since(t_timed_);
    const Diagnostics d = compute_diagnostics(sim);
    const double timed_steps = static_cast<double>(steps_ - std::min(steps_, timed_from_));
    run.manifest["steps"] = static_cast<std::int64_t>(sim.step_count());
    run.manifest["warmup_steps"] = static_cast<std::int64_t>(warmup_);
    run.manifest["simulated_time"] = sim.time();
    run.manifest["timestep"] = sim.timestep();
    run.manifest["neighbor_rebuilds"] = static_cast<std::int64_t>(sim.rebuild_count());
    run.manifest["neighbor_pairs_per_particle"] = static_cast<double>(sim.ball_contacts().size()) / n_particles_;
    run.manifest["timed_seconds"] = timed_seconds;
    run.manifest["particle_steps_per_second"] = n_particles_ * timed_steps / timed_seconds;
    run.manifest["final_Z"] = d.coordination;
    run.manifest["final_contacts_per_particle"] = d.contacts_per_particle;
    run.manifest["final_kinetic_energy"] = d.kinetic_energy;
    char line[512];
    std::snprintf(line, sizeof line, "[box] finished: %llu steps, %.3g particle-steps/s, Z = %.3f, run directory %s",
                  static_cast<unsigned long long>(sim.step_count()), n_particles_ * timed_steps / timed_seconds,
                  d.coordination, run.options.out_dir.c_str());
    Ending e = Ending::finished("completed the requested steps");
    e.line = line;
    return e;
  }

 private:
  std::uint64_t steps_ = 0, warmup_ = 0, series_interval_ = 100, timed_from_ = 0;
  std::string packing_file_;
  double density_ = 0.0, wall_speed_ = 0.0, n_particles_ = 0.0;
  MaterialTable materials_;
  Packing packing_;
  SimulationSettings simulation_settings_;
  std::unique_ptr<Simulation> sim_;
  JobClock::time_point t_timed_;
};

}  // namespace

std::unique_ptr<LabTest> make_box_job(ConfigReader& cfg) { return std::make_unique<BoxJob>(cfg); }

}  // namespace grainlab
