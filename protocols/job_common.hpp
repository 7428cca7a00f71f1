#pragma once
/// @file job_common.hpp
/// @brief What every job does with its run directory (ecosystem.md §12): refuse to recompute a finished
/// run, write the resolved config, start a manifest with the common fields, report progress on a
/// wall-clock interval, resolve paths given in a config relative to the config file, and keep a
/// checkpoint that a rerun resumes from (ecosystem.md §5).
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "protocols/job.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/config.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/health.hpp"
#include "runtime/json.hpp"
#include "runtime/memory_budget.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

using JobClock = std::chrono::steady_clock;

inline double seconds_since(JobClock::time_point t0) {
  return std::chrono::duration<double>(JobClock::now() - t0).count();
}

/// 16 hex digits (state hashes in manifests).
std::string hex64(std::uint64_t v);

/// True if `dir/manifest.json` says the run finished; InputError naming the file when it does not parse.
bool run_directory_finished(const std::string& dir);

/// If the run directory holds a finished run of the same inputs, say so on stderr and return true (the job then
/// returns 0). A finished run whose config.resolved.toml gives another value to a key that `cfg` also has (other
/// than output.*, measured.*, health.*) is refused with an InputError naming the key: a rerun of a changed sweep
/// or calibration must not report a result made with other parameters as its own. Keys only one side has
/// (defaults added by a later grainlab) do not count.
bool report_if_finished(const std::string& dir, const ConfigReader& cfg);

/// A path from the config: absolute as given, relative ones against the config file's folder.
std::string config_relative_path(const ConfigReader& cfg, const std::string& path);

/// The sand of a job config: the asset named by `sand.file` (relative to the config; its path returned in
/// `path`), its grain size curve stretched to `sand.uniformity_coefficient` (Cu = d60/d10, (1, 20]) when that
/// key is given (runtime/grain_size.hpp with_uniformity_coefficient).
SandAsset load_job_sand(ConfigReader& cfg, std::string& path);

/// `<prefix>.compaction_contact`: the ball–ball contact set of the servo (compaction) stage of a preparation.
/// "packing" (default): `<prefix>.packing_friction` and `.packing_rolling_friction` (μ_pack, μr: the MMSP way of
/// setting the density, docs/physics.md §5.3); "test": the test's own set `test` (the study's simple-shear text:
/// compacted "after … contact model assignment"), which then replaces μ_pack and μr in `friction` and
/// `rolling_friction`. With "test", giving a packing friction key (or `extra_conflict`, e.g. a void-ratio target
/// that searches μ_pack) is an InputError: it would be ignored. Returns the choice.
std::string read_compaction_contact(ConfigReader& cfg, const std::string& prefix, const MaterialPair& test,
                                    double& friction, double& rolling_friction, const std::string& extra_conflict = "");

/// Refuse (InputError, exit 2) a job of `grains` particles whose estimated peak memory exceeds `opt.max_memory`,
/// or without it the memory available (runtime/memory_budget.hpp); called before the job allocates anything.
inline void require_job_memory(const std::string& job, std::size_t grains, const JobOptions& opt) {
  require_memory(job, grains, opt.max_memory, "--max-memory");
}

/// Create the run directory and write `config.resolved.toml` (defaults included).
void write_resolved_config(const ConfigReader& cfg, const std::string& dir);

/// A manifest with status "running" and the fields every job records: job, version, build type,
/// compiler, config, threads, units and sign convention, start time.
JsonObject start_manifest(const std::string& job, const ConfigReader& cfg, const JobOptions& opt);

/// The manifest fields of a run's grains: the sand asset's name, whether its grain size curve is assumed, the seed.
void set_sand_fields(JsonObject& manifest, const SandAsset& sand, std::uint64_t seed);

/// Keys health.* (docs/config.md): the numerical health checks of a run.
HealthSettings read_health_settings(ConfigReader& cfg);

/// Formats seconds as "42 s", "3 min 12 s" or "1 h 05 min".
std::string format_duration(double seconds);

/// Wall time left for a strain-controlled stage, s: the rate is measured over what *this process* did
/// (strain `reached` minus the strain `at_start` where it began or resumed, in `elapsed_s`), so a resumed
/// run is not credited with the strain of the runs before it. NaN while no strain has been gained.
double time_left_seconds(double reached, double at_start, double target, double elapsed_s);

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
  /// The run's own estimate of the wall time to its end, s, from the step loop's rate since this process
  /// started it (NaN: unknown → null, outside the step loop); the local pool reads it to move runs (pool.hpp).
  double seconds_left = NAN;
  std::string last_error;         ///< "" when none
};

/// Progress of a job: rate-limited lines on stderr ("[job] ...", at most one per `interval_s`, only when
/// `enabled`) and, once `set_status_file` named it, `status.json` rewritten atomically (write + rename) at
/// every `report` — whether or not lines are printed — so a sweep monitor needs only the file system.
/// Fields of status.json: job, state, stage, progress, step, seconds_left, wall_seconds (since the reporter was
/// made), pid, updated_utc, last_error.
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

// ---- checkpoint and resume (ecosystem.md §5, §6)

/// Keys output.checkpoint_seconds, output.checkpoint_interval and output.stop_after_steps (docs/config.md).
struct CheckpointSettings {
  double seconds = 600.0;              ///< wall time between periodic checkpoints, s (0: off)
  std::uint64_t interval = 0;          ///< simulation steps between periodic checkpoints (0: off)
  std::uint64_t stop_after_steps = 0;  ///< test hook: after this step behave as on SIGTERM (0: off)
};
/// `default_seconds`: output.checkpoint_seconds when the key is not given (the box job: 0, no wall-clock checkpoints).
CheckpointSettings read_checkpoint_settings(ConfigReader& cfg, double default_seconds = 600.0);

/// 16 hex digits over what fixes the trajectory of a run: every resolved key except output.*, measured.* and
/// health.* (they change what is written or checked, not the states), and the bytes of `files` (e.g. the sand
/// asset, whose values the config only names). A checkpoint resumes only a run with the same.
std::string trajectory_fingerprint(const ConfigReader& cfg, const std::vector<std::string>& files = {});

/// What the end of a step asks of a job's checkpoint.
enum class CheckpointDue {
  no,
  write,           ///< a periodic checkpoint (wall time or step interval)
  write_and_stop,  ///< a stop request (SIGTERM/SIGINT, or output.stop_after_steps): checkpoint, then exit 75
};

/// `<run dir>/checkpoint.bin` of a resumable job: the Simulation plus the job's named blobs, always with
/// "<job>.inputs" (the inputs fingerprint), so that a rerun of the same command resumes bitwise and a rerun with
/// other inputs is refused. Use: `read_previous` before the run directory is written; after every step
/// `due(step)`, `write` when it says so, and `stop` for write_and_stop; `remove` once the run has finished.
class JobCheckpoint {
 public:
  JobCheckpoint(std::string job, const std::string& dir, const CheckpointSettings& settings, std::string inputs);
  const std::string& path() const { return path_; }

  /// The checkpoint an earlier attempt of this run left, or null when there is none. Throws InputError when it
  /// is damaged or was written for other inputs than those of `config_source`.
  std::unique_ptr<Checkpoint> read_previous(const std::string& config_source) const;
  /// Blob `name` of a checkpoint (InputError naming the file when it lacks it).
  const std::string& blob(const Checkpoint& checkpoint, const std::string& name) const;
  /// "" when `checkpoint` was written by this build (its "writer" record: version and git revision), else a
  /// sentence naming both builds, for the message of a protocol state this build cannot read.
  std::string other_writer_note(const Checkpoint& checkpoint) const;

  CheckpointDue due(std::uint64_t step) const;
  /// Write crash-safely (runtime/checkpoint.hpp) with `blobs` and the inputs fingerprint; restarts the
  /// wall-clock interval.
  void write(const Simulation& sim, CheckpointBlobs blobs);
  /// End the run after the checkpoint of a stop request: manifest `DIR/manifest.json` "interrupted" (exit
  /// reason, checkpoint step, state hash), status.json "checkpointed" at `status`'s stage and progress, a line
  /// on the reporter. Returns kExitInterrupted.
  int stop(const Simulation& sim, JsonObject& manifest, ProgressReporter& reporter, JobStatus status,
           double wall_seconds) const;
  /// A finished run does not need it.
  void remove() const;

 private:
  std::string job_, dir_, path_;
  CheckpointSettings settings_;
  std::string inputs_;
  JobClock::time_point last_;
};

/// A file's size as a checkpoint blob: an output cursor, the bytes of the file that belong to the checkpointed
/// state (flushed rows of a SeriesWriter).
std::string file_cursor(const std::string& path);
/// A resumed run's side: cut `path` back to `cursor` (rows written after the checkpoint go). Throws InputError
/// when the file is shorter (lost or edited), naming `checkpoint_path`.
void truncate_to_cursor(const std::string& path, const std::string& cursor, const std::string& checkpoint_path);

/// Record a run that ends on an exception: manifest `DIR/manifest.json` "failed" with the message as exit reason and
/// the wall time, status.json "failed" with it as last_error. The caller rethrows (the CLI maps it to an exit code).
void record_failure(const std::string& dir, JsonObject& manifest, ProgressReporter& reporter, JobStatus status,
                    const std::exception& error, double wall_seconds);

/// End a run on StopRequested (a stop inside a specimen build, which keeps no checkpoint): manifest and
/// status.json "interrupted" with the reason. Returns kExitInterrupted.
int end_interrupted(const std::string& dir, JsonObject& manifest, ProgressReporter& reporter, JobStatus status,
                    const StopRequested& stop, double wall_seconds);

}  // namespace grainlab
