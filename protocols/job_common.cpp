#include "protocols/job_common.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include <unistd.h>

#include "grainlab/build_info.hpp"
#include "runtime/atomic_file.hpp"
#include "runtime/batch/pool.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

namespace fs = std::filesystem;

std::string hex64(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

bool run_directory_finished(const std::string& dir) { return batch::manifest_status(dir) == "finished"; }

namespace {
/// "table.key" → printed value of every leaf of a resolved config, except the tables that do not change states.
void flatten_trajectory_keys(const toml::table& t, const std::string& prefix, std::map<std::string, std::string>& out) {
  for (auto&& [k, v] : t) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (prefix.empty() && (key == "output" || key == "measured" || key == "health")) continue;
    if (const toml::table* sub = v.as_table()) {
      flatten_trajectory_keys(*sub, key, out);
      continue;
    }
    std::ostringstream s;
    v.visit([&](auto&& x) { s << x; });
    out[key] = s.str();
  }
}
}  // namespace

bool report_if_finished(const std::string& dir, const ConfigReader& cfg) {
  if (!run_directory_finished(dir)) return false;
  const std::string previous_path = dir + "/config.resolved.toml";
  std::map<std::string, std::string> previous, now;
  try {
    flatten_trajectory_keys(toml::parse_file(previous_path), "", previous);
  } catch (const std::exception& e) {
    throw InputError(previous_path + ": cannot read the finished run's configuration (" + e.what() +
                     "); remove the run directory or choose another --out");
  }
  flatten_trajectory_keys(cfg.resolved(), "", now);
  for (const auto& [key, value] : now) {
    const auto it = previous.find(key);
    if (it != previous.end() && it->second != value)
      throw InputError(dir + " holds a finished run of other inputs: key '" + key + "' is " + it->second +
                       " there and " + value + " in " + cfg.source() +
                       "; remove the run directory or choose another --out");
  }
  std::fprintf(stderr, "grainlab: %s holds a finished run; not recomputed (remove it or choose --out to run again)\n",
               dir.c_str());
  return true;
}

std::string config_relative_path(const ConfigReader& cfg, const std::string& path) {
  if (path.empty() || fs::path(path).is_absolute() || cfg.base_directory().empty()) return path;
  return (fs::path(cfg.base_directory()) / path).string();
}

SandAsset load_job_sand(ConfigReader& cfg, std::string& path) {
  path = config_relative_path(cfg, cfg.string("sand.file", "cuxhaven_sand.toml"));
  SandAsset sand = load_sand_asset(path);
  if (cfg.has("sand.uniformity_coefficient")) {  // read only when given: the asset's curve stays the default
    const double cu = cfg.number("sand.uniformity_coefficient", 2.0, Range{1.0, 20.0, false, true}, "- (d60/d10)");
    sand.gsd = with_uniformity_coefficient(sand.gsd, cu);
  }
  return sand;
}

std::string read_compaction_contact(ConfigReader& cfg, const std::string& prefix, const MaterialPair& test,
                                    double& friction, double& rolling_friction, const std::string& extra_conflict) {
  const std::string key = prefix + ".compaction_contact";
  const std::string choice = cfg.string(key, "packing", {"packing", "test"});
  if (choice == "test") {
    for (const std::string& k : {prefix + ".packing_friction", prefix + ".packing_rolling_friction", extra_conflict})
      if (!k.empty() && cfg.has(k))
        throw InputError(cfg.source() + ": key '" + k + "' is given, but key '" + key + "' = \"test\" compacts with " +
                         "the test's contact set (friction " + std::to_string(test.friction) + ", rolling friction " +
                         std::to_string(test.rolling_friction) + "): remove one of them");
    friction = test.friction;
    rolling_friction = test.rolling_friction;
  }
  return choice;
}

void write_resolved_config(const ConfigReader& cfg, const std::string& dir) {
  fs::create_directories(dir);
  std::ostringstream s;
  s << "# resolved configuration of this run (defaults included), SI units\n" << cfg.resolved() << "\n";
  write_file_atomically(dir + "/config.resolved.toml", s.str());
}

JsonObject start_manifest(const std::string& job, const ConfigReader& cfg, const JobOptions& opt) {
  JsonObject m;
  m["status"] = "running";
  m["job"] = job;
  m["version"] = build_info::version;
  m["git_revision"] = build_info::git_revision;
  m["build_type"] = build_info::build_type;
  m["compiler"] = build_info::compiler;
  m["config"] = cfg.source();
  m["started_utc"] = utc_timestamp();
  m["threads"] = static_cast<std::int64_t>(opt.threads);
  m["units"] = "SI";
  m["sign_convention"] = "compression positive for stresses and strains";
  return m;
}

void set_sand_fields(JsonObject& manifest, const SandAsset& sand, std::uint64_t seed) {
  manifest["sand"] = sand.name;
  manifest["gsd_assumed"] = sand.gsd.assumed;
  manifest["seed"] = static_cast<std::int64_t>(seed);
}

HealthSettings read_health_settings(ConfigReader& cfg) {
  HealthSettings h;
  h.interval = static_cast<std::uint64_t>(cfg.integer("health.check_interval", 100, 0, 1000000000000));
  h.max_overlap_fraction = cfg.number("health.max_overlap_fraction", 0.5, Range::positive(), "-");
  h.timestep_margin = cfg.number("health.timestep_margin", 1.0, Range::positive(), "-");
  h.energy_growth_factor = cfg.number("health.energy_growth_factor", 100.0, Range{1.0, INFINITY, false, true}, "-");
  return h;
}

double time_left_seconds(double reached, double at_start, double target, double elapsed_s) {
  if (!(reached > at_start) || !(elapsed_s > 0.0)) return NAN;
  return std::max(0.0, target - reached) * elapsed_s / (reached - at_start);
}

std::string format_duration(double seconds) {
  char buf[48];
  if (!(seconds >= 0.0) || seconds > 1e9) return "?";
  const auto s = static_cast<long long>(seconds + 0.5);
  if (s < 60) std::snprintf(buf, sizeof buf, "%lld s", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%lld min %02lld s", s / 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%lld h %02lld min", s / 3600, (s % 3600) / 60);
  return buf;
}

bool ProgressReporter::due() {
  if (seconds_since(last_) < interval_) return false;
  last_ = JobClock::now();
  return true;
}

void ProgressReporter::print(const std::string& text) const {
  if (enabled_) std::fprintf(stderr, "[%s] %s\n", job_.c_str(), text.c_str());
}

std::string status_json(const std::string& job, const JobStatus& st, double wall_seconds) {
  JsonObject j;
  j["job"] = job;
  j["state"] = st.state;
  j["stage"] = st.stage;
  j["progress"] = st.progress;
  j["step"] = static_cast<std::int64_t>(st.step);
  j["seconds_left"] = st.seconds_left;
  j["wall_seconds"] = wall_seconds;
  j["pid"] = static_cast<std::int64_t>(::getpid());
  j["updated_utc"] = utc_timestamp();
  j["last_error"] = st.last_error;
  return json_text(j);
}

void ProgressReporter::report(const JobStatus& status) const {
  if (status_path_.empty()) return;
  try {
    write_file_atomically(status_path_, status_json(job_, status, wall_seconds()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[%s] warning: cannot write %s: %s\n", job_.c_str(), status_path_.c_str(), e.what());
  }
}

CheckpointSettings read_checkpoint_settings(ConfigReader& cfg, double default_seconds) {
  CheckpointSettings c;
  c.seconds = cfg.number("output.checkpoint_seconds", default_seconds, Range::non_negative(), "s (0: off)");
  c.interval = static_cast<std::uint64_t>(cfg.integer("output.checkpoint_interval", 0, 0, 1000000000000));
  c.stop_after_steps = static_cast<std::uint64_t>(cfg.integer("output.stop_after_steps", 0, 0, 1000000000000));
  return c;
}

std::string trajectory_fingerprint(const ConfigReader& cfg, const std::vector<std::string>& files) {
  toml::table t = cfg.resolved();
  for (const char* table : {"output", "measured", "health"}) t.erase(table);
  std::ostringstream s;
  s << t;  // toml++ prints doubles with max_digits10: equal text, equal values
  for (const std::string& f : files) {
    s << "\n# input file\n" << read_whole_file(f, "an input of " + cfg.source());  // its bytes, not its path: the same run from another folder matches
  }
  const std::string text = s.str();
  return hex64(fnv1a64(text.data(), text.size()));
}

JobCheckpoint::JobCheckpoint(std::string job, const std::string& dir, const CheckpointSettings& settings,
                             std::string inputs)
    : job_(std::move(job)), dir_(dir), path_(dir + "/checkpoint.bin"), settings_(settings), inputs_(std::move(inputs)),
      last_(JobClock::now()) {}

std::unique_ptr<Checkpoint> JobCheckpoint::read_previous(const std::string& config_source) const {
  if (!fs::is_regular_file(path_)) return nullptr;
  auto c = std::make_unique<Checkpoint>(read_checkpoint(path_));
  if (blob(*c, job_ + ".inputs") != inputs_)
    throw InputError(path_ + ": written for other inputs than " + config_source +
                     " (a key other than output.*, measured.* or health.*, or an input file, differs); remove it or "
                     "choose another --out to start afresh");
  return c;
}

const std::string& JobCheckpoint::blob(const Checkpoint& checkpoint, const std::string& name) const {
  const auto it = checkpoint.blobs.find(name);
  if (it == checkpoint.blobs.end())
    throw InputError(path_ + ": checkpoint lacks the " + job_ + " job's '" + name + "' record");
  return it->second;
}

CheckpointDue JobCheckpoint::due(std::uint64_t step) const {
  if (stop_requested() || (settings_.stop_after_steps > 0 && step == settings_.stop_after_steps))
    return CheckpointDue::write_and_stop;
  if ((settings_.interval > 0 && step % settings_.interval == 0) ||
      (settings_.seconds > 0.0 && seconds_since(last_) >= settings_.seconds))
    return CheckpointDue::write;
  return CheckpointDue::no;
}

namespace {
std::string this_build() { return std::string("grainlab ") + build_info::version + " (git " + build_info::git_revision + ")"; }
}  // namespace

std::string JobCheckpoint::other_writer_note(const Checkpoint& checkpoint) const {
  const auto it = checkpoint.blobs.find("writer");
  if (it != checkpoint.blobs.end() && it->second == this_build()) return "";
  const std::string writer = it == checkpoint.blobs.end() ? "an older build, which does not record its version"
                                                          : it->second;
  return " (the checkpoint was written by " + writer + ", this is " + this_build() +
         ": the job's saved state may have another layout; finish the run with the binary that wrote it, or start "
         "it anew in another directory)";
}

void JobCheckpoint::write(const Simulation& sim, CheckpointBlobs blobs) {
  blobs[job_ + ".inputs"] = inputs_;
  blobs["writer"] = this_build();
  write_checkpoint(path_, sim, blobs);
  last_ = JobClock::now();
}

int JobCheckpoint::stop(const Simulation& sim, JsonObject& manifest, ProgressReporter& reporter, JobStatus status,
                        double wall_seconds) const {
  manifest["status"] = "interrupted";
  manifest["exit_reason"] = stop_requested() ? "stop signal (SIGTERM/SIGINT); checkpoint written"
                                             : "output.stop_after_steps reached; checkpoint written";
  manifest["checkpoint_step"] = static_cast<std::int64_t>(sim.step_count());
  manifest["state_hash"] = hex64(sim.state_hash());
  manifest["wall_seconds"] = wall_seconds;
  manifest["interrupted_utc"] = utc_timestamp();
  write_json_file(dir_ + "/manifest.json", manifest);
  status.state = "checkpointed";
  status.step = sim.step_count();
  reporter.report(status);
  reporter.print("interrupted at step " + std::to_string(sim.step_count()) + ": checkpoint " + path_ +
                 " written; rerun the same command to resume");
  return kExitInterrupted;
}

void JobCheckpoint::remove() const {
  std::error_code ec;
  fs::remove(path_, ec);
}

std::string file_cursor(const std::string& path) {
  return BlobWriter().put(static_cast<std::uint64_t>(fs::file_size(path))).bytes();
}

void truncate_to_cursor(const std::string& path, const std::string& cursor, const std::string& checkpoint_path) {
  const auto bytes = BlobReader(cursor, checkpoint_path + " cursor of " + path).get<std::uint64_t>();
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec || size < bytes)
    throw InputError(path + ": shorter than the " + std::to_string(bytes) + " bytes recorded in " + checkpoint_path +
                     " (lost or edited); cannot resume");
  fs::resize_file(path, bytes);
}

void record_failure(const std::string& dir, JsonObject& manifest, ProgressReporter& reporter, JobStatus status,
                    const std::exception& error, double wall_seconds) {
  manifest["status"] = "failed";
  manifest["exit_reason"] = error.what();
  manifest["wall_seconds"] = wall_seconds;
  try {  // on a full disk this may fail too: the error that ended the run is the one to report
    write_json_file(dir + "/manifest.json", manifest);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "grainlab: warning: cannot record the failure in %s/manifest.json: %s\n", dir.c_str(), e.what());
  }
  status.state = "failed";
  status.last_error = error.what();
  reporter.report(status);
}

int end_interrupted(const std::string& dir, JsonObject& manifest, ProgressReporter& reporter, JobStatus status,
                    const StopRequested& stop, double wall_seconds) {
  manifest["status"] = "interrupted";
  manifest["exit_reason"] = stop.what();
  manifest["wall_seconds"] = wall_seconds;
  write_json_file(dir + "/manifest.json", manifest);
  status.state = "interrupted";
  status.last_error = stop.what();
  reporter.report(status);
  reporter.print(std::string("interrupted: ") + stop.what());
  return kExitInterrupted;
}

}  // namespace grainlab
