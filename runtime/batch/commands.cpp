#include "runtime/batch/commands.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "runtime/batch/collect.hpp"
#include "runtime/batch/emit.hpp"
#include "runtime/batch/plan.hpp"
#include "runtime/batch/pool.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/errors.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab::batch {

namespace fs = std::filesystem;

namespace {

std::vector<PoolJob> pool_jobs(const std::vector<RunSpec>& runs, const std::string& binary) {
  std::vector<PoolJob> jobs;
  for (const auto& r : runs) {
    PoolJob j{r.description, run_argv(r, binary), r.out_dir, r.out_dir + "/log.txt", r.threads, {}};
    j.argv_for_threads = [r, binary](int n) {  // the run's own argv, only `--threads` changed
      RunSpec moved = r;
      moved.threads = n;
      return run_argv(moved, binary);
    };
    jobs.push_back(std::move(j));
  }
  return jobs;
}

PoolOptions pool_options(const SweepPlan& plan, bool quiet) {
  PoolOptions o;
  o.max_jobs = plan.jobs;
  o.quiet = quiet;
  o.rebalance = plan.rebalance;
  o.rebalance_min_seconds = plan.rebalance_min_seconds;
  return o;
}

CollectTable write_collect(const std::string& dir) {
  CollectTable t = collect_sweep(dir);
  write_file_atomically((fs::path(dir) / "collect.tsv").string(), format_collect_tsv(t));
  write_collect_hdf5(t, (fs::path(dir) / "collect.h5").string());
  return t;
}

/// An exclusive flock on DIR/sweep.lock, held while the sweep runs. The descriptor is inherited by the runs the
/// pool starts, so the lock stays held until the last of them has exited, even if the pool itself was killed:
/// a second sweep on the directory is refused, never run beside the first. The kernel drops it when they are gone.
class SweepLock {
 public:
  explicit SweepLock(const std::string& dir) : path_((fs::path(dir) / "sweep.lock").string()) {
    fs::create_directories(dir);
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT, 0644);
    if (fd_ < 0) throw std::runtime_error(path_ + ": cannot open the sweep lock: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      std::string holder;
      char buf[32] = {};
      if (::pread(fd_, buf, sizeof buf - 1, 0) > 0) holder = std::string(buf).substr(0, std::string(buf).find('\n'));
      ::close(fd_);
      if (e != EWOULDBLOCK) throw std::runtime_error(path_ + ": cannot lock: " + std::strerror(e));
      throw InputError(dir + " is in use by another grainlab sweep" + (holder.empty() ? "" : " (pid " + holder + ")") +
                       " or by runs it started (lock " + path_ + "); wait for it to end or stop it with SIGTERM, " +
                       "then rerun this command to go on where it stopped");
    }
    // The pid only words the message of a refused second sweep: a failure to write it does not stop this one.
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) errno = 0;
  }
  ~SweepLock() { ::close(fd_); }
  SweepLock(const SweepLock&) = delete;
  SweepLock& operator=(const SweepLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace

int sweep_command(const SweepOptions& o) {
  if (!o.emit.empty() && o.emit != "slurm" && o.emit != "parallel")
    throw InputError("--emit '" + o.emit + "': choose slurm or parallel");
  SweepPlan plan = read_sweep_plan(o.plan_file);
  if (!o.out_dir.empty()) plan.out_dir = fs::absolute(o.out_dir).lexically_normal().string();
  if (o.jobs > 0) plan.jobs = o.jobs;
  if (o.threads > 0) plan.threads = o.threads;
  if (o.print_dir) {
    std::printf("%s\n", plan.out_dir.c_str());
    return 0;
  }
  const SweepLock lock(plan.out_dir);
  const RunTable table = expand_plan(plan);
  write_or_check_run_table(plan, table);
  const std::string binary = self_executable();
  if (!o.emit.empty()) {
    const auto files = o.emit == "slurm" ? emit_slurm(plan, table, binary, o.throttle > 0 ? o.throttle : plan.jobs)
                                       : emit_parallel(plan, table, binary);
    for (const auto& f : files) std::printf("%s\n", f.c_str());
    return 0;
  }
  write_command_lists(plan, table, binary);
  if (!o.quiet)
    std::fprintf(stderr, "[sweep] %s: %zu runs%s, %d at once x %d thread(s), %zu CPU(s) allowed, in %s\n",
                 plan.name.c_str(), table.runs.size(),
                 table.specimens.empty() ? "" : (" on " + std::to_string(table.specimens.size()) + " specimen(s)").c_str(),
                 plan.jobs, plan.threads, allowed_cpus().size(), plan.out_dir.c_str());
  if (o.dry_run) return 0;
  std::vector<bool> specimen_ok(table.specimens.size(), true);
  bool stopped = false;
  int failed = 0, skipped = 0, finished = 0;
  // Runs stopped by a signal of their own (not forwarded by this sweep): checkpointed, not finished, so the sweep
  // must not report success; it ends as a stopped sweep does, and a rerun resumes them.
  int interrupted = 0;
  int moves = 0;  // runs moved onto more CPUs (sweep.rebalance)
  if (!table.specimens.empty()) {
    const PoolReport r = run_pool(pool_jobs(table.specimens, binary), pool_options(plan, o.quiet));
    for (std::size_t i = 0; i < r.outcomes.size(); ++i)
      specimen_ok[i] = r.outcomes[i] == JobOutcome::finished || r.outcomes[i] == JobOutcome::skipped_finished;
    stopped = r.stopped;
    failed += r.failed;
    interrupted += r.interrupted;
    moves += r.moves;
  }
  std::vector<RunSpec> runnable;
  for (const auto& run : table.runs)
    if (run.specimen < 0 || specimen_ok[static_cast<std::size_t>(run.specimen)]) runnable.push_back(run);
    else ++failed;
  // With a specimen cache, the first run builds (and publishes) the specimen alone: runs started together
  // with it would each build the same specimen.
  std::vector<std::vector<RunSpec>> waves;
  if (plan.specimen_cache && plan.jobs > 1 && runnable.size() > 1) {
    waves.push_back({runnable.front()});
    waves.emplace_back(runnable.begin() + 1, runnable.end());
  } else {
    waves.push_back(runnable);
  }
  for (const auto& wave : waves) {
    if (stopped) break;
    const PoolReport r = run_pool(pool_jobs(wave, binary), pool_options(plan, o.quiet));
    stopped = r.stopped;
    failed += r.failed;
    skipped += r.skipped;
    finished += r.finished;
    interrupted += r.interrupted;
    moves += r.moves;
  }
  write_collect(plan.out_dir);
  if (!o.quiet)
    std::fprintf(stderr,
                 "[sweep] %s: %d finished now, %d were finished before (skipped), %d failed, %d interrupted%s%s; "
                 "%s/collect.tsv\n",
                 plan.name.c_str(), finished, skipped, failed, interrupted,
                 moves > 0 ? (", " + std::to_string(moves) + " move(s) onto more CPUs").c_str() : "",
                 stopped || interrupted > 0 ? ", stopped by a signal (rerun to resume)" : "", plan.out_dir.c_str());
  if (stopped || interrupted > 0) return kExitInterrupted;
  return failed > 0 ? 3 : 0;
}

int collect_command(const CollectOptions& o) {
  const CollectTable t = write_collect(o.dir);
  std::printf("%s\n", (fs::path(o.dir) / "collect.tsv").string().c_str());
  std::fprintf(stderr, "[collect] %zu run(s): %zu ended, %zu pending (not started, running or interrupted: listed "
               "without results)\n", t.rows, t.rows - t.pending, t.pending);
  if (!o.grainlearning.columns.empty()) {
    GrainLearningOptions gl = o.grainlearning;
    if (gl.out_dir.empty()) gl.out_dir = (fs::path(o.dir) / "grainlearning").string();
    const GrainLearningReport r = write_grainlearning_files(o.dir, gl);
    std::fprintf(stderr, "[collect] GrainLearning: %s: %zu of %zu samples, parameter table %s\n", r.folder.c_str(),
                 r.written, r.samples, fs::path(r.table).filename().string().c_str());
    if (r.written < r.samples)
      std::fprintf(stderr, "[collect] %zu run(s) not finished: GrainLearning expects a file pair per sample\n",
                   r.samples - r.written);
  }
  return 0;
}

}  // namespace grainlab::batch
