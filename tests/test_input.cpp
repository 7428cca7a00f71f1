// Input handling: strict TOML config (unknown keys, ranges, types, --set overrides, syntax errors),
// text packings, and the grainlab command line end to end.
#include "tests/test_support.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "runtime/config.hpp"
#include "runtime/errors.hpp"
#include "runtime/packing_io.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using namespace grainlab::testing;
namespace fs = std::filesystem;

namespace {

ConfigReader config_from(const TempDir& dir, const std::string& name, const std::string& text) {
  write_text(dir.file(name), text);
  return ConfigReader::from_file(dir.file(name));
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// ConfigReader

TEST_CASE("config: unknown keys are rejected by name", "[input]") {
  TempDir dir("cfg");
  ConfigReader cfg = config_from(dir, "a.toml",
                                 "[job]\nsteps = 10\nstpes = 11\n[box]\nwall_speed = 0.1\n[extra.deep]\nthing = 'x'\n");
  CHECK(cfg.integer("job.steps", 1, 1, 100) == 10);
  CHECK(cfg.number("box.wall_speed", 0.0, Range{}, "m/s") == 0.1);
  const std::string msg = input_error([&] { cfg.reject_unknown_keys(); });
  CHECK(contains(msg, dir.file("a.toml")));
  CHECK(contains(msg, "'job.stpes'"));
  CHECK(contains(msg, "'extra.deep.thing'"));
  CHECK_FALSE(contains(msg, "'job.steps'"));
  CHECK_FALSE(contains(msg, "wall_speed"));

  // Once every key is read there is nothing to reject.
  cfg.integer("job.stpes", 0, 0, 100);
  cfg.string("extra.deep.thing", "");
  CHECK_NOTHROW(cfg.reject_unknown_keys());
}

TEST_CASE("config: out-of-range values name file and key and value and allowed range", "[input]") {
  TempDir dir("cfg");
  const std::string path = dir.file("range.toml");
  ConfigReader cfg = config_from(dir, "range.toml",
                                 "[neighbor]\nskin = -0.5\nreorder_interval = -3\n[timestep]\nsafety_factor = 1.5\n"
                                 "[damping]\nlocal = 1.0\n[job]\nkind = 'triaxial'\n");
  std::string msg = input_error([&] { cfg.number("neighbor.skin", 1.0, Range::positive(), "m"); });
  CHECK(contains(msg, path));
  CHECK(contains(msg, "'neighbor.skin'"));
  CHECK(contains(msg, "-0.5"));
  CHECK(contains(msg, Range::positive().describe()));
  CHECK(contains(msg, "(0, inf]"));

  msg = input_error([&] { cfg.integer("neighbor.reorder_interval", 8, 0, 1000000); });
  CHECK(contains(msg, path));
  CHECK(contains(msg, "'neighbor.reorder_interval'"));
  CHECK(contains(msg, "-3"));
  CHECK(contains(msg, "[0, 1000000]"));

  msg = input_error([&] { cfg.number("timestep.safety_factor", 0.8, Range{0.0, 1.0, false, true}, "-"); });
  CHECK(contains(msg, "'timestep.safety_factor'"));
  CHECK(contains(msg, "1.5"));
  CHECK(contains(msg, "(0, 1]"));

  // Half-open end: 1.0 itself is outside [0, 1).
  msg = input_error([&] { cfg.number("damping.local", 0.7, Range::half_open(0.0, 1.0), "-"); });
  CHECK(contains(msg, "'damping.local'"));
  CHECK(contains(msg, "[0, 1)"));

  msg = input_error([&] { cfg.string("job.kind", "box", {"box"}); });
  CHECK(contains(msg, path));
  CHECK(contains(msg, "'job.kind'"));
  CHECK(contains(msg, "triaxial"));
  CHECK(contains(msg, "\"box\""));

  // A missing required number says what is expected.
  msg = input_error([&] { cfg.required_number("contact.kn", Range::positive(), "N/m"); });
  CHECK(contains(msg, "'contact.kn'"));
  CHECK(contains(msg, "required"));
  CHECK(contains(msg, "N/m"));

  // Range edges.
  CHECK(Range::closed(0.0, 1.0).contains(0.0));
  CHECK(Range::closed(0.0, 1.0).contains(1.0));
  CHECK_FALSE(Range::positive().contains(0.0));
  CHECK(Range::non_negative().contains(0.0));
  CHECK_FALSE(Range::half_open(0.0, 1.0).contains(1.0));
  CHECK_FALSE(Range{}.contains(std::nan("")));
  CHECK_FALSE(Range{}.contains(INFINITY));
}

TEST_CASE("config: wrong types are rejected", "[input]") {
  TempDir dir("cfg");
  ConfigReader cfg = config_from(dir, "types.toml",
                                 "a = 'text'\nb = 1.5\nc = 'yes'\nd = [1.0, 2.0]\ne = 3\nf = 2.0\ng = [1, 'x', 3]\n"
                                 "h = 7\n[t]\nx = 1\n");
  std::string msg = input_error([&] { cfg.number("a", 0.0, Range{}, "m"); });
  CHECK(contains(msg, "'a'"));
  CHECK(contains(msg, "expected a number"));
  msg = input_error([&] { cfg.integer("b", 0, 0, 10); });
  CHECK(contains(msg, "'b'"));
  CHECK(contains(msg, "expected an integer"));
  msg = input_error([&] { cfg.boolean("c", false); });
  CHECK(contains(msg, "'c'"));
  CHECK(contains(msg, "true or false"));
  msg = input_error([&] { cfg.vector3("d", {0, 0, 0}, "m"); });
  CHECK(contains(msg, "'d'"));
  CHECK(contains(msg, "3 numbers"));
  msg = input_error([&] { cfg.vector3("g", {0, 0, 0}, "m"); });
  CHECK(contains(msg, "'g'"));
  msg = input_error([&] { cfg.string("h", ""); });
  CHECK(contains(msg, "'h'"));
  CHECK(contains(msg, "expected a string"));
  msg = input_error([&] { cfg.number("t", 0.0, Range{}, "m"); });  // a table where a number belongs
  CHECK(contains(msg, "'t'"));
  // Accepted conversions: an integer where a number belongs; a float is not an integer.
  CHECK(cfg.number("e", 0.0, Range{}, "m") == 3.0);
  msg = input_error([&] { cfg.integer("f", 0, 0, 10); });
  CHECK(contains(msg, "'f'"));
}

TEST_CASE("config: --set overrides", "[input]") {
  TempDir dir("cfg");
  const std::string base = "[job]\nsteps = 10\n[timestep]\nmode = 'auto'\n[box]\nwall_speed = 0.05\n";

  SECTION("numbers, strings and bare words replace file values") {
    ConfigReader cfg = config_from(dir, "o.toml", base);
    cfg.apply_override("job.steps=50");
    cfg.apply_override("box.wall_speed=-1.5e-2");
    cfg.apply_override("timestep.mode=\"fixed\"");
    cfg.apply_override("packing.file=my_packing.txt");  // bare word: a string, in a new table
    cfg.apply_override("packing.density=2650");
    cfg.apply_override("simulation.gravity=[0, 0, -9.81]");
    cfg.apply_override("damping.enabled=true");
    CHECK(cfg.integer("job.steps", 1, 1, 1000) == 50);
    CHECK(cfg.number("box.wall_speed", 0.0, Range{}, "m/s") == -1.5e-2);
    CHECK(cfg.string("timestep.mode", "auto", {"auto", "fixed"}) == "fixed");
    CHECK(cfg.string("packing.file", "") == "my_packing.txt");
    CHECK(cfg.number("packing.density", 1.0, Range::positive(), "kg/m^3") == 2650.0);
    CHECK(cfg.vector3("simulation.gravity", {0, 0, 0}, "m/s^2") == std::vector<double>{0.0, 0.0, -9.81});
    CHECK(cfg.boolean("damping.enabled", false));
    CHECK_NOTHROW(cfg.reject_unknown_keys());
    // The resolved configuration records the overridden values.
    std::ostringstream s;
    s << cfg.resolved();
    CHECK(contains(s.str(), "steps = 50"));
    CHECK(contains(s.str(), "my_packing.txt"));
  }
  SECTION("bare words that are not TOML, with spaces and path separators") {
    ConfigReader cfg = config_from(dir, "o.toml", base);
    cfg.apply_override("packing.file=../data/dense 10000.txt");
    CHECK(cfg.string("packing.file", "") == "../data/dense 10000.txt");
    cfg.apply_override("a.b=");  // empty value: the empty string
    CHECK(cfg.string("a.b", "x") == "");
  }
  SECTION("nested new keys create tables; they are unknown unless read") {
    ConfigReader cfg = config_from(dir, "o.toml", base);
    cfg.apply_override("brand.new.deep.key=3");
    CHECK(cfg.has("brand.new.deep.key"));
    cfg.integer("job.steps", 1, 1, 1000);
    cfg.string("timestep.mode", "auto");
    cfg.number("box.wall_speed", 0.0, Range{}, "m/s");
    const std::string msg = input_error([&] { cfg.reject_unknown_keys(); });
    CHECK(contains(msg, "'brand.new.deep.key'"));
    CHECK(cfg.integer("brand.new.deep.key", 0, 0, 10) == 3);
    CHECK_NOTHROW(cfg.reject_unknown_keys());
  }
  SECTION("a bad overridden value is reported as coming from --set") {
    ConfigReader cfg = config_from(dir, "o.toml", base);
    cfg.apply_override("job.steps=0");
    const std::string msg = input_error([&] { cfg.integer("job.steps", 1, 1, 1000); });
    CHECK(contains(msg, "'job.steps'"));
    CHECK(contains(msg, "--set"));
    CHECK(contains(msg, "0"));
    cfg.apply_override("box.wall_speed=fast");
    const std::string msg2 = input_error([&] { cfg.number("box.wall_speed", 0.0, Range{}, "m/s"); });
    CHECK(contains(msg2, "'box.wall_speed'"));
    CHECK(contains(msg2, "--set"));
    CHECK(contains(msg2, "expected a number"));
  }
  SECTION("malformed assignments") {
    ConfigReader cfg = config_from(dir, "o.toml", base);
    for (const std::string bad : {"job.steps", "=5", "", "job..steps=1", ".steps=1", "job.=1", "job.steps.x=1",
                                  "box.wall_speed.sub=2"}) {
      INFO("--set '" << bad << "'");
      const std::string msg = input_error([&] { cfg.apply_override(bad); });
      CHECK(contains(msg, "--set"));
      CHECK(contains(msg, bad));
    }
    CHECK(contains(input_error([&] { cfg.apply_override("job.steps.x=1"); }), "not a table"));
    // The file value is untouched by the rejected overrides.
    CHECK(cfg.integer("job.steps", 1, 1, 1000) == 10);
  }
}

TEST_CASE("config: a TOML syntax error names file and line", "[input]") {
  TempDir dir("cfg");
  const std::string path = dir.file("broken.toml");
  write_text(path, "[job]\nsteps = 10\nwarmup_steps = = 5\n[box]\n");
  const std::string msg = input_error([&] { ConfigReader::from_file(path); });
  CHECK(contains(msg, path + ":3:"));
  CHECK(contains(msg, "syntax"));

  write_text(path, "# comment\n\n[job\nsteps = 10\n");
  CHECK(contains(input_error([&] { ConfigReader::from_file(path); }), path + ":3:"));

  write_text(path, "[job]\nsteps = 10\nsteps = 11\n");  // duplicate key
  CHECK(contains(input_error([&] { ConfigReader::from_file(path); }), path + ":3:"));

  const std::string missing = dir.file("nope.toml");
  const std::string msg2 = input_error([&] { ConfigReader::from_file(missing); });
  CHECK(contains(msg2, missing));
  CHECK(contains(msg2, "not found"));
}

// ---------------------------------------------------------------------------------------------------
// Packing files

TEST_CASE("read_packing_text: a good file", "[input]") {
  TempDir dir("pack");
  const std::string path = dir.file("good.txt");
  write_text(path, "# 3 0.01\n0.001 0.002 0.003 0.0005\n\n  0.005\t0.005 0.005 1e-3  \r\n0 0.01 0.01 0.0002\n\n");
  const Packing p = read_packing_text(path);
  CHECK(p.box_edge == 0.01);
  REQUIRE(p.radii.size() == 3);
  REQUIRE(p.centres.size() == 3);
  CHECK(p.centres[0].x == 0.001);
  CHECK(p.centres[0].y == 0.002);
  CHECK(p.centres[0].z == 0.003);
  CHECK(p.radii[0] == 0.0005);
  CHECK(p.radii[1] == 1e-3);
  CHECK(p.centres[2].x == 0.0);  // the cube is closed: [0, L]
  CHECK(p.centres[2].z == 0.01);

  // The benchmark packing that ships with the sources.
  const Packing bench = read_packing_text(std::string(GRAINLAB_SOURCE_DIR) + "/assets/bench/dense_10000.txt");
  CHECK(bench.radii.size() == 10000);
  CHECK(bench.box_edge > 0.0);
}

TEST_CASE("read_packing_text: errors name file and line", "[input]") {
  TempDir dir("pack");
  const std::string path = dir.file("bad.txt");
  struct Case {
    const char* what;
    std::string text;
    std::string where;  // "file:line:"
    std::string hint;
  };
  const std::vector<Case> cases = {
      {"empty file", "", ":1:", "header"},
      {"header without '#'", "3 0.01\n", ":1:", "header"},
      {"header missing L", "# 3\n", ":1:", "header"},
      {"header with extra field", "# 3 0.01 7\n", ":1:", "header"},
      {"header with text count", "# three 0.01\n", ":1:", "header"},
      {"header with zero count", "# 0 0.01\n0.001 0.001 0.001 0.0001\n", ":1:", "N"},
      {"header with negative edge", "# 1 -0.01\n0.001 0.001 0.001 0.0001\n", ":1:", "edge"},
      {"header with a fractional count", "# 2.5 0.01\n0.001 0.001 0.001 0.0001\n0.002 0.002 0.002 0.0001\n", ":1:",
       ""},
      {"fewer spheres than N", "# 3 0.01\n0.001 0.001 0.001 0.0001\n0.002 0.002 0.002 0.0001\n", ":3:", "N = 3"},
      {"more spheres than N", "# 1 0.01\n0.001 0.001 0.001 0.0001\n0.002 0.002 0.002 0.0001\n", ":3:", "N = 1"},
      {"non-numeric line", "# 2 0.01\n0.001 0.001 0.001 0.0001\n0.002 abc 0.002 0.0001\n", ":3:", "4 numbers"},
      {"three numbers", "# 2 0.01\n0.001 0.001 0.001 0.0001\n0.002 0.002 0.002\n", ":3:", "4 numbers"},
      {"five numbers", "# 2 0.01\n0.001 0.001 0.001 0.0001 9\n0.002 0.002 0.002 0.0001\n", ":2:", "4 numbers"},
      {"trailing garbage", "# 1 0.01\n0.001 0.001 0.001 0.0001x\n", ":2:", "4 numbers"},
      {"negative radius", "# 2 0.01\n0.001 0.001 0.001 0.0001\n0.002 0.002 0.002 -0.0001\n", ":3:", "radius"},
      {"zero radius", "# 1 0.01\n\n0.002 0.002 0.002 0\n", ":3:", "radius"},
      {"centre above the cube", "# 2 0.01\n0.001 0.001 0.001 0.0001\n0.002 0.0100001 0.002 0.0001\n", ":3:", "outside"},
      {"centre below the cube", "# 2 0.01\n0.001 0.001 -1e-9 0.0001\n0.002 0.002 0.002 0.0001\n", ":2:", "outside"},
  };
  for (const Case& c : cases) {
    INFO(c.what << ":\n" << c.text);
    write_text(path, c.text);
    const std::string msg = input_error([&] { read_packing_text(path); });
    INFO("message: " << msg);
    CHECK(contains(msg, path + c.where));
    CHECK(contains(msg, c.hint));
  }
  const std::string missing = dir.file("missing.txt");
  CHECK(contains(input_error([&] { read_packing_text(missing); }), missing));
}

TEST_CASE("read_packing_text: a non-integer sphere count is rejected", "[input]") {
  // '# 2.5' is not a valid '# N L' header. Reading N with `>> long long` stops at the '.', and the rest,
  // '.5', is then taken as the cube edge L = 0.5 m: the file is accepted with a silently wrong box.
  TempDir dir("pack");
  const std::string path = dir.file("fractional.txt");
  write_text(path, "# 2.5\n0.001 0.001 0.001 0.0001\n0.002 0.002 0.002 0.0001\n");
  const std::string msg = input_error([&] {
    const Packing p = read_packing_text(path);
    INFO("accepted with N = " << p.radii.size() << ", L = " << p.box_edge << " m");
    CHECK(p.box_edge != 0.5);
  });
  CHECK(contains(msg, path + ":1:"));
  // Likewise a count written as a float with an edge after it must not pass as N = 2, L = 0.5 + garbage.
  write_text(path, "# 2.0 0.01\n0.001 0.001 0.001 0.0001\n0.002 0.002 0.002 0.0001\n");
  CHECK(contains(input_error([&] { read_packing_text(path); }), path + ":1:"));
}

// ---------------------------------------------------------------------------------------------------
// Command line, end to end

namespace {

std::string box_config(const std::string& extra = "") {
  return "[job]\nkind = \"box\"\nsteps = 4500\nwarmup_steps = 500\n"
         "[packing]\nfile = \"packing.txt\"\ndensity = 2650.0\n"
         "[box]\nwall_speed = 0.05\n"
         "[timestep]\nmode = \"fixed\"\nvalue = 1.0e-7\n"
         "[damping]\nlocal = 0.0\n"
         "[neighbor]\nskin = 1.0e-4\n"
         "[contact.ball_ball]\nmodel = \"rrlinear\"\nkn = 1.0e5\nks = 2.0e4\nfriction = 0.42\nrolling_friction = 0.36\n"
         "[contact.ball_wall]\nmodel = \"linear\"\nkn = 1.0e5\nks = 2.0e4\nfriction = 0.0\n"
         "[output]\nseries_interval = 10\n" +
         extra;
}

}  // namespace

TEST_CASE("CLI: a run writes manifest and series and a rerun is a no-op", "[input]") {
  TempDir dir("cli");
  write_small_packing(dir.file("packing.txt"));
  write_text(dir.file("cfg.toml"), box_config());
  const std::string out = dir.file("run1");
  const std::string err = dir.file("stderr.txt");
  const std::string args = "run " + quoted(dir.file("cfg.toml")) + " --out " + quoted(out) +
                           " --threads 1 --set job.steps=50 --set job.warmup_steps=10";
  REQUIRE(run_grainlab(args, err) == 0);
  INFO("stderr: " << read_text(err));

  REQUIRE(fs::is_regular_file(out + "/manifest.json"));
  const std::string manifest = read_text(out + "/manifest.json");
  INFO("manifest: " << manifest);
  CHECK(json_value(manifest, "status") == "\"finished\"");
  CHECK(json_value(manifest, "steps") == "50");
  CHECK(json_value(manifest, "warmup_steps") == "10");
  CHECK(json_value(manifest, "threads") == "1");
  CHECK(json_value(manifest, "particles") == "216");
  const std::string wall = json_value(manifest, "wall_seconds");
  const std::string rate = json_value(manifest, "particle_steps_per_second");
  REQUIRE_FALSE(wall.empty());
  REQUIRE_FALSE(rate.empty());
  CHECK(std::stod(wall) > 0.0);
  CHECK(std::stod(rate) > 0.0);
  CHECK(fs::is_regular_file(out + "/config.resolved.toml"));
  CHECK(contains(read_text(out + "/config.resolved.toml"), "steps = 50"));

  REQUIRE(fs::is_regular_file(out + "/series.tsv"));
  const std::string series = read_text(out + "/series.tsv");
  std::istringstream lines(series);
  std::string header;
  std::getline(lines, header);
  REQUIRE(!header.empty());
  CHECK(header[0] != '#');  // the names line: pandas reads a '#' line as a comment
  std::istringstream names(header);
  std::vector<std::string> columns;
  for (std::string w; names >> w;) columns.push_back(w);
  for (const char* want : {"step", "time", "kinetic_energy", "Z"}) {
    INFO("column " << want << " in header: " << header);
    CHECK(std::find(columns.begin(), columns.end(), want) != columns.end());
  }
  std::size_t rows = 0;
  for (std::string line; std::getline(lines, line);)
    if (!line.empty() && line[0] != '#') {
      ++rows;
      std::istringstream v(line);
      std::size_t fields = 0;
      for (double x; v >> x;) ++fields;
      CHECK(fields == columns.size());
    }
  CHECK(rows == 5);  // steps 10, 20, ..., 50

  // Rerun: the finished run directory is left alone.
  const std::string series_before = series;
  REQUIRE(run_grainlab(args, err) == 0);
  const std::string err2 = read_text(err);
  INFO("rerun stderr: " << err2);
  CHECK(contains(err2, "finished"));
  CHECK(contains(err2, "not recomputed"));
  CHECK(read_text(out + "/manifest.json") == manifest);
  CHECK(read_text(out + "/series.tsv") == series_before);
  // Other output settings are still the same run; another value of a key that fixes the states is refused
  // (a changed sweep must not take this result for its own), naming the key and both values, and nothing changes.
  REQUIRE(run_grainlab(args + " --set output.series_interval=5", err) == 0);
  CHECK(contains(read_text(err), "not recomputed"));
  CHECK(run_grainlab(args + " --set contact.ball_ball.friction=0.5", err) == 2);
  const std::string err3 = read_text(err);
  INFO("changed-input stderr: " << err3);
  CHECK(contains(err3, "finished run of other inputs"));
  CHECK(contains(err3, "'contact.ball_ball.friction' is 0.4"));  // 0.42 printed to max_digits10
  CHECK(contains(err3, "there and 0.5 in"));
  CHECK(read_text(out + "/manifest.json") == manifest);
  CHECK(read_text(out + "/series.tsv") == series_before);
}

TEST_CASE("CLI: bad input exits with code 2 and writes no run directory", "[input]") {
  TempDir dir("cli");
  write_small_packing(dir.file("packing.txt"));
  const std::string err = dir.file("stderr.txt");
  auto run_case = [&](const std::string& config_text, const std::string& extra_args, const std::string& expect) {
    write_text(dir.file("bad.toml"), config_text);
    const std::string out = dir.file("out_bad");
    const int rc = run_grainlab("run " + quoted(dir.file("bad.toml")) + " --out " + quoted(out) +
                                    " --threads 1 --set job.steps=20 --set job.warmup_steps=5 " + extra_args,
                                err);
    const std::string msg = read_text(err);
    INFO("stderr: " << msg);
    CHECK(rc == 2);
    CHECK_FALSE(fs::exists(out));
    CHECK(contains(msg, expect));
  };
  SECTION("out-of-range value") {
    run_case(box_config() + "", "--set neighbor.skin=-1", "neighbor.skin");
  }
  SECTION("unknown key in the file") {
    run_case(box_config("[extras]\nwal_speed = 0.1\n"), "", "extras.wal_speed");
  }
  SECTION("unknown key from --set") {
    run_case(box_config(), "--set box.wal_speed=0.1", "box.wal_speed");
  }
  SECTION("TOML syntax error") {
    run_case("[job]\nsteps = = 3\n", "", "bad.toml:2:");
  }
  SECTION("wrong type") {
    run_case(box_config(), "--set box.wall_speed=fast", "box.wall_speed");
  }
  SECTION("bad packing") {
    write_text(dir.file("neg.txt"), "# 2 0.01\n0.001 0.001 0.001 0.0001\n0.002 0.002 0.002 -0.0001\n");
    run_case(box_config(), "--set packing.file=neg.txt", "neg.txt:3:");
  }
  SECTION("warm-up not shorter than the run") {
    run_case(box_config(), "--set job.warmup_steps=20", "job.warmup_steps");
  }
  SECTION("missing config file and unknown option") {
    const std::string out = dir.file("out_missing");
    CHECK(run_grainlab("run " + quoted(dir.file("no_such.toml")) + " --out " + quoted(out), err) == 2);
    CHECK_FALSE(fs::exists(out));
    CHECK(contains(read_text(err), "no_such.toml"));
    write_text(dir.file("good.toml"), box_config());
    CHECK(run_grainlab("run " + quoted(dir.file("good.toml")) + " --out " + quoted(out) + " --frobnicate", err) == 2);
    CHECK_FALSE(fs::exists(out));
    CHECK(contains(read_text(err), "--frobnicate"));
  }
  SECTION("malformed --set and bad --threads") {
    run_case(box_config(), "--set nonsense", "nonsense");
    run_case(box_config(), "--threads 0", "--threads");
  }
}
