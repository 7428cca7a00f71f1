#include "runtime/checkpoint.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <stdexcept>

#include "runtime/atomic_file.hpp"
#include "runtime/errors.hpp"
#include "runtime/fields.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

// ---------------------------------------------------------------------------------------------------
// Byte streams

namespace {

constexpr char kMagic[8] = {'G', 'R', 'L', 'B', 'C', 'K', 'P', 'T'};
constexpr std::uint32_t kByteOrderMark = 0x01020304u;
constexpr std::uint32_t kHeaderBytes = kCheckpointHeaderBytes;

}  // namespace

// ---------------------------------------------------------------------------------------------------
// Simulation state

// The engine's records, in the layout of their sections (runtime/fields.hpp): what a checkpoint keeps of each.
template <>
struct Fields<ParticleStore> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("x", x.x...);
    v("y", x.y...);
    v("z", x.z...);
    v("vx", x.vx...);
    v("vy", x.vy...);
    v("vz", x.vz...);
    v("wx", x.wx...);
    v("wy", x.wy...);
    v("wz", x.wz...);
    v("radius", x.radius...);
    v("mass", x.mass...);
    v("inv_mass", x.inv_mass...);
    v("inv_inertia", x.inv_inertia...);
    v("ref_x", x.ref_x...);
    v("ref_y", x.ref_y...);
    v("ref_z", x.ref_z...);
    v("id", x.id...);
    v("material", x.material...);
    v("index_of_id", x.index_of_id...);
  }
};

template <>
struct Fields<PlaneWall> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("point", x.point...);
    v("normal", x.normal...);
    v("velocity", x.velocity...);
    v("material", x.material...);
  }
};

template <>
struct Fields<FacetRef> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("vertex", x.vertex...);
    v("owner_mask", x.owner_mask...);
  }
};

template <>
struct Fields<MeshWall> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("material", x.material...);
    v("velocity", x.velocity...);
    v("reference_point", x.reference_point...);
    v("axis_point", x.axis_point...);
    v("axis", x.axis...);
    v("radial_rate", x.radial_rate...);
    v("radius_change", x.radius_change...);
    v("fixed", x.fixed...);
    v("first_facet", x.first_facet...);
    v("facet_count", x.facet_count...);
    v("first_vertex", x.first_vertex...);
    v("vertex_count", x.vertex_count...);
  }
};

/// The facet grid is not kept: it is rebuilt from these.
template <>
struct Fields<MeshWalls> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("vertices", x.vertices...);
    v("facets", x.facets...);
    v("facet_wall", x.facet_wall...);
    v("walls", x.walls...);
    v("wall_material", x.wall_material...);
  }
};

template <>
struct Fields<HistoryColumns> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("contacts", stored_as<std::uint64_t>(x.contacts)...);
    v("values", x.values...);
  }
};

template <>
struct Fields<WallResultColumns> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("column", x.column...);
  }
};

/// `staged` is scratch of one force pass.
template <>
struct Fields<BallBallContacts> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("row_begin", x.row_begin...);
    v("partner", x.partner...);
    v("owner", x.owner...);
    v("partner_row_begin", x.partner_row_begin...);
    v("partner_contact", x.partner_contact...);
    v("history", x.history...);
    v("slab_balls", x.slab_balls...);
    v("ball_load", x.ball_load...);
    v("partner_load", x.partner_load...);
    v("overlap", x.overlap...);
  }
};

template <>
struct Fields<BallWallContacts> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("row_begin", x.row_begin...);
    v("ball", x.ball...);
    v("wall", x.wall...);
    v("history", x.history...);
    v("result", x.result...);
  }
};

/// `scratch_*` are the kernel's scratch, sized on load.
template <>
struct Fields<BallMeshContacts> {
  template <class V, class... X>
  static void visit(V&& v, X&... x) {
    v("row_begin", x.row_begin...);
    v("ball", x.ball...);
    v("wall", x.wall...);
    v("facet_begin", x.facet_begin...);
    v("facet", x.facet...);
    v("history", x.history...);
    v("previous_normal", x.previous_normal...);
    v("result", x.result...);
  }
};

/// The one place that knows the private members of Simulation (friend of the class).
struct SimulationCheckpointAccess {
  static void save(const Simulation& s, BlobWriter& o);
  static Simulation load(BlobReader& in);

 private:
  /// The sections after PART, in file order, each with its members (`section(tag, members...)`): one list for
  /// save and load. Before them: SETT settings, MATL materials, PART particles (a Simulation is built from those).
  template <class F, class S>
  static void later_sections(F&& section, S& s) {
    section("PLAN", s.planes_, s.plane_material_, s.wall_ref_points_, s.wall_loads_);
    section("MESH", s.meshes_, s.mesh_loads_);
    section("CBB ", s.pairs_);
    section("CBW ", s.wall_pairs_);
    section("CBM ", s.mesh_pairs_);
    section("SCAL", s.dt_, s.time_, s.steps_, s.rebuilds_, s.need_rebuild_, s.forces_current_, s.records_requested_,
            s.records_step_, s.mesh_displacement_);
  }
  static void check_particles(const BlobReader& in, const ParticleStore& p, const MaterialTable& mt);
  static void check_walls(const BlobReader& in, const Simulation& sim);
  static void check_contacts(const BlobReader& in, const Simulation& sim);
};

void SimulationCheckpointAccess::save(const Simulation& sim, BlobWriter& o) {
  const auto section = [&o](const char(&tag)[5], const auto&... members) {
    o.begin_section(tag);
    (write_value(o, members), ...);
    o.end_section();
  };
  section("SETT", sim.settings_);
  section("MATL", sim.materials_);
  section("PART", sim.particles_);
  later_sections(section, sim);
}

Simulation SimulationCheckpointAccess::load(BlobReader& in) {
  const auto section = [&in](const char(&tag)[5], auto&... members) {
    in.begin_section(tag);
    (read_value(in, members), ...);
    in.end_section();
  };
  SimulationSettings st;
  MaterialTable mt;
  ParticleStore p;
  section("SETT", st);
  if (st.timestep_interval == 0) in.fail("timestep_interval is 0");
  section("MATL", mt);
  section("PART", p);
  check_particles(in, p, mt);

  // The constructor validates settings, materials and the particle count; every member is then replaced.
  Simulation sim = [&]() {
    try {
      return Simulation(std::move(p), mt, st);
    } catch (const std::invalid_argument& e) {
      in.fail(e.what());
    }
  }();
  later_sections(section, sim);
  BallMeshContacts& bm = sim.mesh_pairs_;
  bm.scratch_hit.resize(bm.facet.size());
  bm.scratch_dist.resize(bm.facet.size());
  check_walls(in, sim);
  check_contacts(in, sim);
  if (!(sim.dt_ > 0.0) || !std::isfinite(sim.dt_) || !std::isfinite(sim.time_))
    in.fail("timestep or time is not finite");
  // A list read from the file with no contacts yet built must be rebuilt before the first force pass.
  if (sim.pairs_.row_begin.empty()) sim.need_rebuild_ = true;
  return sim;
}

// Values the engine indexes or divides by: a file that passes the checksum may still come from another tool.
void SimulationCheckpointAccess::check_particles(const BlobReader& in, const ParticleStore& p,
                                                 const MaterialTable& mt) {
  const std::size_t n = p.x.size();
  for (const auto* a : {&p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.radius, &p.mass, &p.inv_mass,
                        &p.inv_inertia, &p.ref_x, &p.ref_y, &p.ref_z})
    if (a->size() != n) in.fail("particle arrays differ in length");
  if (p.id.size() != n || p.material.size() != n || p.index_of_id.size() != n)
    in.fail("particle id arrays differ in length");
  for (std::size_t i = 0; i < n; ++i)
    if (p.id[i] >= n || p.index_of_id[p.id[i]] != i) in.fail("index_of_id does not invert id at index " + std::to_string(i));
  const auto finite = [](double v) { return std::isfinite(v); };
  for (std::size_t i = 0; i < n; ++i) {
    const std::string at = " of particle " + std::to_string(p.id[i]);
    if (p.material[i] >= mt.ball_materials)
      in.fail("ball material " + std::to_string(p.material[i]) + at + " is not one of the " +
              std::to_string(mt.ball_materials) + " materials");
    if (!(p.radius[i] > 0.0) || !finite(p.radius[i])) in.fail("radius" + at + " is not a positive length");
    if (!(p.mass[i] > 0.0) || !finite(p.mass[i]) || !(p.inv_mass[i] >= 0.0) || !finite(p.inv_mass[i]) ||
        !(p.inv_inertia[i] >= 0.0) || !finite(p.inv_inertia[i]))
      in.fail("mass or inertia" + at + " is not positive and finite");
    for (const auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.ref_x, &p.ref_y, &p.ref_z})
      if (!finite((*a)[i])) in.fail("position, velocity or spin" + at + " is not finite");
  }
}

void SimulationCheckpointAccess::check_walls(const BlobReader& in, const Simulation& sim) {
  const std::uint32_t wall_materials = sim.materials_.wall_materials;
  const std::size_t planes = sim.planes_.size();
  if (sim.plane_material_.size() != planes || sim.wall_ref_points_.size() != planes || sim.wall_loads_.size() != planes)
    in.fail("plane arrays differ in length");
  const auto wall_material_ok = [&](std::uint32_t m) { return m < wall_materials; };
  for (std::size_t w = 0; w < planes; ++w)
    if (!wall_material_ok(sim.planes_[w].material) || !wall_material_ok(sim.plane_material_[w]))
      in.fail("plane " + std::to_string(w) + " names a wall material out of range");

  const MeshWalls& mw = sim.meshes_;
  if (mw.facet_wall.size() != mw.facets.size() || mw.wall_material.size() != mw.walls.size() ||
      sim.mesh_loads_.size() != mw.walls.size())
    in.fail("mesh arrays differ in length");
  for (const FacetRef& f : mw.facets)
    for (std::uint32_t v : f.vertex)
      if (v >= mw.vertices.size()) in.fail("a facet names vertex " + std::to_string(v) + " of " + std::to_string(mw.vertices.size()));
  for (std::uint32_t w : mw.facet_wall)
    if (w >= mw.walls.size())
      in.fail("a facet names mesh wall " + std::to_string(w) + " of " + std::to_string(mw.walls.size()));
  for (std::size_t k = 0; k < mw.walls.size(); ++k) {
    const MeshWall& w = mw.walls[k];
    if (!wall_material_ok(w.material) || !wall_material_ok(mw.wall_material[k]) ||
        std::uint64_t{w.first_facet} + w.facet_count > mw.facets.size() ||
        std::uint64_t{w.first_vertex} + w.vertex_count > mw.vertices.size())
      in.fail("mesh wall " + std::to_string(k) + " names a material, facets or vertices out of range");
  }
}

// Consistency of the lists with the particle count (a list is either unbuilt or has N + 1 row starts).
void SimulationCheckpointAccess::check_contacts(const BlobReader& in, const Simulation& sim) {
  const std::size_t n = sim.particles_.size();
  const BallBallContacts& bb = sim.pairs_;
  const BallWallContacts& bw = sim.wall_pairs_;
  const BallMeshContacts& bm = sim.mesh_pairs_;
  const std::pair<const HistoryColumns*, const char*> histories[] = {
      {&bb.history, "ball-ball"}, {&bw.history, "ball-plane"}, {&bm.history, "ball-mesh"},
      {&bm.previous_normal, "ball-mesh normal"}};
  for (const auto& [h, what] : histories)
    if (h->values.size() != 6 * h->contacts)
      in.fail(std::string(what) + " history holds " + std::to_string(h->values.size()) + " values for " +
              std::to_string(h->contacts) + " contacts");
  auto ascending = [](const std::vector<std::uint32_t>& rows) {
    return rows.empty() || (rows.front() == 0 && std::is_sorted(rows.begin(), rows.end()));
  };
  auto rows_ok = [&](const std::vector<std::uint32_t>& rows, std::size_t contacts) {
    return (rows.empty() && contacts == 0) || (rows.size() == n + 1 && rows.back() == contacts && ascending(rows));
  };
  if (!rows_ok(bb.row_begin, bb.partner.size()) || bb.owner.size() != bb.partner.size() ||
      !(bb.partner_row_begin.empty() || bb.partner_row_begin.size() == n + 1) ||
      bb.partner_contact.size() != (bb.partner_row_begin.empty() ? 0 : bb.partner.size()) ||
      !ascending(bb.partner_row_begin) ||
      (!bb.partner_row_begin.empty() && bb.partner_row_begin.back() != bb.partner.size()))
    in.fail("ball-ball contact rows do not match the particles");
  for (std::uint32_t c : bb.partner_contact)
    if (c >= bb.partner.size()) in.fail("ball-ball partner list names contact " + std::to_string(c) + " out of range");
  if (bb.history.contacts != bb.partner.size()) in.fail("ball-ball history does not match the contacts");
  if (bw.history.contacts != bw.ball.size()) in.fail("ball-plane history does not match the contacts");
  if (bm.history.contacts != bm.ball.size() || bm.previous_normal.contacts != bm.ball.size())
    in.fail("ball-mesh history does not match the contacts");
  if (bb.ball_load.size() != kLoadLanes * kLoadRecord * bb.balls())
    in.fail("ball-ball load sums do not match the particles");
  if (bb.balls() > 0 && bb.slab_balls == 0) in.fail("ball-ball slab width is zero");
  for (std::size_t c = 0; c < bb.partner.size(); ++c)
    if (bb.partner[c] < n && bb.owner[c] < n && index_distance(bb.owner[c], bb.partner[c]) >= bb.slab_balls)
      in.fail("ball-ball contact spans more than neighbouring slabs");
  if (bb.partner_load.size() != std::size_t{kLoadRecord} * bb.partner.size() || bb.overlap.size() != bb.partner.size())
    in.fail("ball-ball contact results do not match the contacts");
  for (std::size_t c = 0; c < bb.partner.size(); ++c)
    if (bb.partner[c] >= n || bb.owner[c] >= n) in.fail("ball-ball contact names a particle out of range");
  if (!rows_ok(bw.row_begin, bw.ball.size()) || bw.wall.size() != bw.ball.size())
    in.fail("ball-plane contact rows do not match the particles");
  for (std::size_t c = 0; c < bw.ball.size(); ++c)
    if (bw.ball[c] >= n || bw.wall[c] >= sim.planes_.size()) in.fail("ball-plane contact out of range");
  if (!rows_ok(bm.row_begin, bm.ball.size()) || bm.wall.size() != bm.ball.size() ||
      !(bm.facet_begin.empty() ? bm.ball.empty() && bm.facet.empty()
                               : bm.facet_begin.size() == bm.ball.size() + 1 &&
                                     bm.facet_begin.back() == bm.facet.size() && ascending(bm.facet_begin)))
    in.fail("ball-mesh contact rows do not match the particles");
  for (std::size_t c = 0; c < bm.ball.size(); ++c)
    if (bm.ball[c] >= n || bm.wall[c] >= sim.meshes_.walls.size()) in.fail("ball-mesh contact out of range");
  for (std::uint32_t f : bm.facet)
    if (f >= sim.meshes_.facets.size()) in.fail("ball-mesh candidate facet out of range");
}

// ---------------------------------------------------------------------------------------------------
// File image

std::uint64_t fnv1a64(const void* data, std::size_t size) {
  const auto* b = static_cast<const unsigned char*>(data);
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t k = 0; k < size; ++k) {
    h ^= b[k];
    h *= 1099511628211ull;
  }
  return h;
}

std::string serialize_checkpoint(const Simulation& sim, const CheckpointBlobs& blobs) {
  BlobWriter o;
  o.bytes().assign(kHeaderBytes, '\0');
  SimulationCheckpointAccess::save(sim, o);
  o.begin_section("BLOB");
  o.put(static_cast<std::uint64_t>(blobs.size()));
  for (const auto& [name, bytes] : blobs) {
    o.put_string(name);
    o.put_string(bytes);
  }
  o.end_section();

  std::string& s = o.bytes();
  const std::uint64_t payload = s.size() - kHeaderBytes;
  const std::uint64_t sum = fnv1a64(s.data() + kHeaderBytes, payload);
  const std::uint32_t version = kCheckpointVersion, bom = kByteOrderMark, header = kHeaderBytes,
                      dbl = sizeof(double), particles = sim.particles().size(), reserved = 0;
  const std::uint64_t steps = sim.step_count();
  char* h = &s[0];
  std::memcpy(h, kMagic, 8);
  std::memcpy(h + 8, &version, 4);
  std::memcpy(h + 12, &bom, 4);
  std::memcpy(h + 16, &header, 4);
  std::memcpy(h + 20, &dbl, 4);
  std::memcpy(h + 24, &payload, 8);
  std::memcpy(h + 32, &sum, 8);
  std::memcpy(h + 40, &steps, 8);
  std::memcpy(h + 48, &particles, 4);
  std::memcpy(h + 52, &reserved, 4);
  return std::move(s);
}

Checkpoint deserialize_checkpoint(const std::string& bytes, const std::string& name) {
  auto bad = [&](const std::string& what) { return InputError(name + ": " + what); };
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kMagic, 8) != 0)
    throw bad("not a grainlab checkpoint (bad magic; expected \"GRLBCKPT\")");
  if (bytes.size() < kHeaderBytes) throw bad("checkpoint truncated inside its header (" + std::to_string(bytes.size()) + " bytes)");
  std::uint32_t version, bom, header, dbl, particles, reserved;
  std::uint64_t payload, sum, steps;
  std::memcpy(&version, bytes.data() + 8, 4);
  std::memcpy(&bom, bytes.data() + 12, 4);
  std::memcpy(&header, bytes.data() + 16, 4);
  std::memcpy(&dbl, bytes.data() + 20, 4);
  std::memcpy(&payload, bytes.data() + 24, 8);
  std::memcpy(&sum, bytes.data() + 32, 8);
  std::memcpy(&steps, bytes.data() + 40, 8);
  std::memcpy(&particles, bytes.data() + 48, 4);
  std::memcpy(&reserved, bytes.data() + 52, 4);
  if (bom != kByteOrderMark)
    throw bad(bom == 0x04030201u ? "checkpoint written on a machine of the other byte order (not supported)"
                                 : "bad byte-order mark in the checkpoint header");
  if (version != kCheckpointVersion)
    throw bad("checkpoint format version " + std::to_string(version) + ", this build reads version " +
              std::to_string(kCheckpointVersion));
  if (header != kHeaderBytes || dbl != sizeof(double)) throw bad("checkpoint header sizes do not match this build");
  if (payload != bytes.size() - kHeaderBytes)
    throw bad("checkpoint truncated or padded: header says " + std::to_string(payload) + " payload bytes, file has " +
              std::to_string(bytes.size() - kHeaderBytes));
  if (fnv1a64(bytes.data() + kHeaderBytes, payload) != sum) throw bad("checkpoint checksum mismatch (file corrupt)");

  BlobReader in(std::string_view(bytes).substr(kHeaderBytes), name + ": corrupt checkpoint");
  Simulation sim = SimulationCheckpointAccess::load(in);
  CheckpointBlobs blobs;
  in.begin_section("BLOB");
  const std::uint64_t count = in.get_count(2 * sizeof(std::uint64_t));
  for (std::uint64_t k = 0; k < count; ++k) {
    std::string key = in.get_string();
    blobs[key] = in.get_string();
  }
  in.end_section();
  if (!in.done()) in.fail("bytes after the last section");
  // The header's copies for tools lie outside the checksum: they must agree with the payload.
  if (steps != sim.step_count() || particles != sim.particles().size() || reserved != 0)
    throw bad("checkpoint header (step count " + std::to_string(steps) + ", particle count " +
              std::to_string(particles) + ") disagrees with its payload (" + std::to_string(sim.step_count()) + ", " +
              std::to_string(sim.particles().size()) + "): file corrupt");
  return Checkpoint{std::move(sim), std::move(blobs)};
}

// ---------------------------------------------------------------------------------------------------
// Files

void write_checkpoint(const std::string& path, const Simulation& sim, const CheckpointBlobs& blobs) {
  write_file_atomically(path, serialize_checkpoint(sim, blobs));
}

Checkpoint read_checkpoint(const std::string& path) {
  return deserialize_checkpoint(read_whole_file(path, "the checkpoint"), path);
}

// ---------------------------------------------------------------------------------------------------
// Blobs

void BlobReader::fail(const std::string& what) const {
  throw InputError(what_ + (section_.empty() ? "" : " (section " + section_ + ")") + ": " + what);
}

void BlobReader::begin_section(const char (&tag)[5]) {
  need(4 + sizeof(std::uint64_t));
  if (bytes_.compare(at_, 4, tag) != 0)
    fail("expected section '" + std::string(tag) + "', found '" + std::string(bytes_.substr(at_, 4)) + "'");
  at_ += 4;
  section_ = tag;
  const auto len = get<std::uint64_t>();
  if (len > bytes_.size() - at_) fail("section length runs past the end of the file");
  section_end_ = at_ + len;
}

void BlobReader::end_section() {
  if (at_ != section_end_) fail("section length does not match its content");
  section_.clear();
}

std::string encode_servo_state(const ServoState& s) { return encode(s); }

ServoState decode_servo_state(const std::string& bytes, const std::string& what) {
  return decode<ServoState>(bytes, what);
}

// ---------------------------------------------------------------------------------------------------
// Stop requests

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_stop_signal(int) { g_stop = 1; }
}  // namespace

void install_stop_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
}

bool stop_requested() { return g_stop != 0; }
void request_stop() { g_stop = 1; }
void clear_stop_request() { g_stop = 0; }

}  // namespace grainlab
