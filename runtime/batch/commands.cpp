#include "runtime/batch/commands.hpp"

#include <cstdio>
#include <cstdlib>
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

const char* const kBatchUsage =
    "       grainlab sweep PLAN.toml [--out DIR] [--jobs K] [--threads T] [--emit slurm|parallel] [--throttle N]\n"
    "                      [--dry-run] [--quiet]\n"
    "       grainlab collect DIR [--sim COL,COL,...] [--sim-dir D]\n"
    "       grainlab sensitivity DIR [--metrics NAME,NAME,...]\n"
    "       grainlab calibrate PLAN.toml [--out DIR] [--jobs K] [--threads T] [--quiet]\n";

namespace {

int positive_int(const std::string& option, const std::string& v) {
  char* end = nullptr;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || x < 1 || x > 4096)
    throw InputError(option + " '" + v + "': expected an integer in [1, 4096]");
  return static_cast<int>(x);
}

std::vector<PoolJob> pool_jobs(const std::vector<RunSpec>& runs, const std::string& binary) {
  std::vector<PoolJob> jobs;
  for (const auto& r : runs) jobs.push_back({r.description, run_argv(r, binary), r.out_dir, r.out_dir + "/log.txt", r.threads});
  return jobs;
}

void write_collect(const std::string& dir) {
  const CollectTable t = collect_sweep(dir);
  write_file_atomically((fs::path(dir) / "collect.tsv").string(), format_collect_tsv(t));
  write_collect_hdf5(t, (fs::path(dir) / "collect.h5").string());
}

}  // namespace

int sweep_command(const std::vector<std::string>& args) {
  std::string plan_file, out, emit;
  int jobs = 0, threads = 0, throttle = 0;
  bool dry = false, quiet = false;
  for (std::size_t k = 0; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&]() -> const std::string& {
      if (k + 1 >= args.size()) throw InputError("sweep: option " + a + " needs a value");
      return args[++k];
    };
    if (a == "--out") out = value();
    else if (a == "--jobs") jobs = positive_int(a, value());
    else if (a == "--threads") threads = positive_int(a, value());
    else if (a == "--throttle") throttle = positive_int(a, value());
    else if (a == "--emit") {
      emit = value();
      if (emit != "slurm" && emit != "parallel") throw InputError("--emit '" + emit + "': choose slurm or parallel");
    } else if (a == "--dry-run") dry = true;
    else if (a == "--quiet") quiet = true;
    else if (!a.empty() && a[0] == '-') throw InputError("sweep: unknown option '" + a + "'");
    else if (plan_file.empty()) plan_file = a;
    else throw InputError("sweep: more than one plan given ('" + plan_file + "', '" + a + "')");
  }
  if (plan_file.empty()) throw InputError("sweep: a plan file is required (grainlab sweep PLAN.toml)");
  SweepPlan plan = read_sweep_plan(plan_file);
  if (!out.empty()) plan.out_dir = fs::absolute(out).lexically_normal().string();
  if (jobs > 0) plan.jobs = jobs;
  if (threads > 0) plan.threads = threads;
  const RunTable table = expand_plan(plan);
  write_or_check_run_table(plan, table);
  const std::string binary = self_executable();
  if (!emit.empty()) {
    const auto files = emit == "slurm" ? emit_slurm(plan, table, binary, throttle > 0 ? throttle : plan.jobs)
                                       : emit_parallel(plan, table, binary);
    for (const auto& f : files) std::printf("%s\n", f.c_str());
    return 0;
  }
  write_command_lists(plan, table, binary);
  if (!quiet)
    std::fprintf(stderr, "[sweep] %s: %zu runs%s, %d at once x %d thread(s), %zu CPU(s) allowed, in %s\n",
                 plan.name.c_str(), table.runs.size(),
                 table.specimens.empty() ? "" : (" on " + std::to_string(table.specimens.size()) + " specimen(s)").c_str(),
                 plan.jobs, plan.threads, allowed_cpus().size(), plan.out_dir.c_str());
  if (dry) return 0;
  std::vector<bool> specimen_ok(table.specimens.size(), true);
  bool stopped = false;
  int failed = 0, skipped = 0, finished = 0;
  if (!table.specimens.empty()) {
    const PoolReport r = run_pool(pool_jobs(table.specimens, binary), plan.jobs, quiet);
    for (std::size_t i = 0; i < r.outcomes.size(); ++i)
      specimen_ok[i] = r.outcomes[i] == JobOutcome::finished || r.outcomes[i] == JobOutcome::skipped_finished;
    stopped = r.stopped;
    failed += r.failed;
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
    const PoolReport r = run_pool(pool_jobs(wave, binary), plan.jobs, quiet);
    stopped = r.stopped;
    failed += r.failed;
    skipped += r.skipped;
    finished += r.finished;
  }
  write_collect(plan.out_dir);
  if (!quiet)
    std::fprintf(stderr, "[sweep] %s: %d finished now, %d were finished before (skipped), %d failed%s; %s/collect.tsv\n",
                 plan.name.c_str(), finished, skipped, failed, stopped ? ", stopped by a signal (rerun to resume)" : "",
                 plan.out_dir.c_str());
  if (stopped) return kExitInterrupted;
  return failed > 0 ? 3 : 0;
}

int collect_command(const std::vector<std::string>& args) {
  std::string dir, sim, sim_dir;
  for (std::size_t k = 0; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&]() -> const std::string& {
      if (k + 1 >= args.size()) throw InputError("collect: option " + a + " needs a value");
      return args[++k];
    };
    if (a == "--sim") sim = value();
    else if (a == "--sim-dir") sim_dir = value();
    else if (!a.empty() && a[0] == '-') throw InputError("collect: unknown option '" + a + "'");
    else if (dir.empty()) dir = a;
    else throw InputError("collect: more than one directory given");
  }
  if (dir.empty()) throw InputError("collect: a sweep directory is required (grainlab collect DIR)");
  write_collect(dir);
  std::printf("%s\n", (fs::path(dir) / "collect.tsv").string().c_str());
  if (!sim.empty()) {
    std::vector<std::string> cols;
    std::size_t start = 0;
    while (start <= sim.size()) {
      const auto comma = sim.find(',', start);
      const std::string c = sim.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      if (c.empty()) throw InputError("--sim '" + sim + "': empty column name");
      cols.push_back(c);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    const std::string d = sim_dir.empty() ? (fs::path(dir) / "grainlearning").string() : sim_dir;
    const std::size_t n = write_grainlearning_files(dir, cols, d);
    std::fprintf(stderr, "[collect] %zu GrainLearning file pair(s) in %s\n", n, d.c_str());
  }
  return 0;
}

}  // namespace grainlab::batch
