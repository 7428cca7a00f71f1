#pragma once
/// @file job_common.hpp
/// @brief What every job does with its run directory (ecosystem.md §12): refuse to recompute a finished
/// run, write the resolved config, start a manifest with the common fields, report progress on a
/// wall-clock interval, and resolve paths given in a config relative to the config file.
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "protocols/job.hpp"
#include "runtime/config.hpp"
#include "runtime/health.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

using JobClock = std::chrono::steady_clock;

inline double seconds_since(JobClock::time_point t0) {
  return std::chrono::duration<double>(JobClock::now() - t0).count();
}

/// 16 hex digits (state hashes in manifests).
std::string hex64(std::uint64_t v);

/// True if `dir/manifest.json` says the run finished.
bool run_directory_finished(const std::string& dir);

/// If the run directory holds a finished run, say so on stderr and return true (the job then returns 0).
bool report_if_finished(const std::string& dir);

/// A path from the config: absolute as given, relative ones against the config file's folder.
std::string config_relative_path(const ConfigReader& cfg, const std::string& path);

/// Create the run directory and write `config.resolved.toml` (defaults included).
void write_resolved_config(const ConfigReader& cfg, const std::string& dir);

/// A manifest with status "running" and the fields every job records: job, version, build type,
/// compiler, config, threads, units and sign convention, start time.
JsonObject start_manifest(const std::string& job, const ConfigReader& cfg, const JobOptions& opt);

/// Keys health.* (docs/config.md): the numerical health checks of a run.
HealthSettings read_health_settings(ConfigReader& cfg);

/// Formats seconds as "42 s", "3 min 12 s" or "1 h 05 min".
std::string format_duration(double seconds);

/// A job stopped on request (SIGTERM/SIGINT) at a point where it keeps no checkpoint (e.g. inside a
/// specimen build); the job catches it, marks the run "interrupted" and exits with kExitInterrupted.
struct StopRequested : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// What a job says about itself in `status.json` (ecosystem.md §6).
struct JobStatus {
  std::string state = "running";  ///< running | finished | failed | checkpointed | interrupted
  std::string stage;              ///< e.g. "box", "genesis rearrangement", "shear"
  double progress = 0.0;          ///< fraction 0..1 of the whole job (NaN: unknown → null)
  std::uint64_t step = 0;         ///< last simulation step
  std::string last_error;         ///< "" when none
};

/// Progress of a job: rate-limited lines on stderr ("[job] ...", at most one per `interval_s`, only when
/// `enabled`) and, once `set_status_file` named it, `status.json` rewritten atomically (write + rename) at
/// every `report` — whether or not lines are printed — so a sweep monitor needs only the file system.
/// Fields of status.json: job, state, stage, progress, step, wall_seconds (since the reporter was made),
/// pid, updated_utc, last_error.
class ProgressReporter {
 public:
  ProgressReporter(std::string job, bool enabled, double interval_s = 2.0)
      : job_(std::move(job)), enabled_(enabled), interval_(interval_s), t0_(JobClock::now()), last_(t0_) {}
  /// True when a report is due (and restarts the interval); independent of `enabled`.
  bool due();
  /// Print "[job] " + text + "\n" when enabled (callers check `due()` first for periodic lines).
  void print(const std::string& text) const;
  /// Write status.json here from now on (the run directory's "status.json").
  void set_status_file(std::string path) { status_path_ = std::move(path); }
  /// Rewrite status.json (no-op without a status file). Never throws: a full disk must not end the run.
  void report(const JobStatus& status) const;
  double wall_seconds() const { return seconds_since(t0_); }

 private:
  std::string job_;
  bool enabled_;
  double interval_;
  JobClock::time_point t0_;
  JobClock::time_point last_;
  std::string status_path_;
};

/// `status.json` of a run directory as JSON text (what ProgressReporter::report writes).
std::string status_json(const std::string& job, const JobStatus& status, double wall_seconds);

}  // namespace grainlab
