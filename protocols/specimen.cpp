#include "protocols/specimen.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

#include "runtime/output/hdf5.hpp"

#include "protocols/job_common.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/engine_config.hpp"
#include "runtime/errors.hpp"
#include "runtime/fields.hpp"

namespace grainlab {

CubeGenesisInputs read_cube_genesis_inputs(ConfigReader& cfg, double default_confining_stress) {
  CubeGenesisInputs in;
  in.sand = load_job_sand(cfg, in.sand_file);
  const SandAsset& sand = in.sand;
  CubeGenesisSpec& spec = in.spec;
  spec.seed = static_cast<std::uint64_t>(cfg.integer("job.seed", 1, 0, INT64_MAX));
  in.final_edge = cfg.number("genesis.final_edge", 5e-3, Range::positive(), "m");
  in.expected_void_ratio = cfg.number("genesis.expected_void_ratio", 0.6, Range::positive(), "-");
  in.scale = cfg.number("genesis.scale", 1.0, Range::positive(), "-");
  in.truncate_low = cfg.number("genesis.truncate_low", sand.sampling.trunc_lo, Range::half_open(0.0, 1.0), "-");
  in.truncate_high = cfg.number("genesis.truncate_high", sand.sampling.trunc_hi, Range{0.0, 1.0, false, true}, "-");
  if (!(in.truncate_low < in.truncate_high))
    throw InputError(cfg.source() + ": key 'genesis.truncate_low': must be smaller than genesis.truncate_high");
  spec.density = sand.density;
  spec.cloud_porosity = cfg.number("genesis.cloud_porosity", 0.6, Range{0.0, 1.0, false, false}, "-");
  spec.overlap_ratio_limit = cfg.number("genesis.overlap_ratio_limit", 0.25, Range::positive(), "-");
  spec.packing_friction = cfg.number("genesis.packing_friction", 0.10, Range::non_negative(), "-");
  spec.packing_rolling_friction = cfg.number("genesis.packing_rolling_friction", 0.5, Range::non_negative(), "-");
  spec.confining_stress = cfg.number("genesis.confining_stress", default_confining_stress, Range::positive(), "Pa");
  spec.stress_tolerance = cfg.number("genesis.stress_tolerance", 0.01, Range{0.0, 1.0, false, true}, "-");
  spec.ratio_limit = cfg.number("genesis.ratio_limit", 1e-4, Range::positive(), "-");
  spec.max_wall_speed = cfg.number("genesis.max_wall_speed", 0.0, Range::non_negative(), "m/s (0: from I = 1e-3)");
  if (cfg.has("genesis.servo_gain_boost_max"))  // only when given: resolved configs of earlier runs stay the same
    spec.servo_gain_boost_max = cfg.number("genesis.servo_gain_boost_max", 1.0, Range::closed(1.0, 1e4), "-");
  spec.local_damping = cfg.number("damping.local", 0.7, Range::half_open(0.0, 1.0), "-");
  spec.max_steps_per_stage =
      static_cast<std::uint64_t>(cfg.integer("genesis.max_steps_per_stage", 2000000, 1, INT64_MAX));
  in.target_mode = cfg.has("genesis.target_void_ratio");
  if (in.target_mode) {
    VoidRatioTarget& t = in.target;
    t.target = cfg.number("genesis.target_void_ratio", 0.55, Range::positive(), "-");
    t.interior = cfg.string("genesis.target_measure", "cell", {"cell", "interior"}) == "interior";
    t.tolerance = cfg.number("genesis.target_tolerance", 0.01, Range::positive(), "-");
    t.friction_low = cfg.number("genesis.target_friction_low", 0.0, Range::non_negative(), "-");
    t.friction_high = cfg.number("genesis.target_friction_high", 0.5, Range::positive(), "-");
    t.max_builds = static_cast<int>(cfg.integer("genesis.target_max_builds", 8, 1, 100));
    if (!(t.friction_low < t.friction_high))
      throw InputError(cfg.source() +
                       ": key 'genesis.target_friction_low': must be smaller than genesis.target_friction_high");
  }
  // Test contact set: the sand's calibrated set, with any contact.ball_ball key given replacing its value; walls
  // frictionless, E*_w 700 MPa (Q11).
  spec.ball_ball = cfg.has("contact.ball_ball") ? read_material_pair(cfg, "contact.ball_ball", "rrlinear", sand.ball_ball) : sand.ball_ball;
  MaterialPair wall_default;
  wall_default.emod = 700e6;
  wall_default.kratio = 5.0;
  spec.ball_wall = cfg.has("contact.ball_wall") ? read_material_pair(cfg, "contact.ball_wall", "linear", wall_default) : wall_default;
  read_compaction_contact(cfg, "genesis", spec.ball_ball, spec.packing_friction, spec.packing_rolling_friction,
                          "genesis.target_void_ratio");
  const double edge = in.final_edge;
  const double solid = solid_volume_at_void_ratio(edge * edge * edge, in.expected_void_ratio);
  const auto g = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return std::string(buf);
  };
  try {
    spec.diameters = sample_diameters(sand.gsd, solid, in.scale, in.truncate_low, in.truncate_high, spec.seed);
  } catch (const InputError& e) {
    throw InputError(cfg.source() + ": keys 'genesis.final_edge' (" + g(edge) + " m), 'genesis.scale', " +
                     "'genesis.expected_void_ratio' with the grain sizes of " + in.sand_file + ": " + e.what());
  }
  // The grains must fit the vessel (docs/physics-choices.md, "Specimen size checks").
  const double d_max = spec.diameters.empty() ? 0.0 : *std::max_element(spec.diameters.begin(), spec.diameters.end());
  if (edge < kMinEdgeOverLargestGrain * d_max)
    throw InputError(cfg.source() + ": key 'genesis.final_edge': " + g(edge) + " m is smaller than the largest grain (" +
                     g(d_max) + " m): the grains do not fit the vessel; allowed final_edge >= " +
                     g(kMinEdgeOverLargestGrain * d_max) + " m");
  if (spec.diameters.size() < kMinGenesisGrains)
    throw InputError(cfg.source() + ": key 'genesis.final_edge': " + g(edge) + " m holds " +
                     std::to_string(spec.diameters.size()) + " grains of " + in.sand_file + "; at least " +
                     std::to_string(kMinGenesisGrains) + " are needed (a larger cube or a smaller genesis.scale)");
  return in;
}

std::string SpecimenBuild::failure() const {
  if (!specimen.ok)
    return specimen.stages.empty() ? "no stage ran"
                                   : "stage " + specimen.stages.back().name + ": " + specimen.stages.back().message;
  if (!target_hit) {
    std::string last;
    if (!tried.empty())
      last = " (last build: mu_pack " + std::to_string(tried.back().first) + " gives e = " +
             std::to_string(tried.back().second) + ")";
    return "target void ratio not reached within the builds allowed" + last;
  }
  return "";
}

SpecimenBuild build_specimen(const CubeGenesisInputs& in, const GenesisProgress& progress) {
  SpecimenBuild b;
  b.target_mode = in.target_mode;
  if (in.target_mode) {
    VoidRatioSearch search = build_cube_specimen_at_void_ratio(in.spec, in.target, progress);
    b.tried = search.tried;
    b.target_hit = search.hit;
    b.specimen = std::move(search.specimen);
    b.packing_friction = search.packing_friction;
  } else {
    b.specimen = build_cube_specimen(in.spec, progress);
    b.packing_friction = in.spec.packing_friction;
  }
  return b;
}

// What fixes a cube specimen beyond its diameters (runtime/fields.hpp): the specimen fingerprint walks these lists.
// servo_relaxation is not a key of cube genesis (always its default), so it is not listed: fingerprints stay those
// of earlier builds. servo_gain_boost_max is appended by specimen_fingerprint only when it is not 1, for the same reason.
template <>
struct Fields<CubeGenesisSpec> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("density", x.density...);
    v("cloud_porosity", x.cloud_porosity...);
    v("overlap_ratio_limit", x.overlap_ratio_limit...);
    v("packing_friction", x.packing_friction...);
    v("packing_rolling_friction", x.packing_rolling_friction...);
    v("confining_stress", x.confining_stress...);
    v("stress_tolerance", x.stress_tolerance...);
    v("ratio_limit", x.ratio_limit...);
    v("max_wall_speed", x.max_wall_speed...);
    v("local_damping", x.local_damping...);
    v("skin_ratio", x.skin_ratio...);
    v("seed", x.seed...);
    v("max_steps_per_stage", x.max_steps_per_stage...);
    v("ball_ball", x.ball_ball...);
    v("ball_wall", x.ball_wall...);
  }
};

/// `interior` is not listed: the fingerprint appends a byte only when it is set (older fingerprints stay valid).
template <>
struct Fields<VoidRatioTarget> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("target", x.target...);
    v("tolerance", x.tolerance...);
    v("friction_low", x.friction_low...);
    v("friction_high", x.friction_high...);
    v("max_builds", x.max_builds...);
    v("initial_slope", x.initial_slope...);
  }
};

// The build's record in the specimen file (flags as int, its layout from the start).
template <>
struct Fields<GenesisStage> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("name", x.name...);
    v("steps", x.steps...);
    v("converged", stored_as<int>(x.converged)...);
    v("message", x.message...);
  }
};

/// The simulation is the checkpoint image beside the record; the wall stresses and edges alternate by axis.
template <>
struct Fields<SpecimenBuild> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("ok", stored_as<int>(x.specimen.ok)...);
    v("void_ratio", x.specimen.void_ratio...);
    v("mean_stress", x.specimen.mean_stress...);
    v("max_overlap_ratio", x.specimen.max_overlap_ratio...);
    v("wall_stress_xx", x.specimen.wall_stress[0]...);
    v("edge_x", x.specimen.edge[0]...);
    v("wall_stress_yy", x.specimen.wall_stress[1]...);
    v("edge_y", x.specimen.edge[1]...);
    v("wall_stress_zz", x.specimen.wall_stress[2]...);
    v("edge_z", x.specimen.edge[2]...);
    v("packing_friction", x.packing_friction...);
    v("target_mode", stored_as<int>(x.target_mode)...);
    v("target_hit", stored_as<int>(x.target_hit)...);
    v("tried", x.tried...);
    v("stages", x.specimen.stages...);
  }
};

namespace {

constexpr const char* kSpecimenRecord = "specimen.record";
constexpr const char* kSpecimenFingerprint = "specimen.fingerprint";
constexpr std::uint32_t kSpecimenRecordVersion = 1;

}  // namespace

std::string specimen_fingerprint(const CubeGenesisInputs& in) {
  const CubeGenesisSpec& s = in.spec;
  BlobWriter w;
  w.put(std::uint32_t{1});  // bump when the genesis procedure changes what a given input builds
  w.put(static_cast<std::uint64_t>(s.diameters.size()));
  w.put(fnv1a64(s.diameters.data(), s.diameters.size() * sizeof(double)));
  write_value<BoolAs::int32>(w, s);
  write_value<BoolAs::int32>(w, in.target_mode);
  if (in.target_mode) write_value<BoolAs::int32>(w, in.target);
  if (in.target_mode && in.target.interior) w.put(std::uint8_t{1});  // only then: older fingerprints stay valid
  if (s.servo_gain_boost_max != 1.0) w.put(s.servo_gain_boost_max);   // likewise
  return hex64(fnv1a64(w.bytes().data(), w.bytes().size()));
}

namespace {

/// The build's record as a blob (inside the exact checkpoint image): version, sand name (for tools), the fields.
std::string encode_record(const SpecimenBuild& b, const std::string& sand_name) {
  BlobWriter w;
  w.put(kSpecimenRecordVersion);
  w.put_string(sand_name);
  write_value(w, b);
  return w.bytes();
}

SpecimenBuild decode_record(const std::string& bytes, const std::string& path) {
  BlobReader r(bytes, path + " specimen record");
  if (const auto v = r.get<std::uint32_t>(); v != kSpecimenRecordVersion)
    throw InputError(path + ": specimen record version " + std::to_string(v) + ", this build reads version " +
                     std::to_string(kSpecimenRecordVersion));
  r.get_string();  // sand name (for tools)
  SpecimenBuild b;
  read_value(r, b);
  if (!r.done()) r.fail("bytes after the record");
  return b;
}

}  // namespace

void write_specimen(const std::string& path, const SpecimenBuild& b, const CubeGenesisInputs& in) {
  const GenesisResult& g = b.specimen;
  const Simulation& sim = *g.simulation;
  const std::string fingerprint = specimen_fingerprint(in);
  const std::string image =
      serialize_checkpoint(sim, {{kSpecimenRecord, encode_record(b, in.sand.name)}, {kSpecimenFingerprint, fingerprint}});
  hdf5::File f = hdf5::File::create_pending(path);  // appears at `path` only complete (commit below)
  {
    hdf5::set_provenance(f, "grainlab specimen (boundary contraction in a cube, docs/physics.md §5)");
    f.set_attribute("fingerprint", fingerprint);
    f.set_attribute("sand", in.sand.name);
    f.set_attribute("gsd_assumed", static_cast<std::int64_t>(in.sand.gsd.assumed));
    f.set_attribute("gsd_provenance", in.sand.gsd.provenance);
    f.set_attribute("seed", static_cast<std::int64_t>(in.spec.seed));
    f.set_attribute("grain_scale", in.scale);
    f.set_attribute("packing_friction", b.packing_friction);
    f.set_attribute("packing_rolling_friction", in.spec.packing_rolling_friction);
    f.set_attribute("confining_stress", in.spec.confining_stress);
    f.set_attribute("void_ratio", g.void_ratio);
    f.set_attribute("mean_stress", g.mean_stress);
    f.set_attribute("wall_stress_xx_yy_zz", std::vector<double>(g.wall_stress, g.wall_stress + 3));
    f.set_attribute("edge_xyz", std::vector<double>(g.edge, g.edge + 3));
    f.set_attribute("all_stages_converged", static_cast<std::int64_t>(g.ok));
    const Diagnostics d = compute_diagnostics(sim);
    f.set_attribute("Z", d.coordination);
    f.set_attribute("Z_mechanical", d.mechanical_coordination);
    f.set_attribute("Z_walls", d.coordination_with_walls);
    f.set_attribute("ratio_average", d.ratio_average);
    hdf5::Group gsd = f.group("gsd");
    gsd.write("size", in.sand.gsd.size).set_attribute("unit", "m");
    gsd.write("passing", in.sand.gsd.passing).set_attribute("unit", "- (mass fraction)");
    gsd.set_attribute("truncate_low_high", std::vector<double>{in.truncate_low, in.truncate_high});
    hdf5::Group stages = f.group("genesis");
    std::vector<std::string> names;
    std::vector<std::int64_t> steps, converged;
    for (const GenesisStage& s : g.stages) names.push_back(s.name), steps.push_back(static_cast<std::int64_t>(s.steps)),
                                            converged.push_back(s.converged);
    stages.set_attribute("stages", names);
    stages.write("steps", steps);
    stages.write("converged", converged);
    const ParticleStore& p = sim.particles();
    std::vector<double> position;
    std::vector<std::int64_t> id;
    for (std::uint32_t i = 0; i < p.size(); ++i) {
      position.insert(position.end(), {p.x[i], p.y[i], p.z[i]});
      id.push_back(p.id[i]);
    }
    hdf5::Group parts = f.group("particles");
    parts.write("id", id);
    parts.write("position", position, p.size(), 3).set_attribute("unit", "m");
    parts.write("radius", p.radius).set_attribute("unit", "m");
    parts.write("mass", p.mass).set_attribute("unit", "kg");
    hdf5::Dataset st = f.write("state/checkpoint", std::vector<std::uint8_t>(image.begin(), image.end()));
    st.set_attribute("format", "grainlab checkpoint (runtime/checkpoint.hpp), the exact state: restoring it and "
                               "stepping on is bitwise the same as never stopping");
  }
  f.commit();
}

SpecimenOrigin read_specimen_origin(const std::string& path) {
  try {
    const hdf5::File f = hdf5::File::open_read_only(path);
    const std::int64_t seed = f.int_attribute("seed");
    if (seed < 0) throw std::runtime_error("negative seed " + std::to_string(seed));
    SpecimenOrigin o{static_cast<std::uint64_t>(seed), f.read<double>("particles/radius").values};
    if (o.diameters.empty()) throw std::runtime_error("no grains in /particles/radius");
    for (double& d : o.diameters) d *= 2.0;
    return o;
  } catch (const std::exception& e) {
    throw InputError(path + ": not a readable specimen file (" + e.what() + ")");
  }
}

SpecimenBuild read_specimen(const std::string& path, const std::string& expected_fingerprint) {
  std::string image;
  try {
    const hdf5::File f = hdf5::File::open_read_only(path);
    const auto bytes = f.read<std::uint8_t>("state/checkpoint");
    image.assign(bytes.values.begin(), bytes.values.end());
  } catch (const std::exception& e) {
    throw InputError(path + ": not a readable specimen file (" + e.what() + ")");
  }
  Checkpoint ck = deserialize_checkpoint(image, path);
  const auto rec = ck.blobs.find(kSpecimenRecord);
  const auto fp = ck.blobs.find(kSpecimenFingerprint);
  if (rec == ck.blobs.end() || fp == ck.blobs.end())
    throw InputError(path + ": holds a checkpoint but no specimen record");
  if (!expected_fingerprint.empty() && fp->second != expected_fingerprint)
    throw InputError(path + ": specimen built from other genesis inputs (fingerprint " + fp->second + ", expected " +
                     expected_fingerprint + ")");
  SpecimenBuild b = decode_record(rec->second, path);
  b.specimen.simulation = std::make_unique<Simulation>(std::move(ck.simulation));
  return b;
}

}  // namespace grainlab
