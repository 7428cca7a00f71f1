/// The simple shear job (job.kind = "simple_shear"): specimen preparation in the stacked-ring cell
/// (protocols/simple_shear.hpp) → laminar shear to the target strain with full records → summary, series,
/// outputs (protocols/simple_shear_outputs.hpp). Resumable: a checkpoint is written as soon as the specimen is
/// consolidated (so a rerun never prepares it again), then periodically while shearing and on SIGTERM/SIGINT
/// (exit code 75); a stop during the preparation ends without one.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <type_traits>

#include "protocols/job.hpp"
#include "protocols/job_common.hpp"
#include "protocols/simple_shear.hpp"
#include "protocols/simple_shear_outputs.hpp"
#include "protocols/specimen.hpp"
#include "runtime/checkpoint.hpp"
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
  CheckpointSettings checkpoint;  ///< of the shear stage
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
  in.sand = load_job_sand(cfg, in.sand_file);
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
  g.ball_ball = cfg.has("contact.ball_ball") ? read_material_pair(cfg, "contact.ball_ball", "rrlinear", in.sand.ball_ball) : in.sand.ball_ball;
  read_compaction_contact(cfg, "shear", g.ball_ball, g.packing_friction, g.packing_rolling_friction);
  g.ball_ring = wall_pair(cfg, "ring", 1.5e9, 0.1);
  g.ball_cap = wall_pair(cfg, "cap", 1.5e9, 0.42);
  g.diameters = sample_diameters(in.sand.gsd, ring_cell_solid_volume(c, in.cloud_void_ratio), in.scale, in.truncate_low,
                                 in.truncate_high, g.seed);

  SimpleShearSpec& s = in.shear;
  s.vertical_stress = g.vertical_stress;
  s.vertical_control = vertical_control_from_name(cfg.string("shear.vertical_control", "stress", {"stress", "height"}),
                                                  cfg.source() + ": key 'shear.vertical_control'");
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
  in.checkpoint = read_checkpoint_settings(cfg);
  if (s.sphere_radius > 0.5 * c.height)
    throw InputError(cfg.source() + ": key 'shear.sphere_radius' (" + std::to_string(s.sphere_radius) +
                     " m): must be at most half of shear.height (" + std::to_string(0.5 * c.height) + " m)");
  return in;
}

std::string stage_line(const RingStage& s) {
  return s.name + ": " + (s.converged ? "converged" : "FAILED") + " after " + std::to_string(s.steps) + " steps (" +
         s.message + ")";
}

/// What the job keeps of the preparation: the cell the shear needs and the record the manifest shows (a resumed
/// run has the checkpoint, not the RingSpecimen).
struct PreparedSpecimen {
  ShearCell cell;
  std::string stages;  ///< the preparation stages, one line each, "; " between
  double seconds = 0.0, void_ratio = 0.0, height = 0.0, radius = 0.0;  ///< s, -, m, m
  double vertical_stress = 0.0, radial_stress = 0.0;                   ///< Pa
  std::uint64_t shear_start_step = 0;  ///< step count when shearing started
};

void put_vec3(BlobWriter& w, const Vec3& v) { w.put(v.x).put(v.y).put(v.z); }
Vec3 get_vec3(BlobReader& r) {
  Vec3 v;
  v.x = r.get<double>();
  v.y = r.get<double>();
  v.z = r.get<double>();
  return v;
}

void put_vec3s(BlobWriter& w, const std::vector<Vec3>& v) {
  w.put(static_cast<std::uint64_t>(v.size()));
  for (const Vec3& x : v) put_vec3(w, x);
}
std::vector<Vec3> get_vec3s(BlobReader& r) {
  std::vector<Vec3> v(r.get<std::uint64_t>());
  for (Vec3& x : v) x = get_vec3(r);
  return v;
}

void put_grains(BlobWriter& w, const GrainState& g) {
  put_vec3s(w, g.position);
  put_vec3s(w, g.velocity);
  w.put(static_cast<std::uint64_t>(g.radius.size()));
  for (double r : g.radius) w.put(r);
}
GrainState get_grains(BlobReader& r) {
  GrainState g;
  g.position = get_vec3s(r);
  g.velocity = get_vec3s(r);
  g.radius.resize(r.get<std::uint64_t>());
  for (double& x : g.radius) x = r.get<double>();
  return g;
}

std::string encode_specimen(const PreparedSpecimen& p) {
  BlobWriter w;
  w.put(std::uint32_t{1});
  w.put(static_cast<std::uint64_t>(p.cell.rings.size()));
  for (std::uint32_t ring : p.cell.rings) w.put(ring);
  w.put(p.cell.bottom).put(p.cell.top).put(p.cell.radius).put(p.cell.stack_height).put(p.cell.ring_height)
      .put(p.cell.headroom);
  w.put_string(p.stages).put(p.seconds).put(p.void_ratio).put(p.height).put(p.radius).put(p.vertical_stress)
      .put(p.radial_stress).put(p.shear_start_step);
  return w.bytes();
}

PreparedSpecimen decode_specimen(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " simple_shear.specimen");
  if (r.get<std::uint32_t>() != 1)
    throw InputError(file + ": unknown simple shear specimen record (written by another grainlab)");
  PreparedSpecimen p;
  p.cell.rings.resize(r.get<std::uint64_t>());
  for (std::uint32_t& ring : p.cell.rings) ring = r.get<std::uint32_t>();
  p.cell.bottom = r.get<std::uint32_t>();
  p.cell.top = r.get<std::uint32_t>();
  for (double* v : {&p.cell.radius, &p.cell.stack_height, &p.cell.ring_height, &p.cell.headroom}) *v = r.get<double>();
  p.stages = r.get_string();
  for (double* v : {&p.seconds, &p.void_ratio, &p.height, &p.radius, &p.vertical_stress, &p.radial_stress})
    *v = r.get<double>();
  p.shear_start_step = r.get<std::uint64_t>();
  return p;
}

/// Layout versions of the shear stage's checkpoint records (a checkpoint of another version is refused, naming both).
constexpr std::uint32_t kShearStateVersion = 2;   // 2: σ_v0 of the shear start (constant-height mode)
constexpr std::uint32_t kShearRecordsVersion = 2;  // 2: σ_v change, interior and sphere void ratios

void check_version(std::uint32_t found, std::uint32_t expected, const std::string& file, const char* what) {
  if (found != expected)
    throw InputError(file + ": simple shear " + what + " of format version " + std::to_string(found) +
                     "; this grainlab reads version " + std::to_string(expected) +
                     " (the checkpoint was written by another grainlab: rerun in a fresh output directory)");
}

std::string encode_state(const SimpleShearState& s) {
  BlobWriter w;
  w.put(kShearStateVersion);
  w.put(s.radius).put(s.x0_bottom).put(s.next_record).put(s.next_full).put(s.last_gamma).put(s.last_time);
  w.put_bool(s.have_previous);
  put_grains(w, s.previous);
  put_grains(w, s.initial);
  w.put_string(encode_servo_state(s.cap));
  w.put(s.sigma_v0);
  return w.bytes();
}

SimpleShearState decode_state(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " simple_shear.state");
  check_version(r.get<std::uint32_t>(), kShearStateVersion, file, "state");
  SimpleShearState s;
  s.radius = r.get<double>();
  s.x0_bottom = r.get<double>();
  s.next_record = r.get<double>();
  s.next_full = r.get<std::uint64_t>();
  s.last_gamma = r.get<double>();
  s.last_time = r.get<double>();
  s.have_previous = r.get_bool();
  s.previous = get_grains(r);
  s.initial = get_grains(r);
  s.cap = decode_servo_state(r.get_string(), file + " simple shear cap servo");
  s.sigma_v0 = r.get<double>();
  return s;
}

// A record is a plain block of doubles (ShearRecord has no other member): stored as such, with its length as the
// layout check.
static_assert(std::is_trivially_copyable<ShearRecord>::value && sizeof(ShearRecord) % sizeof(double) == 0,
              "ShearRecord must stay a block of doubles (checkpoint layout)");
constexpr std::size_t kRecordDoubles = sizeof(ShearRecord) / sizeof(double);

std::string encode_records(const std::vector<ShearRecord>& records) {
  BlobWriter w;
  w.put(kShearRecordsVersion).put(static_cast<std::uint64_t>(kRecordDoubles)).put(static_cast<std::uint64_t>(records.size()));
  for (const ShearRecord& rec : records) {
    double v[kRecordDoubles];
    std::memcpy(v, &rec, sizeof rec);
    for (double x : v) w.put(x);
  }
  return w.bytes();
}

std::vector<ShearRecord> decode_records(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " simple_shear.records");
  // version 1 had no version field and began with the record length (a uint64 of 45): read as version 1
  const std::uint32_t version = r.get<std::uint32_t>();
  check_version(version > 16 ? 1 : version, kShearRecordsVersion, file, "records");
  if (r.get<std::uint64_t>() != kRecordDoubles) throw InputError(file + ": simple shear records of another layout");
  std::vector<ShearRecord> out(r.get<std::uint64_t>());
  for (ShearRecord& rec : out) {
    double v[kRecordDoubles];
    for (double& x : v) x = r.get<double>();
    std::memcpy(&rec, v, sizeof rec);
  }
  return out;
}

std::string encode_snapshots(const std::vector<ShearSnapshot>& snapshots) {
  BlobWriter w;
  w.put(std::uint32_t{1}).put(static_cast<std::uint64_t>(snapshots.size()));
  for (const ShearSnapshot& s : snapshots) {
    w.put(s.gamma).put(s.time);
    put_grains(w, s.grains);
    w.put(static_cast<std::uint64_t>(s.contacts.ball_ball.size()));
    for (const BallContact& c : s.contacts.ball_ball) {
      w.put(c.grain1).put(c.grain2);
      put_vec3(w, c.point);
      put_vec3(w, c.normal);
      put_vec3(w, c.force);
      w.put(c.overlap);
    }
    w.put(static_cast<std::uint64_t>(s.contacts.ball_wall.size()));
    for (const WallContact& c : s.contacts.ball_wall) {
      w.put(c.grain).put(c.wall);
      w.put_bool(c.mesh);
      put_vec3(w, c.point);
      put_vec3(w, c.force);
      w.put(c.overlap);
    }
  }
  return w.bytes();
}

std::vector<ShearSnapshot> decode_snapshots(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " simple_shear.snapshots");
  if (r.get<std::uint32_t>() != 1) throw InputError(file + ": simple shear full records of another layout");
  std::vector<ShearSnapshot> out(r.get<std::uint64_t>());
  for (ShearSnapshot& s : out) {
    s.gamma = r.get<double>();
    s.time = r.get<double>();
    s.grains = get_grains(r);
    s.contacts.ball_ball.resize(r.get<std::uint64_t>());
    for (BallContact& c : s.contacts.ball_ball) {
      c.grain1 = r.get<std::uint32_t>();
      c.grain2 = r.get<std::uint32_t>();
      c.point = get_vec3(r);
      c.normal = get_vec3(r);
      c.force = get_vec3(r);
      c.overlap = r.get<double>();
    }
    s.contacts.ball_wall.resize(r.get<std::uint64_t>());
    for (WallContact& c : s.contacts.ball_wall) {
      c.grain = r.get<std::uint32_t>();
      c.wall = r.get<std::uint32_t>();
      c.mesh = r.get_bool();
      c.point = get_vec3(r);
      c.force = get_vec3(r);
      c.overlap = r.get<double>();
    }
  }
  return out;
}

std::string encode_pvd(const std::vector<vtk::PvdEntry>& entries) {
  BlobWriter w;
  w.put(static_cast<std::uint64_t>(entries.size()));
  for (const vtk::PvdEntry& e : entries) w.put(e.time).put_string(e.file).put(e.part);
  return w.bytes();
}

std::vector<vtk::PvdEntry> decode_pvd(const std::string& bytes, const std::string& file) {
  BlobReader r(bytes, file + " simple_shear.pvd");
  std::vector<vtk::PvdEntry> out(r.get<std::uint64_t>());
  for (vtk::PvdEntry& e : out) {
    e.time = r.get<double>();
    e.file = r.get_string();
    e.part = r.get<int>();
  }
  return out;
}

}  // namespace

int run_simple_shear_job(ConfigReader& cfg, const JobOptions& opt) {
  ShearJobInputs in = read_inputs(cfg);
  cfg.reject_unknown_keys();
  if (opt.check_only) return 0;  // `grainlab run --check`: every input read and valid, nothing written
  require_job_memory("simple_shear", in.genesis.diameters.size(), opt);
  if (report_if_finished(opt.out_dir, cfg)) return 0;
  // An unfinished run directory with a checkpoint resumes from it (validated before anything is written).
  JobCheckpoint checkpoint("simple_shear", opt.out_dir, in.checkpoint, trajectory_fingerprint(cfg, {in.sand_file}));
  std::unique_ptr<Checkpoint> resumed = checkpoint.read_previous(cfg.source());
  const double d50 = sample_gradation(in.genesis.diameters).d50;
  const double density = in.genesis.density;
  write_resolved_config(cfg, opt.out_dir);
  JsonObject manifest = start_manifest("simple_shear", cfg, opt);
  manifest.set("sand", in.sand.name).set("gsd_assumed", in.sand.gsd.assumed)
      .set("seed", static_cast<std::int64_t>(in.genesis.seed))
      .set("grains", static_cast<std::int64_t>(in.genesis.diameters.size())).set("d50", d50).set("scale", in.scale)
      .set("truncate_low", in.truncate_low).set("rings", static_cast<std::int64_t>(in.genesis.cell.rings))
      .set("cell_radius", in.genesis.cell.radius).set("cell_height", in.genesis.cell.height)
      .set("vertical_stress", in.shear.vertical_stress).set("max_shear_strain", in.shear.max_shear_strain)
      .set("vertical_control", vertical_control_name(in.shear.vertical_control));
  auto write_manifest = [&]() { write_file_atomically(opt.out_dir + "/manifest.json", manifest.str()); };
  write_manifest();
  const auto t0 = JobClock::now();
  ProgressReporter reporter("simple_shear", opt.progress, in.progress_interval);
  reporter.set_status_file(opt.out_dir + "/status.json");
  JobStatus status;
  status.stage = "specimen";
  reporter.report(status);
  const std::string series_path = opt.out_dir + "/series.tsv";
  try {
    PreparedSpecimen prepared;
    std::unique_ptr<Simulation> sim_owner;
    SimpleShearSpec& spec = in.shear;
    const auto& fields = shear_record_fields();
    std::vector<SeriesColumn> columns;
    for (const ShearRecordField& f : fields) columns.push_back({f.name, f.unit});
    std::unique_ptr<SimpleShearTest> test_owner;
    std::unique_ptr<SeriesWriter> series;
    std::vector<ShearRecord> records;
    std::vector<ShearSnapshot> snapshots;
    std::vector<vtk::PvdEntry> pvd;
    HealthMonitor health(in.health, "simple_shear");
    auto shear_speeds = [&]() {  // from the consolidated height: the same on a resumed run
      if (!(spec.shear_velocity > 0.0))
        spec.shear_velocity = shear_velocity_for_inertial_number(in.inertial_number, spec.vertical_stress, density,
                                                                 d50, prepared.height);
      spec.cap_servo.max_speed = in.servo_speed_factor * spec.shear_velocity;
    };
    auto record_prepared = [&]() {
      manifest.set("preparation_stages", prepared.stages).set("preparation_seconds", prepared.seconds)
          .set("consolidated_void_ratio", prepared.void_ratio).set("consolidated_height", prepared.height)
          .set("consolidated_radius", prepared.radius).set("consolidated_vertical_stress", prepared.vertical_stress)
          .set("consolidated_radial_stress", prepared.radial_stress);
    };
    const bool resuming = static_cast<bool>(resumed);
    if (resuming) {
      const std::string& file = checkpoint.path();
      prepared = decode_specimen(checkpoint.blob(*resumed, "simple_shear.specimen"), file);
      const SimpleShearState state = decode_state(checkpoint.blob(*resumed, "simple_shear.state"), file);
      records = decode_records(checkpoint.blob(*resumed, "simple_shear.records"), file);
      snapshots = decode_snapshots(checkpoint.blob(*resumed, "simple_shear.snapshots"), file);
      pvd = decode_pvd(checkpoint.blob(*resumed, "simple_shear.pvd"), file);
      health.set_previous_kinetic_energy(
          BlobReader(checkpoint.blob(*resumed, "health.previous_kinetic_energy"), file).get<double>());
      if (records.empty()) throw InputError(file + ": simple shear checkpoint without records");
      truncate_to_cursor(series_path, checkpoint.blob(*resumed, "simple_shear.series_bytes"), file);
      sim_owner = std::make_unique<Simulation>(std::move(resumed->simulation));
      resumed.reset();
      shear_speeds();
      test_owner = std::make_unique<SimpleShearTest>(*sim_owner, prepared.cell, spec, d50, density, state);
      series = std::make_unique<SeriesWriter>(SeriesWriter::append(series_path, columns.size()));
      record_prepared();
      manifest.set("resumed_from_step", static_cast<std::int64_t>(sim_owner->step_count()));
      reporter.print("resuming shearing at step " + std::to_string(sim_owner->step_count()) + " from " + file);
    } else {
      reporter.print("preparing the specimen: " + std::to_string(in.genesis.diameters.size()) + " grains in " +
                     std::to_string(in.genesis.cell.rings) + " rings");
      RingSpecimen sp = build_ring_specimen(in.genesis, genesis_progress_reporter(reporter, t0));
      prepared.cell = sp.cell;
      prepared.seconds = seconds_since(t0);
      for (const RingStage& st : sp.stages) {
        prepared.stages += (prepared.stages.empty() ? "" : "; ") + stage_line(st);
        reporter.print(stage_line(st));
      }
      prepared.void_ratio = sp.void_ratio;
      prepared.height = sp.height;
      prepared.radius = sp.radius;
      prepared.vertical_stress = sp.vertical_stress;
      prepared.radial_stress = sp.radial_stress;
      record_prepared();
      if (!sp.ok) {
        manifest.set("status", "failed").set("exit_reason", "specimen preparation: " + sp.stages.back().message)
            .set("wall_seconds", seconds_since(t0));
        write_manifest();
        status.state = "failed";
        status.last_error = sp.stages.back().message;
        reporter.report(status);
        std::fprintf(stderr, "[simple_shear] specimen preparation did not meet its criteria: %s\n",
                     sp.stages.back().message.c_str());
        return 4;
      }
      sim_owner = std::move(sp.simulation);
      prepared.shear_start_step = sim_owner->step_count();
      shear_speeds();
      test_owner = std::make_unique<SimpleShearTest>(*sim_owner, prepared.cell, spec, d50, density);
      series = std::make_unique<SeriesWriter>(series_path, columns);
    }
    Simulation& sim = *sim_owner;
    SimpleShearTest& test = *test_owner;
    manifest.set("shear_velocity", spec.shear_velocity).set("target_inertial_number", in.inertial_number)
        .set("timestep", sim.timestep()).set("sphere_radius", spec.sphere_radius);
    write_manifest();

    auto write_record = [&]() {
      records.push_back(test.record());
      std::vector<double> row;
      for (const ShearRecordField& f : fields) row.push_back(f.get(records.back()));
      series->write_row(row);
    };
    auto full_record = [&]() {
      snapshots.push_back(test.full_record());
      if (in.outputs.vtk) write_shear_frame(opt.out_dir, sim, snapshots.back(), static_cast<int>(snapshots.size() - 1), pvd);
    };
    auto save_checkpoint = [&]() {
      health.check(sim, false);  // never store a state that fails the checks
      CheckpointBlobs b;
      b["simple_shear.specimen"] = encode_specimen(prepared);
      b["simple_shear.state"] = encode_state(test.state());
      b["simple_shear.records"] = encode_records(records);
      b["simple_shear.snapshots"] = encode_snapshots(snapshots);
      b["simple_shear.pvd"] = encode_pvd(pvd);
      b["simple_shear.series_bytes"] = file_cursor(series_path);
      b["health.previous_kinetic_energy"] = BlobWriter().put(health.previous_kinetic_energy()).bytes();
      checkpoint.write(sim, b);
    };
    if (!resuming) {
      write_record();
      if (test.full_record_due()) full_record();
      save_checkpoint();  // the consolidated specimen: a rerun resumes here instead of preparing it again
    }
    status.stage = "shear";
    const auto t_shear = JobClock::now();
    const std::uint64_t first_step = sim.step_count();
    const double gamma_at_start = test.shear_strain();
    bool out_of_time = false;
    while (!test.finished()) {
      if (in.wall_time_limit > 0.0 && sim.step_count() % 100 == 0 && seconds_since(t_shear) > in.wall_time_limit) {
        out_of_time = true;
        save_checkpoint();  // before the closing record: a rerun continues the shear from here
        break;
      }
      test.step();
      health.after_step(sim);
      const bool full = test.full_record_due();
      if (test.record_due() || full) write_record();
      if (full) full_record();
      const CheckpointDue due = checkpoint.due(sim.step_count());
      if (due != CheckpointDue::no) save_checkpoint();
      if (due == CheckpointDue::write_and_stop) {
        status.progress = std::min(1.0, std::max(0.0, test.shear_strain() / spec.max_shear_strain));
        return checkpoint.stop(sim, manifest, reporter, status, seconds_since(t0));
      }
      if (reporter.due()) {
        const double g = test.shear_strain(), el = seconds_since(t_shear);
        const double left = time_left_seconds(g, gamma_at_start, spec.max_shear_strain, el);
        status.step = sim.step_count();
        status.progress = std::min(1.0, std::max(0.0, g / spec.max_shear_strain));
        reporter.report(status);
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
    const ShearSummary sum = summarize_simple_shear(records, spec.vertical_stress, spec.vertical_control);
    const std::vector<std::string> files =
        write_simple_shear_outputs(opt.out_dir, test, records, snapshots, sum, d50, in.outputs, manifest.str());
    char reason[160];
    std::snprintf(reason, sizeof reason, "output.wall_time_limit (%.0f s) reached at gamma = %.4f before shear.max_shear_strain; outputs written up to there",
                  in.wall_time_limit, test.shear_strain());
    manifest.set("status", out_of_time ? "incomplete" : "finished")
        .set("exit_reason", out_of_time ? std::string(reason) : std::string("reached the maximum shear strain"))
        .set("final_gamma", test.shear_strain())
        .set("e0", sum.e0).set("final_void_ratio", sum.final_void_ratio)
        .set("e0_interior", sum.e0_interior).set("final_void_ratio_interior", sum.final_void_ratio_interior)
        .set("e0_sphere", sum.e0_sphere).set("final_void_ratio_sphere", sum.final_void_ratio_sphere)
        .set("sigma_v0", sum.sigma_v0).set("final_sigma_v", sum.final_sigma_v).set("min_sigma_v", sum.min_sigma_v)
        .set("max_sigma_v", sum.max_sigma_v).set("max_sigma_v_drop", sum.max_sigma_v_drop)
        .set("peak_stress_ratio", sum.peak_stress_ratio).set("peak_gamma", sum.peak_gamma)
        .set("Z0", sum.Z0).set("Z_final", sum.Z_final).set("inertial_number", sum.mean_inertial_number)
        .set("max_inertial_number", sum.max_inertial_number).set("max_sigma_v_error", sum.max_sigma_v_error)
        .set("max_grains_outside", [&] {
          double m = 0.0;
          for (const ShearRecord& r : records) m = std::max(m, r.grains_outside);
          return static_cast<std::int64_t>(m);
        }())
        .set("steps", static_cast<std::int64_t>(sim.step_count()))
        .set("shear_steps", static_cast<std::int64_t>(sim.step_count() - prepared.shear_start_step))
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
    status.state = out_of_time ? "incomplete" : "finished";
    status.step = sim.step_count();
    status.progress = std::min(1.0, std::max(0.0, test.shear_strain() / spec.max_shear_strain));
    reporter.report(status);
    if (!out_of_time) checkpoint.remove();  // the finished run does not need it
    std::fprintf(stderr, "[simple_shear] finished: %zu grains  e0 %.3f (interior %.3f, sphere %.3f)  e_end %.3f (%.3f, %.3f)  "
                         "sigma_v %.1f -> %.1f kPa  max tau/sigma_v %.3f at gamma %.1f %%  I %.1e  prep %s  shear %s  -> %s\n",
                 in.genesis.diameters.size(), sum.e0, sum.e0_interior, sum.e0_sphere, sum.final_void_ratio,
                 sum.final_void_ratio_interior, sum.final_void_ratio_sphere, sum.sigma_v0 / 1e3, sum.final_sigma_v / 1e3,
                 sum.peak_stress_ratio,
                 100.0 * sum.peak_gamma, sum.mean_inertial_number, format_duration(prepared.seconds).c_str(),
                 format_duration(shear_seconds).c_str(), opt.out_dir.c_str());
    if (out_of_time) {
      std::fprintf(stderr, "[simple_shear] %s\n", reason);
      return 4;
    }
  } catch (const StopRequested& e) {  // during the preparation: nothing to checkpoint, a rerun prepares again
    return end_interrupted(opt.out_dir, manifest, reporter, status, e, seconds_since(t0));
  } catch (const std::exception& e) {
    record_failure(opt.out_dir, manifest, reporter, status, e, seconds_since(t0));
    throw;
  }
  return 0;
}

}  // namespace grainlab
