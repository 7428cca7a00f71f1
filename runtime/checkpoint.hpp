#pragma once
/// @file checkpoint.hpp
/// @brief Checkpoint and restart (ecosystem.md §5): everything that changes the future of a Simulation,
/// plus named protocol-level byte blobs (servo states, stage, output cursors), in one versioned, checksummed
/// binary file written crash-safely (a unique temporary, fsync, rename, fsync of the folder). Restoring into a fresh
/// Simulation and stepping on gives bitwise the same states as never stopping (same binary, same thread
/// count rules as the engine: any thread count, tests/test_checkpoint.cpp).
///
/// File layout (all integers and doubles in the writer's native byte order; the header says which):
///
///   offset size  field
///   0      8     magic "GRLBCKPT"
///   8      4     u32 format version (kCheckpointVersion)
///   12     4     u32 byte-order mark 0x01020304 (reads 0x04030201 on a machine of the other order)
///   16     4     u32 header size in bytes (56)
///   20     4     u32 sizeof(double) (8)
///   24     8     u64 payload size in bytes
///   32     8     u64 FNV-1a 64 of the payload
///   40     8     u64 step count of the simulation (for tools; the payload holds it too)
///   48     4     u32 particle count (for tools)
///   52     4     u32 reserved (0)
///   56     …     payload: sections, each a 4-byte tag, a u64 length and that many bytes, in this order:
///                SETT settings, MATL materials, PART particles (every SoA array in index order, ids,
///                index_of_id), PLAN planes (+ materials, reference points, loads), MESH mesh walls
///                (vertices, facets, facet walls, groups, materials, loads), CBB ball–ball contacts, CBW
///                ball–plane contacts, CBM ball–mesh contacts (rows, keys, history, previous normals and the
///                per-step results), SCAL scalars (Δt, time, steps, rebuilds, need_rebuild, mesh
///                displacement), BLOB the caller's named blobs (count, then name and bytes of each).
///
/// Every vector is a u64 element count followed by its elements; structs are written field by field, as their
/// field lists say (runtime/fields.hpp; no padding bytes enter the file, so equal states give equal files).
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "runtime/servo.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

constexpr std::uint32_t kCheckpointVersion = 4;  // 2: ball–ball results as owner sums + partner records; 3: owner sums as records; 4: per-ball load sums in three slab lanes, contact records on request

constexpr std::uint32_t kCheckpointHeaderBytes = 56;  // the file layout above; the payload follows

/// Protocol-level state by name (e.g. "servo.x", "stage", "series.bytes"); values are raw bytes.
using CheckpointBlobs = std::map<std::string, std::string>;

/// A simulation restored from a checkpoint, with the blobs that were stored beside it.
struct Checkpoint {
  Simulation simulation;
  CheckpointBlobs blobs;
};

/// The whole file image (header + payload) of a checkpoint of `sim`.
std::string serialize_checkpoint(const Simulation& sim, const CheckpointBlobs& blobs = {});

/// Rebuild a simulation from a file image. `name` (the file) is used in error messages. Throws InputError
/// for a bad magic, version, byte order, size, checksum or a truncated or inconsistent payload.
Checkpoint deserialize_checkpoint(const std::string& bytes, const std::string& name);

/// Write a checkpoint crash-safely (write_file_atomically: a unique temporary, fsync, rename over `path`, fsync
/// of the folder). A kill at any moment leaves either the previous file or the new one at `path`, never part of
/// one. Throws DiskFullError naming the file when the disk is full (the previous checkpoint stays).
void write_checkpoint(const std::string& path, const Simulation& sim, const CheckpointBlobs& blobs = {});

/// Read and validate a checkpoint file (InputError naming the file on any problem).
Checkpoint read_checkpoint(const std::string& path);

/// FNV-1a 64 of a byte range (the checkpoint checksum).
std::uint64_t fnv1a64(const void* data, std::size_t size);

// ---- the byte streams of checkpoints and their blobs

/// Appends plain values to a byte string (native byte order): the one writer of the checkpoint file and of the
/// protocol blobs inside it. Vectors are a u64 count then the elements; strings a u64 size then the bytes.
class BlobWriter {
 public:
  template <class T>
  BlobWriter& put(const T& v) {
    static_assert(std::is_arithmetic<T>::value, "BlobWriter::put: arithmetic types only (write structs by field)");
    bytes_.append(reinterpret_cast<const char*>(&v), sizeof v);
    return *this;
  }
  BlobWriter& put(bool b) { return put(static_cast<std::uint8_t>(b ? 1 : 0)); }  ///< one byte, 0 or 1
  BlobWriter& put_bool(bool b) { return put(b); }
  BlobWriter& put(const Vec3& v) { return put(v.x).put(v.y).put(v.z); }
  BlobWriter& put_string(const std::string& s) {
    put(static_cast<std::uint64_t>(s.size()));
    bytes_ += s;
    return *this;
  }
  template <class T>
  BlobWriter& put_vector(const std::vector<T>& v) {
    static_assert(std::is_arithmetic<T>::value, "BlobWriter::put_vector: arithmetic elements only");
    put(static_cast<std::uint64_t>(v.size()));
    if (!v.empty()) bytes_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    return *this;
  }
  BlobWriter& put_vector(const std::vector<Vec3>& v) {
    put(static_cast<std::uint64_t>(v.size()));
    for (const Vec3& x : v) put(x);
    return *this;
  }
  /// Start a section: a 4-byte tag, then a u64 length that end_section() fills in.
  void begin_section(const char (&tag)[5]) {
    bytes_.append(tag, 4);
    section_at_ = bytes_.size();
    put(std::uint64_t{0});
  }
  void end_section() {
    const std::uint64_t len = bytes_.size() - section_at_ - sizeof(std::uint64_t);
    std::memcpy(&bytes_[section_at_], &len, sizeof len);
  }
  const std::string& bytes() const { return bytes_; }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
  std::size_t section_at_ = 0;
};

/// Reads what a BlobWriter wrote; throws InputError starting with `what` (e.g. the file and the blob) when the
/// bytes run short or do not hold what they should.
class BlobReader {
 public:
  BlobReader(std::string_view bytes, std::string what) : bytes_(bytes), what_(std::move(what)) {}
  template <class T>
  T get() {
    static_assert(std::is_arithmetic<T>::value, "BlobReader::get: arithmetic types only");
    T v{};
    need(sizeof v);
    std::memcpy(&v, bytes_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  bool get_bool() {
    const auto b = get<std::uint8_t>();
    if (b > 1) fail("a flag holds " + std::to_string(b));
    return b == 1;
  }
  Vec3 get_vec3() {
    Vec3 v;
    v.x = get<double>();
    v.y = get<double>();
    v.z = get<double>();
    return v;
  }
  std::string get_string() {
    const std::uint64_t n = get_count(1);
    std::string s(bytes_.substr(at_, n));
    at_ += n;
    return s;
  }
  /// A u64 element count, refused when `element_bytes` each would run past the end.
  std::uint64_t get_count(std::size_t element_bytes) {
    const auto n = get<std::uint64_t>();
    if (element_bytes > 0 && n > (bytes_.size() - at_) / element_bytes)
      fail("an array claims " + std::to_string(n) + " elements, more than the bytes hold");
    return n;
  }
  template <class T>
  void get_vector(std::vector<T>& v) {
    static_assert(std::is_arithmetic<T>::value, "BlobReader::get_vector: arithmetic elements only");
    const std::uint64_t n = get_count(sizeof(T));
    v.resize(n);
    if (n) std::memcpy(v.data(), bytes_.data() + at_, n * sizeof(T));
    at_ += n * sizeof(T);
  }
  void get_vector(std::vector<Vec3>& v) {
    v.resize(get_count(3 * sizeof(double)));
    for (Vec3& x : v) x = get_vec3();
  }
  void begin_section(const char (&tag)[5]);
  void end_section();
  bool done() const { return at_ == bytes_.size(); }
  [[noreturn]] void fail(const std::string& what) const;

 private:
  void need(std::size_t n) const {
    if (bytes_.size() - at_ < n) fail("truncated");
  }
  std::string_view bytes_;
  std::string what_;
  std::size_t at_ = 0;
  std::size_t section_end_ = 0;
  std::string section_;
};

/// ServoState as a blob (every field, integrator memory included) and back.
std::string encode_servo_state(const ServoState& s);
ServoState decode_servo_state(const std::string& bytes, const std::string& what = "servo state blob");

// ---- stop requests (SIGTERM / SIGINT)

/// Install SIGTERM and SIGINT handlers that only set a flag (async-signal-safe); jobs poll it each step,
/// write a checkpoint and exit with kExitInterrupted.
void install_stop_signal_handlers();
/// True once SIGTERM or SIGINT arrived (or request_stop() was called).
bool stop_requested();
/// Set or clear the flag by hand (tests, test hooks).
void request_stop();
void clear_stop_request();

/// Exit code of a run that stopped on request after its checkpoint was safely on disk.
constexpr int kExitInterrupted = 75;  // EX_TEMPFAIL: requeue (ecosystem.md §6)

}  // namespace grainlab
