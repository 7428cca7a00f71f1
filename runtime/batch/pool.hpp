#pragma once
/// @file pool.hpp
/// @brief The local batch pool: runs `grainlab run` processes, at most k at once, each pinned to its own
/// t CPUs of this process's affinity mask; skips runs whose manifest says "finished"; SIGTERM/SIGINT to the
/// pool is forwarded to every running child (which checkpoints and exits 75), then the pool stops. With
/// `rebalance`, CPUs that free up when no queued run is left go to the running run with the most time left: the
/// pool stops it (SIGTERM: checkpoint, exit 75) and starts the same run again on more CPUs and threads, which
/// resumes it with bitwise the same results (docs/config.md, `sweep.rebalance`).
#include <functional>
#include <string>
#include <vector>

namespace grainlab::batch {

struct PoolJob {
  std::string name;
  std::vector<std::string> argv;  ///< argv[0] is the executable
  std::string run_dir;            ///< holds manifest.json; created before the start
  std::string log_file;           ///< stdout + stderr of the run, appended
  int threads = 1;                ///< CPUs pinned to it
  /// The argv of the same run with n threads (`--threads n`), for a move onto more CPUs; empty: never moved.
  std::function<std::vector<std::string>(int n)> argv_for_threads;
};

struct PoolOptions {
  int max_jobs = 1;  ///< runs at once
  bool quiet = false;
  /// Hand the CPUs of an ended run to the running run with the most time left when no queued run is left.
  bool rebalance = false;
  /// Move a run only when status.json says at least this many seconds are left (a move costs a checkpoint, a
  /// process start and a restore: seconds); an unknown time left never moves a run.
  double rebalance_min_seconds = 120.0;
};

enum class JobOutcome { skipped_finished, finished, failed, interrupted, not_started };

struct PoolReport {
  std::vector<JobOutcome> outcomes;  ///< per job
  std::vector<int> exit_codes;       ///< per job (-1 where not run)
  std::vector<int> threads;          ///< per job: threads of its last process (more than asked once moved)
  int skipped = 0, finished = 0, failed = 0, interrupted = 0, not_started = 0;
  int moves = 0;                     ///< restarts onto more CPUs (rebalance)
  bool stopped = false;              ///< a stop signal arrived
};

/// "status" of DIR/manifest.json ("" when there is none). InputError naming the file when it is not valid JSON
/// (read_json_object) or has no "status" string.
std::string manifest_status(const std::string& run_dir);

/// The CPUs this process may run on (sched_getaffinity), ascending.
std::vector<int> allowed_cpus();

/// Run the jobs, at most `max_jobs` at once (and no more than the CPUs allow: a job takes `threads` CPUs of
/// allowed_cpus() of its own). Throws InputError before starting anything if one job needs more CPUs than
/// the mask has. Progress lines go to stderr unless `quiet`. With `rebalance` a run may be moved onto more CPUs
/// (never more than the mask holds; threads only grow): a run that exits 75 after the pool's SIGTERM is started
/// again unless a stop signal arrived meanwhile; one that exits otherwise is reported as it ended.
PoolReport run_pool(const std::vector<PoolJob>& jobs, const PoolOptions& options);
inline PoolReport run_pool(const std::vector<PoolJob>& jobs, int max_jobs, bool quiet) {
  PoolOptions o;
  o.max_jobs = max_jobs;
  o.quiet = quiet;
  return run_pool(jobs, o);
}

/// Seconds left of the run in DIR as its status.json says, if that file was written by process `pid`, in state
/// "running", with a finite `seconds_left`; NaN otherwise (no file, another process's file, unreadable).
double status_seconds_left(const std::string& run_dir, int pid);

/// Absolute path of the running executable (/proc/self/exe).
std::string self_executable();

}  // namespace grainlab::batch
