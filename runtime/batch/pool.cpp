#include "runtime/batch/pool.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "runtime/checkpoint.hpp"
#include "runtime/errors.hpp"
#include "runtime/json.hpp"

namespace grainlab::batch {

namespace fs = std::filesystem;

std::string manifest_status(const std::string& run_dir) {
  const std::string file = run_dir + "/manifest.json";
  if (!fs::exists(file)) return "";
  const Json m = read_json_object(file);
  const auto it = m.find("status");
  if (it == m.end() || !it->is_string())
    throw InputError(file + ": no \"status\" string (grainlab writes one in every manifest)");
  return it->get<std::string>();
}

std::vector<int> allowed_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof set, &set) != 0) return {0};
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
  return cpus;
}

std::string self_executable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot read /proc/self/exe: " + ec.message());
  return p.string();
}

double status_seconds_left(const std::string& run_dir, int pid) {
  try {
    const std::string file = run_dir + "/status.json";
    if (!fs::exists(file)) return NAN;
    const Json st = read_json_object(file);
    const auto p = st.find("pid"), state = st.find("state"), left = st.find("seconds_left");
    if (p == st.end() || !p->is_number_integer() || p->get<std::int64_t>() != pid) return NAN;
    if (state == st.end() || !state->is_string() || state->get<std::string>() != "running") return NAN;
    if (left == st.end() || !left->is_number()) return NAN;
    const double v = left->get<double>();
    return std::isfinite(v) ? v : NAN;
  } catch (const std::exception&) {  // replaced atomically, so only a file damaged outside grainlab: unknown
    return NAN;
  }
}

namespace {

pid_t start_child(const PoolJob& job, const std::vector<std::string>& args, const std::vector<int>& cpus) {
  fs::create_directories(job.run_dir);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed for run " + job.name);
  if (pid == 0) {
    // child: only async-signal-safe calls from here to exec
    // A pool that dies (even by SIGKILL) stops its runs as SIGTERM does: checkpoint, exit 75, resumed by a rerun.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(75);  // the pool died before prctl took effect
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : cpus) CPU_SET(c, &set);
    sched_setaffinity(0, sizeof set, &set);
    const int fd = ::open(job.log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      ::close(fd);
    }
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

/// manifest_status for the pool: a manifest that does not parse (damaged outside grainlab, which replaces it
/// atomically) fails its run, whose `grainlab run` refuses it naming the file in the run's log, not the pool.
std::string pool_status(const std::string& run_dir) {
  try {
    return manifest_status(run_dir);
  } catch (const InputError&) {
    return "unreadable";
  }
}

/// One line in the run's log between the output of its two processes (a failure to write it changes nothing).
void append_log_line(const std::string& log_file, const std::string& line) {
  std::ofstream log(log_file, std::ios::app);
  log << line << "\n";
}

}  // namespace

PoolReport run_pool(const std::vector<PoolJob>& jobs, const PoolOptions& opt) {
  using Clock = std::chrono::steady_clock;
  const std::vector<int> cpus = allowed_cpus();
  PoolReport rep;
  rep.outcomes.assign(jobs.size(), JobOutcome::not_started);
  rep.exit_codes.assign(jobs.size(), -1);
  for (const auto& j : jobs) {
    if (j.threads < 1 || static_cast<std::size_t>(j.threads) > cpus.size())
      throw InputError("run " + j.name + " needs " + std::to_string(j.threads) + " threads but this process may use " +
                       std::to_string(cpus.size()) + " CPU(s) (affinity mask)");
    rep.threads.push_back(j.threads);
  }
  std::vector<bool> cpu_busy(cpus.size(), false);
  // `promised`: the free CPUs set aside for a run that was asked to move (SIGTERM sent), empty otherwise.
  struct Running {
    std::size_t job;
    std::vector<std::size_t> slots, promised;
    Clock::time_point asked;
  };
  std::map<pid_t, Running> running;
  install_stop_signal_handlers();
  std::size_t next = 0;
  bool forwarded = false;
  Clock::time_point next_look = Clock::now();
  const auto take_cpus = [&](int n) {
    std::vector<std::size_t> got;
    for (std::size_t c = 0; c < cpus.size() && static_cast<int>(got.size()) < n; ++c)
      if (!cpu_busy[c]) got.push_back(c);
    if (static_cast<int>(got.size()) < n) got.clear();
    return got;
  };
  const auto launch = [&](std::size_t k, const std::vector<std::string>& argv, const std::vector<std::size_t>& slots) {
    std::vector<int> mine;
    for (std::size_t s : slots) {
      cpu_busy[s] = true;
      mine.push_back(cpus[s]);
    }
    const pid_t pid = start_child(jobs[k], argv, mine);
    running[pid] = {k, slots, {}, {}};
    return pid;
  };
  while (true) {
    // start what fits
    while (!stop_requested() && next < jobs.size() && static_cast<int>(running.size()) < opt.max_jobs) {
      const PoolJob& j = jobs[next];
      if (pool_status(j.run_dir) == "finished") {
        rep.outcomes[next] = JobOutcome::skipped_finished;
        ++next;
        continue;
      }
      const auto slots = take_cpus(j.threads);
      if (slots.empty()) break;  // wait for CPUs
      const pid_t pid = launch(next, j.argv, slots);
      if (!opt.quiet)
        std::fprintf(stderr, "[sweep] started %s (pid %d, %d thread(s))\n", j.name.c_str(), static_cast<int>(pid),
                     j.threads);
      ++next;
    }
    if (stop_requested() && !forwarded) {
      forwarded = true;
      rep.stopped = true;
      for (const auto& [pid, r] : running) kill(pid, SIGTERM);
      if (!opt.quiet)
        std::fprintf(stderr, "[sweep] stop signal: forwarded SIGTERM to %zu running run(s)\n", running.size());
    }
    // Free CPUs and no queued run to take them: ask the run with the most time left to move onto them. One move
    // at a time; status.json is read at most four times a second.
    const std::size_t free_cpus = static_cast<std::size_t>(std::count(cpu_busy.begin(), cpu_busy.end(), false));
    const bool moving =
        std::any_of(running.begin(), running.end(), [](const auto& r) { return !r.second.promised.empty(); });
    if (opt.rebalance && !stop_requested() && next == jobs.size() && free_cpus > 0 && !moving &&
        Clock::now() >= next_look) {
      next_look = Clock::now() + std::chrono::milliseconds(250);
      pid_t best = -1;
      double best_left = 0.0;
      for (const auto& [pid, r] : running) {
        if (!jobs[r.job].argv_for_threads) continue;
        const double left = status_seconds_left(jobs[r.job].run_dir, static_cast<int>(pid));
        if (!(left >= opt.rebalance_min_seconds)) continue;  // short, or unknown (NaN)
        if (best < 0 || left > best_left || (left == best_left && r.job < running.at(best).job)) {
          best = pid;
          best_left = left;
        }
      }
      if (best >= 0) {
        Running& r = running[best];
        r.promised = take_cpus(static_cast<int>(free_cpus));
        for (std::size_t s : r.promised) cpu_busy[s] = true;
        r.asked = Clock::now();
        kill(best, SIGTERM);
        if (!opt.quiet)
          std::fprintf(stderr, "[sweep] moving %s to %zu threads (%.0f s left): stopping pid %d at a checkpoint\n",
                       jobs[r.job].name.c_str(), r.slots.size() + r.promised.size(), best_left, static_cast<int>(best));
      }
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid <= 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const Running r = it->second;
    running.erase(it);
    const std::size_t k = r.job;
    const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
    rep.exit_codes[k] = rc;
    if (!r.promised.empty() && rc == kExitInterrupted && !stop_requested()) {
      // Stopped at a checkpoint because the pool asked: the same run again on its CPUs and the promised ones.
      std::vector<std::size_t> slots = r.slots;
      slots.insert(slots.end(), r.promised.begin(), r.promised.end());
      std::sort(slots.begin(), slots.end());
      const int n = static_cast<int>(slots.size());
      const double stop_seconds = std::chrono::duration<double>(Clock::now() - r.asked).count();
      append_log_line(jobs[k].log_file,
                      "[sweep] moved onto " + std::to_string(n) + " CPUs: resuming from the checkpoint");
      const pid_t moved = launch(k, jobs[k].argv_for_threads(n), slots);
      rep.threads[k] = n;
      ++rep.moves;
      if (!opt.quiet)
        std::fprintf(stderr, "[sweep] moved %s to %d threads (pid %d; stopped in %.1f s)\n", jobs[k].name.c_str(), n,
                     static_cast<int>(moved), stop_seconds);
      continue;
    }
    for (std::size_t s : r.slots) cpu_busy[s] = false;
    for (std::size_t s : r.promised) cpu_busy[s] = false;
    const std::string st = pool_status(jobs[k].run_dir);
    rep.outcomes[k] = rc == 0 && st == "finished" ? JobOutcome::finished
                      : rc == kExitInterrupted   ? JobOutcome::interrupted
                                                 : JobOutcome::failed;
    if (!opt.quiet)
      std::fprintf(stderr, "[sweep] %s: exit code %d, status %s (log %s)\n", jobs[k].name.c_str(), rc,
                   st.empty() ? "none" : st.c_str(), jobs[k].log_file.c_str());
  }
  for (JobOutcome o : rep.outcomes) {
    rep.skipped += o == JobOutcome::skipped_finished;
    rep.finished += o == JobOutcome::finished;
    rep.failed += o == JobOutcome::failed;
    rep.interrupted += o == JobOutcome::interrupted;
    rep.not_started += o == JobOutcome::not_started;
  }
  return rep;
}

}  // namespace grainlab::batch
