#pragma once
/// @file job_common.hpp
/// @brief What every job does with its run directory (ecosystem.md §12): refuse to recompute a finished
/// run, write the resolved config, start a manifest with the common fields, report progress on a
/// wall-clock interval, and resolve paths given in a config relative to the config file.
#include <chrono>
#include <cstdint>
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

/// Rate-limited progress lines on stderr ("[job] ..."), at most one per `interval_s`.
class ProgressReporter {
 public:
  ProgressReporter(std::string job, bool enabled, double interval_s = 2.0)
      : job_(std::move(job)), enabled_(enabled), interval_(interval_s), last_(JobClock::now()) {}
  /// True when a line is due (and restarts the interval).
  bool due();
  /// Print "[job] " + text + "\n" (unconditionally; callers check `due()` first).
  void print(const std::string& text) const;

 private:
  std::string job_;
  bool enabled_;
  double interval_;
  JobClock::time_point last_;
};

}  // namespace grainlab
