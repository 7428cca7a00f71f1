// The local pool's rebalancing (runtime/batch/pool.cpp, `sweep.rebalance`): which run is moved onto freed CPUs and
// when, what a run that ends otherwise or a stop during a move gives, and that a moved run ends in bitwise the state
// of an unmoved one.
#include "tests/test_support.hpp"

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "runtime/batch/plan.hpp"
#include "runtime/batch/pool.hpp"
#include "runtime/checkpoint.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using namespace grainlab::batch;
using namespace grainlab::testing;
namespace fs = std::filesystem;

namespace {

// A stand-in for `grainlab run`: DIR LEFT MODE THREADS. It appends THREADS to DIR/starts; started with more than one
// thread it finishes at once; with one it writes a status.json of its own pid saying LEFT seconds are left and waits
// about a second, then finishes. On SIGTERM: MODE 75 exits 75 (checkpointed), exit0 finishes (exit 0), stop_pool
// sends SIGTERM to the pool (a user's stop arriving during the move) and exits 75.
const char* const kFakeRun = R"(dir=$1 left=$2 mode=$3 threads=$4
echo "$threads" >> "$dir/starts"
finish() { echo '{"status": "finished"}' > "$dir/manifest.json"; exit 0; }
[ "$threads" = 1 ] || finish
echo "{\"pid\": $$, \"state\": \"running\", \"seconds_left\": $left}" > "$dir/status.tmp"
mv "$dir/status.tmp" "$dir/status.json"
on_term() {
  case "$mode" in
    exit0) finish ;;
    stop_pool) kill -TERM "$PPID"; exit 75 ;;
    *) exit 75 ;;
  esac
}
trap on_term TERM
i=0
while [ $i -lt 20 ]; do sleep 0.05; i=$((i + 1)); done
finish
)";

struct FakeSweep {
  std::vector<PoolJob> jobs;
  std::string long_dir;
};

/// A long fake run (job 0, movable) and a run that finishes at once (job 1), both on one thread.
FakeSweep fake_sweep(const TempDir& dir, const std::string& left, const std::string& mode) {
  write_text(dir.file("fake_run.sh"), kFakeRun);
  FakeSweep s;
  s.long_dir = dir.file("long");
  const std::string script = dir.file("fake_run.sh"), short_dir = dir.file("short");
  fs::create_directories(s.long_dir);
  fs::create_directories(short_dir);
  PoolJob l{"long", {}, s.long_dir, s.long_dir + "/log.txt", 1, {}};
  l.argv_for_threads = [=](int n) {
    return std::vector<std::string>{"/bin/sh", script, s.long_dir, left, mode, std::to_string(n)};
  };
  l.argv = l.argv_for_threads(1);
  const std::string finish = "echo '{\"status\": \"finished\"}' > '" + short_dir + "/manifest.json'";
  const PoolJob sh{"short", {"/bin/sh", "-c", finish}, short_dir, short_dir + "/log.txt", 1, {}};
  s.jobs = {l, sh};
  return s;
}

PoolOptions rebalancing(double min_seconds) {
  PoolOptions o;
  o.max_jobs = 2;
  o.quiet = true;
  o.rebalance = true;
  o.rebalance_min_seconds = min_seconds;
  return o;
}

bool two_cpus() {
  if (allowed_cpus().size() >= 2) return true;
  WARN("the affinity mask has " << allowed_cpus().size() << " CPU: a move onto a freed CPU needs 2; not tested here");
  return false;
}

}  // namespace

TEST_CASE("pool: the freed CPU goes to the run with time left, restarted with more threads", "[batch][pool]") {
  if (!two_cpus()) return;
  TempDir dir("pool_move");
  const FakeSweep s = fake_sweep(dir, "1000.0", "75");
  const PoolReport r = run_pool(s.jobs, rebalancing(120.0));
  CHECK(read_text(s.long_dir + "/starts") == "1\n2\n");  // moved once, with the new thread count in its argv
  CHECK(r.moves == 1);
  CHECK(r.threads == std::vector<int>{2, 1});
  CHECK(r.outcomes[0] == JobOutcome::finished);  // its exit 75 for the move is not an interruption
  CHECK(r.interrupted == 0);
  CHECK(r.finished == 2);
  CHECK(!r.stopped);
  CHECK(contains(read_text(s.long_dir + "/log.txt"), "[sweep] moved onto 2 CPUs"));  // appended to its log
}

TEST_CASE("pool: no move with little or unknown time left, or without rebalance", "[batch][pool]") {
  if (!two_cpus()) return;
  for (const std::string left : {"10.0", "null"}) {
    TempDir dir("pool_short");
    const FakeSweep s = fake_sweep(dir, left, "75");
    const PoolReport r = run_pool(s.jobs, rebalancing(120.0));
    INFO("seconds_left " << left);
    CHECK(read_text(s.long_dir + "/starts") == "1\n");
    CHECK(r.moves == 0);
    CHECK(r.finished == 2);
  }
  TempDir dir("pool_off");
  const FakeSweep s = fake_sweep(dir, "1000.0", "75");
  PoolOptions off = rebalancing(120.0);
  off.rebalance = false;
  const PoolReport r = run_pool(s.jobs, off);
  CHECK(read_text(s.long_dir + "/starts") == "1\n");
  CHECK(r.moves == 0);
}

TEST_CASE("pool: a run that finishes instead of stopping for a move is reported finished, not restarted",
          "[batch][pool]") {
  if (!two_cpus()) return;
  TempDir dir("pool_finished");
  const FakeSweep s = fake_sweep(dir, "1000.0", "exit0");
  const PoolReport r = run_pool(s.jobs, rebalancing(120.0));
  CHECK(read_text(s.long_dir + "/starts") == "1\n");
  CHECK(r.moves == 0);
  CHECK(r.exit_codes[0] == 0);
  CHECK(r.outcomes[0] == JobOutcome::finished);
  CHECK(r.threads[0] == 1);
}

TEST_CASE("pool: a stop arriving during a move restarts nothing and stops the pool", "[batch][pool]") {
  if (!two_cpus()) return;
  TempDir dir("pool_stop");
  const FakeSweep s = fake_sweep(dir, "1000.0", "stop_pool");
  const PoolReport r = run_pool(s.jobs, rebalancing(120.0));
  const bool stopped = stop_requested();
  clear_stop_request();
  CHECK(stopped);
  CHECK(r.stopped);
  CHECK(read_text(s.long_dir + "/starts") == "1\n");
  CHECK(r.moves == 0);
  CHECK(r.outcomes[0] == JobOutcome::interrupted);
  CHECK(r.exit_codes[0] == kExitInterrupted);
}

TEST_CASE("pool: the time left is read only from the run's own running status.json", "[batch][pool]") {
  TempDir dir("pool_status");
  const std::string d = dir.path().string();
  CHECK(std::isnan(status_seconds_left(d, 42)));  // no file
  write_text(d + "/status.json", "{\"pid\": 42, \"state\": \"running\", \"seconds_left\": 300.5}");
  CHECK(status_seconds_left(d, 42) == 300.5);
  CHECK(std::isnan(status_seconds_left(d, 43)));  // an earlier process's file
  write_text(d + "/status.json", "{\"pid\": 42, \"state\": \"checkpointed\", \"seconds_left\": 300.5}");
  CHECK(std::isnan(status_seconds_left(d, 42)));
  write_text(d + "/status.json", "{\"pid\": 42, \"state\": \"running\", \"seconds_left\": null}");
  CHECK(std::isnan(status_seconds_left(d, 42)));
  write_text(d + "/status.json", "{\"pid\": 42, \"state\": \"run");
  CHECK(std::isnan(status_seconds_left(d, 42)));
}

TEST_CASE("pool: a sweep run moved onto 2 threads ends in the state hash of the same run done alone", "[batch][pool]") {
  if (!two_cpus()) return;
  TempDir dir("pool_hash");
  write_small_packing(dir.file("packing.txt"));
  write_text(dir.file("box.toml"), small_box_config(1000, "progress_interval = 0.05\n"));
  // Two box runs, 2,000 and 40,000 steps (about 0.04 s and 0.8 s at one thread): the short one ends and the long one
  // is moved onto its CPU.
  write_text(dir.file("plan.toml"),
             "[sweep]\nconfig = \"box.toml\"\nname = \"box\"\njobs = 2\nthreads = 1\n"
             "out = \"sweep\"\nrebalance = true\nrebalance_min_seconds = 0.1\n"
             "[sweep.parameters.steps]\nkey = \"job.steps\"\nvalues = [2000, 40000]\n");
  const SweepPlan plan = read_sweep_plan(dir.file("plan.toml"));
  CHECK(plan.rebalance);
  CHECK(plan.rebalance_min_seconds == 0.1);
  REQUIRE(run_grainlab("sweep " + quoted(dir.file("plan.toml")), dir.file("sweep.log")) == 0);
  const std::string log = read_text(dir.file("sweep.log"));
  INFO(log);
  REQUIRE(contains(log, "[sweep] moved box_1 to 2 threads (pid "));
  CHECK(contains(
      log, "2 finished now, 0 were finished before (skipped), 0 failed, 0 interrupted, 1 move(s) onto more CPUs;"));
  const std::string moved = read_text(dir.file("sweep/runs/box_1/manifest.json"));
  CHECK(json_value(moved, "status") == "\"finished\"");
  CHECK(json_value(moved, "threads") == "2");
  CHECK(!json_value(moved, "resumed_from_step").empty());
  REQUIRE(run_grainlab("run " + quoted(dir.file("box.toml")) + " --set job.steps=40000 --threads 1 --quiet --out " +
                           quoted(dir.file("alone")),
                       dir.file("alone.log")) == 0);
  const std::string alone = read_text(dir.file("alone/manifest.json"));
  CHECK(json_value(alone, "resumed_from_step").empty());
  CHECK(!json_value(alone, "state_hash").empty());
  CHECK(json_value(moved, "state_hash") == json_value(alone, "state_hash"));
}
