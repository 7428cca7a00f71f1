// Reliability at scale (issue 24): atomic replacement of files by concurrent writers, full disks (a file-size
// limit, RLIMIT_FSIZE, stands for them: no root needed; as root, also a real ENOSPC on a tiny tmpfs) stopping a
// run with exit code 74 and a rerun resuming it bitwise, memory refusal before any work, stages that cannot
// converge ending with exit 4, the sweep lock and collect during a sweep.
#include <fcntl.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <thread>
#include <vector>

#include "runtime/atomic_file.hpp"
#include "runtime/batch/collect.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/errors.hpp"
#include "runtime/memory_budget.hpp"
#include "runtime/output/hdf5.hpp"
#include "runtime/run_directory.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using namespace grainlab::testing;
namespace fs = std::filesystem;

namespace {

/// Files of a folder (names only).
std::set<std::string> names_in(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

/// Lowers this process's file-size limit (soft RLIMIT_FSIZE) for its lifetime, with SIGXFSZ ignored so that a
/// write past it fails with EFBIG — a full disk as a writer sees it.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    REQUIRE(getrlimit(RLIMIT_FSIZE, &saved_) == 0);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit r = saved_;
    r.rlim_cur = bytes;
    REQUIRE(setrlimit(RLIMIT_FSIZE, &r) == 0);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &saved_);
    std::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit saved_{};
  void (*old_handler_)(int) = SIG_DFL;
};

/// Message of the DiskFullError `f` throws.
template <class F>
std::string disk_full_error(F&& f) {
  return message_of<DiskFullError>(std::forward<F>(f), "a DiskFullError");
}

/// `grainlab ARGS` in a child whose file-size limit is `limit_bytes` (0: none); stderr to `stderr_file`.
int run_grainlab_with_file_limit(const std::string& args, const std::string& stderr_file, rlim_t limit_bytes) {
  const std::string cmd = quoted(GRAINLAB_BINARY) + " " + args + " >/dev/null 2>" + quoted(stderr_file);
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    if (limit_bytes > 0) {
      rlimit r{};
      getrlimit(RLIMIT_FSIZE, &r);
      r.rlim_cur = limit_bytes;
      setrlimit(RLIMIT_FSIZE, &r);
      std::signal(SIGXFSZ, SIG_IGN);  // inherited through exec: the write fails with EFBIG instead
    }
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  REQUIRE(waitpid(child, &status, 0) == child);
  return exit_code(status);
}

/// The box job of the full-disk tests, run undisturbed (series row every step so that series.tsv outgrows the
/// checkpoint): its series and state hash, and the size of its checkpoint half-way.
struct ReferenceRun {
  std::string cfg, args, series, hash;
  std::uintmax_t checkpoint_bytes = 0;
};

ReferenceRun reference_run(const TempDir& dir) {
  ReferenceRun r;
  write_small_packing(dir.file("packing.txt"));
  r.cfg = dir.file("box.toml");
  write_text(r.cfg, small_box_config(1200, "checkpoint_interval = 100\n"));
  r.args = "run " + testing::quoted(r.cfg) + " --quiet --set output.series_interval=1";
  const std::string a = dir.file("a"), err = dir.file("err");
  REQUIRE(run_grainlab(r.args + " --threads 1 --out " + quoted(a), err) == 0);
  r.series = read_text(a + "/series.tsv");
  r.hash = json_value(read_text(a + "/manifest.json"), "state_hash");
  REQUIRE(!r.hash.empty());
  // A finished run removes its checkpoint: take the checkpoint's size from the same run stopped half-way.
  const std::string half = dir.file("half");
  REQUIRE(run_grainlab(r.args + " --threads 1 --out " + quoted(half) + " --set output.stop_after_steps=600", err) ==
          75);
  r.checkpoint_bytes = fs::file_size(half + "/checkpoint.bin");
  INFO("series " << r.series.size() << " bytes, checkpoint " << r.checkpoint_bytes << " bytes");
  REQUIRE(r.series.size() > 2 * r.checkpoint_bytes);
  return r;
}

/// What a run stopped by a full disk leaves in `b` (exit 74, the file named, no temporary, complete rows a prefix
/// of the reference's); then `resume` (space freed) runs the same command again, which must end bitwise like it.
void check_disk_full_run(int rc, const std::string& message, const std::string& b, const ReferenceRun& ref,
                         const std::string& file) {
  INFO(message);
  REQUIRE(rc == kExitDiskFull);
  CHECK(contains(message, "disk full"));
  CHECK(contains(message, file));
  CHECK(contains(message, "bytes needed"));
  CHECK(json_value(read_text(b + "/manifest.json"), "status") == "\"failed\"");
  for (const std::string& f : names_in(b))
    CHECK((f == "manifest.json" || f == "status.json" || f == "config.resolved.toml" || f == "series.tsv" ||
           f == "checkpoint.bin"));
  if (fs::exists(b + "/checkpoint.bin")) {
    const Checkpoint k = read_checkpoint(b + "/checkpoint.bin");
    CHECK(k.simulation.step_count() % 100 == 0);
    CHECK(k.simulation.step_count() > 0);
  }
  const std::string series_b = read_text(b + "/series.tsv");
  const std::string complete = series_b.substr(0, series_b.rfind('\n') + 1);
  CHECK(ref.series.compare(0, complete.size(), complete) == 0);
}

}  // namespace

TEST_CASE("read_whole_file: every byte back, and a file that cannot be read named as input or as the program's own",
          "[reliability]") {
  TempDir dir("read_whole");
  const std::string bytes = std::string("a\0b\r\n\xff", 6) + std::string(70000, 'z');  // no final newline
  write_file_atomically(dir.file("data.bin"), bytes);
  CHECK(read_whole_file(dir.file("data.bin")) == bytes);
  write_file_atomically(dir.file("empty"), "");
  CHECK(read_whole_file(dir.file("empty")).empty());
  const std::string missing = dir.file("missing.json");
  CHECK_THROWS_AS(read_whole_file(missing, "the JSON file"), InputError);
  CHECK_THROWS_WITH(read_whole_file(missing, "the JSON file"),
                    Catch::Contains(missing + ": cannot read the JSON file") && Catch::Contains("No such file"));
  bool input_error = false;
  try {
    read_whole_file(missing, "the copy", FileOrigin::own);
  } catch (const InputError&) {
    input_error = true;
  } catch (const std::runtime_error& e) {
    CHECK(testing::contains(e.what(), missing + ": cannot read the copy"));
  }
  CHECK_FALSE(input_error);
}

TEST_CASE("atomic writes: concurrent writers never leave a torn or mixed file, nor a temporary", "[reliability]") {
  TempDir dir("atomic");
  const std::string path = dir.file("manifest.json");
  // Two writers of different lengths and letters; a reader must only ever see one whole version.
  const std::string a(150000, 'a'), b(90000, 'b');
  write_file_atomically(path, a);
  std::atomic<bool> done{false};
  std::atomic<int> reads{0}, bad{0};
  std::thread reader([&] {
    while (!done) {
      const std::string s = read_text(path);
      ++reads;
      if (s != a && s != b) ++bad;
    }
  });
  auto writer = [&](const std::string& content) {
    for (int k = 0; k < 40; ++k) write_file_atomically(path, content);
  };
  std::thread wa(writer, a), wb(writer, b);
  wa.join();
  wb.join();
  done = true;
  reader.join();
  INFO(reads << " reads");
  CHECK(reads > 0);
  CHECK(bad == 0);
  CHECK(names_in(dir.path()) == std::set<std::string>{"manifest.json"});
  // A folder that does not exist: a plain error naming the file, nothing created.
  CHECK_THROWS_AS(write_file_atomically(dir.file("no/such/file.txt"), "x"), std::runtime_error);
}

TEST_CASE("full disk: every writer refuses with DiskFullError naming the file, keeps the old content and no "
          "temporary",
          "[reliability]") {
  TempDir dir("disk_full");
  const std::string path = dir.file("status.json");
  write_file_atomically(path, "old\n");
  const std::string big(200000, 'x');
  {
    FileSizeLimit limit(64 * 1024);
    const std::string m = disk_full_error([&] { write_file_atomically(path, big); });
    CHECK(contains(m, "status.json"));
    CHECK(contains(m, "200000 bytes needed"));
    // series rows: the row that does not fit throws
    const std::string series = dir.file("series.tsv");
    SeriesWriter w(series, {{"step", "-"}, {"stress", "Pa"}});
    const std::string m2 = disk_full_error([&] {
      for (int k = 0; k < 100000; ++k) w.write_row({static_cast<double>(k), 1.0e5 + k});
    });
    CHECK(contains(m2, "series.tsv"));
  }
  // A pending HDF5 file (results.h5) whose data does not fit: in a child, because HDF5 cannot close a file whose
  // writes were refused and crashes at exit (the CLI leaves with _Exit after a DiskFullError for that reason).
  const std::string results = dir.file("results.h5");
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    FileSizeLimit limit(64 * 1024);
    int code = 1;
    try {
      hdf5::File f = hdf5::File::create_pending(results);
      f.write("big", std::vector<double>(50000, 1.0));
      f.commit();
    } catch (const DiskFullError& e) {
      code = std::string(e.what()).find("results.h5") != std::string::npos ? 0 : 2;
    } catch (...) {
      code = 3;
    }
    std::_Exit(code);
  }
  int status = 0;
  REQUIRE(waitpid(child, &status, 0) == child);
  CHECK(exit_code(status) == 0);  // 1: nothing thrown, 2: the message lacks the file, 3: another error
  CHECK_FALSE(fs::exists(results));
  CHECK(read_text(path) == "old\n");
  CHECK(names_in(dir.path()) == std::set<std::string>{"status.json", "series.tsv"});
}

TEST_CASE("full disk: a run stopped by a file-size limit exits 74 naming the file, keeps its last checkpoint, and a "
          "rerun without the limit ends bitwise like an undisturbed run",
          "[reliability][checkpoint]") {
  TempDir dir("disk_full_run");
  const ReferenceRun ref = reference_run(dir);
  const std::string err = dir.file("err");
  struct Case {
    const char* name;
    rlim_t limit;
    const char* file;  // the file the message must name
    bool checkpoint_kept;
  } cases[] = {
      {"series outgrows the limit", static_cast<rlim_t>((ref.series.size() + ref.checkpoint_bytes) / 2), "series.tsv",
       true},
      {"the first checkpoint does not fit", static_cast<rlim_t>(ref.checkpoint_bytes - 2000), "checkpoint.bin", false}};
  for (const Case& c : cases) {
    SECTION(c.name) {
      const std::string b = dir.file("b");
      const int rc = run_grainlab_with_file_limit(ref.args + " --threads 1 --out " + quoted(b), err, c.limit);
      check_disk_full_run(rc, read_text(err), b, ref, c.file);
      CHECK(fs::exists(b + "/checkpoint.bin") == c.checkpoint_kept);
      // space freed: the same command resumes (or restarts) and ends bitwise like run a
      REQUIRE(run_grainlab_with_file_limit(ref.args + " --threads 2 --out " + quoted(b), err, 0) == 0);
      CHECK(json_value(read_text(b + "/manifest.json"), "state_hash") == ref.hash);
      CHECK(read_text(b + "/series.tsv") == ref.series);
    }
  }
}

TEST_CASE(
    "full disk: on a tiny tmpfs (as root) a run stops with exit 74 naming the file, and after the tmpfs grows "
    "the same command ends bitwise like an undisturbed run",
    "[reliability][checkpoint]") {
  // A real ENOSPC from a real file system; needs root and a kernel that lets this container mount tmpfs.
  if (::geteuid() != 0) {
    WARN("skipped: not root, cannot mount a tmpfs (the file-size-limit test above covers the same paths)");
    return;
  }
  TempDir dir("disk_full_tmpfs");
  const std::string mnt = dir.file("mnt");
  fs::create_directories(mnt);
  // tmpfs counts whole pages; the size is set below from the reference run, first a probe that mounting works.
  if (::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=1m") != 0) {
    WARN("skipped: mount -t tmpfs refused here (" << std::strerror(errno) << ")");
    return;
  }
  struct Unmount {
    std::string path;
    ~Unmount() { ::umount2(path.c_str(), MNT_DETACH); }
  } unmount{mnt};
  const ReferenceRun ref = reference_run(dir);
  const std::string err = dir.file("err");
  // Room for the small files and two checkpoints (the new one is written beside the old) and a third of the series.
  const std::size_t page = 4096, small_files = 8 * page;
  const std::size_t size = (2 * ref.checkpoint_bytes + ref.series.size() / 3 + small_files + page - 1) / page * page;
  REQUIRE(::mount("tmpfs", mnt.c_str(), "tmpfs", MS_REMOUNT, ("size=" + std::to_string(size)).c_str()) == 0);
  const std::string b = mnt + "/b";
  const int rc = run_grainlab(ref.args + " --threads 1 --out " + quoted(b), err);
  const std::string message = read_text(err);
  INFO("tmpfs of " << size << " bytes");
  check_disk_full_run(rc, message, b, ref, b + "/");
  // space freed: the same command resumes (or restarts) and ends bitwise like run a
  REQUIRE(::mount("tmpfs", mnt.c_str(), "tmpfs", MS_REMOUNT, "size=64m") == 0);
  REQUIRE(run_grainlab(ref.args + " --threads 2 --out " + quoted(b), err) == 0);
  CHECK(json_value(read_text(b + "/manifest.json"), "state_hash") == ref.hash);
  CHECK(read_text(b + "/series.tsv") == ref.series);
}

TEST_CASE("memory: sizes parse, the available memory is found, a job that cannot fit is refused before any work",
          "[reliability][input]") {
  CHECK(parse_memory_size("1000000", "--max-memory") == 1000000u);
  CHECK(parse_memory_size("64k", "--max-memory") == 65536u);
  CHECK(parse_memory_size("512M", "--max-memory") == 512ull << 20);
  CHECK(parse_memory_size("1.5GiB", "--max-memory") == 3ull << 29);
  CHECK(parse_memory_size("2G", "--max-memory") == 2ull << 30);
  for (const char* bad : {"", "0", "-1G", "12x", "G", "1e400", "5 G"})
    CHECK(contains(input_error([&] { parse_memory_size(bad, "--max-memory"); }), "--max-memory"));
  const AvailableMemory m = available_memory();
  INFO(m.source);
  CHECK(m.bytes > (16ull << 20));
  CHECK(estimated_peak_bytes(100000) > estimated_peak_bytes(1000));

  TempDir dir("memory");
  write_small_packing(dir.file("packing.txt"));
  const std::string cfg = dir.file("box.toml");
  write_text(cfg, small_box_config(50));
  const std::string out = dir.file("run"), err = dir.file("err");
  CHECK(run_grainlab("run " + quoted(cfg) + " --quiet --out " + quoted(out) + " --max-memory 1M", err) == 2);
  const std::string message = read_text(err);
  INFO(message);
  CHECK(contains(message, "216 grains"));
  CHECK(contains(message, "--max-memory"));
  CHECK_FALSE(fs::exists(out));  // refused before anything is written
  CHECK(run_grainlab("run " + quoted(cfg) + " --quiet --out " + quoted(out) + " --max-memory 3q", err) == 2);
  CHECK(contains(read_text(err), "--max-memory '3q'"));
  // the same small genesis job is refused at 1 MiB, not at the default (what this machine has)
  const std::string tx = small_triaxial_config(dir);
  CHECK(run_grainlab("run " + quoted(tx) + " --quiet --out " + quoted(out) + " --max-memory 1M", err) == 2);
  CHECK(contains(read_text(err), "triaxial job of"));
  CHECK(run_grainlab("run " + quoted(cfg) + " --quiet --out " + quoted(out) + " --max-memory 4G", err) == 0);
}

TEST_CASE("stages that cannot converge end with exit code 4 and a message naming the criterion, within their step "
          "limit, for every stage type",
          "[reliability][convergence]") {
  TempDir dir("no_convergence");
  const std::string sand = std::string(GRAINLAB_SOURCE_DIR) + "/assets/cuxhaven_sand.toml";
  const std::string oedometer = std::string(GRAINLAB_SOURCE_DIR) + "/assets/oedometer/small_test.toml";
  const std::string shear = std::string(GRAINLAB_SOURCE_DIR) + "/assets/simple_shear/tiny.toml";
  const std::string genesis = dir.file("genesis.toml");
  write_text(genesis, "[job]\nkind = \"genesis\"\nseed = 3\n[sand]\nfile = \"" + sand +
                          "\"\n[genesis]\nfinal_edge = 1.95e-3\nexpected_void_ratio = 0.6\npacking_friction = 0.03\n");
  const std::string triaxial = small_triaxial_config(dir);
  const std::string fast_oedometer = " --set oedometer.scale=16 --set oedometer.genesis_max_wall_speed=1.0";
  const struct {
    const char* name;
    std::string args;
    std::vector<std::string> expected;  // in the message on stderr
  } cases[] = {
      // genesis in a cube: the rearrangement (overlap criterion) or the servo stage (stress error, R_avg)
      {"genesis job", quoted(genesis) + " --set genesis.max_steps_per_stage=300", {"300 steps", "stage "}},
      // an impossible stress tolerance: the contraction servo can never meet it
      {"genesis job, impossible servo tolerance",
       quoted(genesis) + " --set genesis.stress_tolerance=1e-12 --set genesis.max_steps_per_stage=3000",
       {"stress error", "tolerance", "step limit of 3000 steps"}},
      {"triaxial specimen", quoted(triaxial) + " --set genesis.max_steps_per_stage=300",
       {"protocol criterion not reached", "specimen genesis: stage ", "300 steps"}},
      {"oedometer cylinder genesis", quoted(oedometer) + fast_oedometer +
                                          " --set oedometer.genesis_max_steps_per_stage=300",
       {"protocol criterion not reached", "genesis", "300 steps"}},
      {"oedometer loading stage", quoted(oedometer) + fast_oedometer + " --set oedometer.max_steps_per_stage=50",
       {"protocol criterion not reached", "step limit of 50 steps", "stress error"}},
      {"simple shear preparation", quoted(shear) + " --set shear.max_steps_per_stage=300",
       {"protocol criterion not reached", "specimen preparation", "300 steps"}},
  };
  for (const auto& c : cases) {
    SECTION(c.name) {
      const std::string out = dir.file("run"), err = dir.file("err");
      const auto t0 = std::chrono::steady_clock::now();
      const int rc = run_grainlab("run " + c.args + " --quiet --threads 1 --out " + quoted(out), err);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const std::string message = read_text(err);
      INFO(c.name << " (" << seconds << " s): " << message);
      CHECK(rc == 4);
      for (const std::string& e : c.expected) CHECK(contains(message, e));
      CHECK(json_value(read_text(out + "/manifest.json"), "status") == "\"failed\"");
      CHECK(seconds < 60.0);
    }
  }
}

namespace {

/// A sweep of `runs` box runs of `steps` steps on the small packing (1 thread each, `jobs` at once).
std::string write_tiny_sweep(const TempDir& dir, int runs, std::uint64_t steps, int jobs) {
  write_small_packing(dir.file("packing.txt"));
  write_text(dir.file("box.toml"), small_box_config(steps));
  std::string speeds;
  for (int k = 0; k < runs; ++k) speeds += (k ? ", " : "") + std::to_string(0.01 + 0.0005 * k);
  write_text(dir.file("plan.toml"), "[sweep]\nconfig = \"box.toml\"\ndesign = \"grid\"\nname = \"box\"\njobs = " +
                                        std::to_string(jobs) + "\nthreads = 1\nout = \"sweep\"\n"
                                        "set = [\"output.checkpoint_seconds=0.05\"]\n"
                                        "[sweep.parameters.v]\nkey = \"box.wall_speed\"\nvalues = [" + speeds + "]\n");
  return dir.file("plan.toml");
}

/// Direct children of `pid` (/proc/PID/task/PID/children): the runs a sweep pool started, never anyone else's.
std::vector<pid_t> children_of(pid_t pid) {
  std::vector<pid_t> out;
  std::ifstream in("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/children");
  for (long c; in >> c;) out.push_back(static_cast<pid_t>(c));
  return out;
}

pid_t start_sweep(const std::string& plan, const std::string& log) {
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 2);
    execl(GRAINLAB_BINARY, GRAINLAB_BINARY, "sweep", plan.c_str(), "--quiet", static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

}  // namespace

TEST_CASE("sweep lock: a second sweep on a directory in use is refused, and collect during a sweep lists only ended "
          "runs and says how many are pending, and a run stopped by its own signal keeps the sweep from exit 0",
          "[reliability][batch]") {
  TempDir dir("sweep_lock");
  const std::string plan = write_tiny_sweep(dir, 4, 15000, 1);
  const std::string sweep = dir.file("sweep");
  const pid_t first = start_sweep(plan, dir.file("sweep1.log"));
  // As soon as the first run says it is running (its stop handler is then installed), stop it with a signal of its
  // own, as a scheduler would: it checkpoints, and the sweep, which goes on with the others, must not end with 0.
  const std::string status_file = sweep + "/runs/box_0/status.json";
  const auto t0 = std::chrono::steady_clock::now();
  pid_t run0 = 0;
  while (run0 == 0 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    const std::string st = read_text(status_file);
    if (json_value(st, "state") == "\"running\"") run0 = static_cast<pid_t>(std::stol(json_value(st, "pid")));
    else std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  REQUIRE(run0 > 0);
  const std::vector<pid_t> runs = children_of(first);
  REQUIRE(std::find(runs.begin(), runs.end(), run0) != runs.end());  // only a child of our own sweep is signalled
  REQUIRE(kill(run0, SIGTERM) == 0);
  // the first sweep holds the lock while it runs the next runs
  const std::string err = dir.file("err");
  CHECK(run_grainlab("sweep " + quoted(plan), err) == 2);
  const std::string refused = read_text(err);
  INFO(refused);
  CHECK(contains(refused, "in use by another grainlab sweep (pid " + std::to_string(first) + ")"));
  CHECK(contains(refused, "sweep.lock"));
  // collect while it runs: every row, numbers only for runs that have ended
  REQUIRE(run_grainlab("collect " + quoted(sweep), err) == 0);
  const std::string said = read_text(err);
  INFO(said);
  CHECK(contains(said, "[collect] 4 run(s): "));
  CHECK_FALSE(contains(said, " 0 pending"));
  const batch::CollectTable t = batch::collect_sweep(sweep);
  const auto* status = t.find("status");
  REQUIRE(status != nullptr);
  const auto* threads = t.find("threads");  // every manifest has it from its start
  for (std::size_t r = 0; r < t.rows; ++r) {
    INFO(status->texts[r]);
    if (batch::run_pending(status->texts[r])) {
      if (threads) CHECK(std::isnan(threads->numbers[r]));
    } else {
      CHECK(status->texts[r] == "finished");
      REQUIRE(threads != nullptr);
      CHECK(threads->numbers[r] == 1.0);
    }
  }
  int st = 0;
  REQUIRE(waitpid(first, &st, 0) == first);
  CHECK(exit_code(st) == kExitInterrupted);
  CHECK(json_value(read_text(sweep + "/runs/box_0/manifest.json"), "status") == "\"interrupted\"");
  // the lock went with the sweep: the same command resumes that run and finds every other finished
  REQUIRE(run_grainlab("sweep " + quoted(plan), err) == 0);
  REQUIRE(run_grainlab("collect " + quoted(sweep), err) == 0);
  CHECK(contains(read_text(err), "4 ended, 0 pending"));
}

TEST_CASE("sweep under fire: a sweep of 100 runs whose pool and runs are killed at random finishes every run "
          "exactly once, bitwise like an undisturbed sweep, and collect never lists a partial run",
          "[reliability][batch][sweep_fire]") {
  constexpr int kRuns = 100;
  constexpr std::uint64_t kSteps = 1000;
  TempDir calm("fire_calm"), fire("fire");
  const std::string plan_calm = write_tiny_sweep(calm, kRuns, kSteps, 2);
  const std::string plan_fire = write_tiny_sweep(fire, kRuns, kSteps, 2);
  const std::string err = calm.file("err");
  const auto t0 = std::chrono::steady_clock::now();
  REQUIRE(run_grainlab("sweep " + quoted(plan_calm) + " --quiet", err) == 0);
  const double calm_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::mt19937_64 rng(20261220);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::string sweep = fire.file("sweep");
  int faults = 0, pool_kills = 0, pool_terms = 0, run_kills = 0, run_terms = 0, refused = 0, attempts = 0;
  int collects = 0;
  std::size_t partial_listed = 0;
  const auto check_collect = [&] {
    if (!fs::is_regular_file(sweep + "/runs.tsv")) return;
    const batch::CollectTable t = batch::collect_sweep(sweep);
    const auto* status = t.find("status");
    const auto* steps = t.find("steps");
    ++collects;
    for (std::size_t r = 0; r < t.rows; ++r)
      if (!batch::run_pending(status->texts[r]) && (!steps || steps->numbers[r] != static_cast<double>(kSteps)))
        ++partial_listed;
  };
  bool done = false;
  const auto t_fire = std::chrono::steady_clock::now();
  while (!done && std::chrono::steady_clock::now() - t_fire < std::chrono::seconds(150)) {
    ++attempts;
    const std::string log = fire.file("sweep_" + std::to_string(attempts) + ".log");
    const pid_t pool = start_sweep(plan_fire, log);
    // Faults at random moments until the pool is hit; a run killed leaves the pool going (it reruns the run at
    // its next start). After 40 starts the sweep is left alone, so that it surely ends.
    int status = 0;
    bool pool_hit = false;
    pid_t ended = 0;
    while (!pool_hit) {
      const double wait_s = attempts < 40 ? 0.05 + 0.3 * u(rng) : 600.0;
      const auto t_wait = std::chrono::steady_clock::now();
      while ((ended = waitpid(pool, &status, WNOHANG)) == 0 &&
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t_wait).count() < wait_s)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      if (ended != 0) break;
      const double what = u(rng);
      const std::vector<pid_t> runs = children_of(pool);
      if (what < 0.5 && !runs.empty()) {  // a run of this pool, never another process
        const pid_t victim = runs[static_cast<std::size_t>(u(rng) * runs.size()) % runs.size()];
        const bool hard = u(rng) < 0.5;
        kill(victim, hard ? SIGKILL : SIGTERM);
        ++(hard ? run_kills : run_terms);
      } else {
        const bool hard = what < 0.75;
        kill(pool, hard ? SIGKILL : SIGTERM);
        ++(hard ? pool_kills : pool_terms);
        pool_hit = true;
      }
      ++faults;
      check_collect();
    }
    if (ended == 0) REQUIRE(waitpid(pool, &status, 0) == pool);
    const bool exited = WIFEXITED(status);
    if (exited && WEXITSTATUS(status) == 0) done = true;
    if (exited && WEXITSTATUS(status) == 2) {
      // refused: the runs of a killed pool still hold the sweep lock while they checkpoint and stop
      REQUIRE(contains(read_text(log), "in use by another grainlab sweep"));
      ++refused;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    check_collect();
  }
  const double fire_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_fire).count();
  // Numbers for docs/validation.md (Reliability).
  std::printf("sweep under fire: %d runs, %d faults (pool SIGKILL %d, pool SIGTERM %d, run SIGKILL %d, run SIGTERM %d), "
              "%d sweep starts (%d refused by the lock), %d collects during the sweep, %zu partial rows listed; "
              "undisturbed %.1f s, under fire %.1f s\n",
              kRuns, faults, pool_kills, pool_terms, run_kills, run_terms, attempts, refused, collects, partial_listed,
              calm_seconds, fire_seconds);
  REQUIRE(done);
  CHECK(faults >= 20);
  CHECK(partial_listed == 0);
  int lost = 0, twice = 0, differ = 0, silent = 0;
  for (int k = 0; k < kRuns; ++k) {
    char name[16];
    std::snprintf(name, sizeof name, "box_%03d", k);
    const std::string a = calm.file("sweep/runs/") + name, b = sweep + "/runs/" + name;
    INFO(b);
    REQUIRE(fs::is_directory(a));
    const std::string ma = read_text(a + "/manifest.json"), mb = read_text(b + "/manifest.json");
    const bool finished = json_value(mb, "status") == "\"finished\"";
    const bool same = json_value(ma, "state_hash") == json_value(mb, "state_hash") &&
                      read_text(a + "/series.tsv") == read_text(b + "/series.tsv");
    lost += !finished;
    differ += !same;
    if (!finished || !same) std::printf("%s: manifest\n%s\nlog\n%s\n", b.c_str(), mb.c_str(), read_text(b + "/log.txt").c_str());
    // "[box] finished" at most once in the run's log: a finished run is never run again
    const std::string log = read_text(b + "/log.txt");
    std::size_t n = 0;
    for (std::size_t at = log.find("[box] finished"); at != std::string::npos; at = log.find("[box] finished", at + 1)) ++n;
    // (none: killed between writing its final manifest and that line; the manifest decides, and it says finished)
    if (n > 1) ++twice;
    if (n == 0) ++silent;
  }
  std::printf("sweep under fire: runs lost %d, finished twice %d, differing from the undisturbed sweep %d (killed "
              "after their final manifest, before the last log line: %d)\n",
              lost, twice, differ, silent);
  CHECK(lost == 0);
  CHECK(twice == 0);
  CHECK(differ == 0);
}
