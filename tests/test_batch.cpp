// Batch runs (runtime/batch/): plan expansion (grid, Sobol, LHS, tables), the local pool's kill-and-resume,
// collect, and the emitted GNU parallel / Slurm files running the same runs.
#include "tests/test_support.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "runtime/batch/collect.hpp"
#include "runtime/batch/plan.hpp"
#include "runtime/batch/pool.hpp"
#include "runtime/batch/sensitivity.hpp"
#include "runtime/json.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using namespace grainlab::batch;
using namespace grainlab::testing;
namespace fs = std::filesystem;

namespace {

/// The box job on the 216-ball packing of test_files.hpp (about 20 µs a step on one core).
std::string box_config(std::uint64_t steps) {
  return "[job]\nkind = \"box\"\nsteps = " + std::to_string(steps) + "\nwarmup_steps = 10\n"
         "[packing]\nfile = \"packing.txt\"\n"
         "[box]\nwall_speed = 0.05\n"
         "[timestep]\nmode = \"fixed\"\nvalue = 1.0e-7\n"
         "[damping]\nlocal = 0.0\n"
         "[neighbor]\nskin = 2.0e-6\n"
         "[contact.ball_ball]\nmodel = \"rrlinear\"\nkn = 1.0e5\nks = 2.0e4\nfriction = 0.42\nrolling_friction = 0.36\n"
         "[contact.ball_wall]\nmodel = \"linear\"\nkn = 1.0e5\nks = 2.0e4\nfriction = 0.2\n"
         "[output]\nseries_interval = 500\n";
}

/// A 2 × 3 grid over the box job in `dir` (plan.toml, box.toml, packing.txt).
void write_box_sweep(const TempDir& dir, std::uint64_t steps, int jobs) {
  write_small_packing(dir.file("packing.txt"));
  write_text(dir.file("box.toml"), box_config(steps));
  write_text(dir.file("plan.toml"), "[sweep]\nconfig = \"box.toml\"\ndesign = \"grid\"\nname = \"box\"\njobs = " +
                                        std::to_string(jobs) + "\nthreads = 1\nout = \"sweep\"\n"
                                        "set = [\"output.checkpoint_seconds=0.05\"]\n"
                                        "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nvalues = [0.3, 0.5]\n"
                                        "[sweep.parameters.v]\nkey = \"box.wall_speed\"\nvalues = [0.02, 0.04, 0.06]\n");
}

std::vector<std::string> statuses(const std::string& sweep_dir) {
  const CollectTable t = collect_sweep(sweep_dir);
  return t.find("status")->texts;
}

std::size_t lines(const std::string& text) { return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')); }

std::string grid_plan(const std::string& params, const std::string& extra = "") {
  return "[sweep]\nconfig = \"base.toml\"\n" + extra + params;
}

}  // namespace

TEST_CASE("batch: Sobol points are the Joe-Kuo sequence and stratify every dimension", "[batch]") {
  // scipy.stats.qmc.Sobol(d=3, scramble=False).random(8)
  const double ref[8][3] = {{0, 0, 0},          {0.5, 0.5, 0.5},       {0.75, 0.25, 0.25},   {0.25, 0.75, 0.75},
                            {0.375, 0.375, 0.625}, {0.875, 0.875, 0.125}, {0.625, 0.125, 0.875}, {0.125, 0.625, 0.375}};
  const auto p = sobol_points(8, 3);
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 3; ++j) CHECK(p[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] == ref[i][j]);
  // First 2^m points: one per interval [k/2^m, (k+1)/2^m) in each of the 10 dimensions (a (0,m,1)-net).
  const std::size_t n = 64;
  const auto q = sobol_points(n, 10);
  for (std::size_t j = 0; j < 10; ++j) {
    std::set<long> bins;
    for (const auto& x : q) bins.insert(static_cast<long>(std::floor(x[j] * n)));
    CHECK(bins.size() == n);
  }
  // Dimensions 1 and 2 form a (0,m,2)-net: each of the 8 × 8 squares holds exactly one of 64 points.
  std::set<long> cells;
  for (const auto& x : q) cells.insert(static_cast<long>(std::floor(x[0] * 8)) * 8 + static_cast<long>(std::floor(x[1] * 8)));
  CHECK(cells.size() == n);
  CHECK(!input_error([] { sobol_points(4, 11); }).empty());
}

TEST_CASE("batch: Latin hypercube has one point per stratum and depends on the seed only", "[batch]") {
  const std::size_t n = 37;
  const auto a = latin_hypercube(n, 4, 7), b = latin_hypercube(n, 4, 7), c = latin_hypercube(n, 4, 8);
  CHECK(a == b);
  CHECK(a != c);
  for (std::size_t j = 0; j < 4; ++j) {
    std::set<long> strata;
    for (const auto& x : a) {
      CHECK(x[j] >= 0.0);
      CHECK(x[j] < 1.0);
      strata.insert(static_cast<long>(std::floor(x[j] * n)));
    }
    CHECK(strata.size() == n);
  }
}

TEST_CASE("batch: plan parsing and expansion of grid, lhs and sobol designs", "[batch]") {
  TempDir dir("batch_plan");
  write_text(dir.file("base.toml"), "[job]\nkind = \"box\"\n");
  const std::string params = "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nvalues = [0.3, 0.5]\n"
                             "[sweep.parameters.seed]\nkey = \"job.seed\"\nvalues = [1, 2, 3]\n";
  write_text(dir.file("grid.toml"), grid_plan(params));
  const SweepPlan g = read_sweep_plan(dir.file("grid.toml"));
  CHECK(g.name == "grid");
  CHECK(g.out_dir == (fs::absolute(dir.path()) / "sweeps" / "grid").lexically_normal().string());
  const RunTable t = expand_plan(g);
  REQUIRE(t.runs.size() == 6);
  CHECK(t.columns == std::vector<std::string>{"mu", "seed"});  // parameters in name order
  CHECK(t.runs[0].values == std::vector<std::string>{"0.3", "1"});  // integers stay integers
  CHECK(t.runs[1].values == std::vector<std::string>{"0.3", "2"});  // the last parameter varies fastest
  CHECK(t.runs[5].values == std::vector<std::string>{"0.5", "3"});
  CHECK(t.runs[4].description == "grid_4");
  CHECK(t.runs[4].overrides == std::vector<std::string>{"contact.ball_ball.friction=0.5", "job.seed=2"});
  CHECK(format_run_table(t).rfind("!THREADS\tdescription\tkey\tmu\tseed\n1\tgrid_0\t0\t0.3\t1\n", 0) == 0);
  CHECK(format_run_table(expand_plan(read_sweep_plan(dir.file("grid.toml")))) == format_run_table(t));

  write_text(dir.file("lhs.toml"), "[sweep]\nconfig = \"base.toml\"\ndesign = \"lhs\"\nsamples = 12\nseed = 5\n"
                                   "[sweep.parameters.E]\nkey = \"contact.ball_ball.emod\"\nmin = 1e8\nmax = 1e10\nscale = \"log\"\n"
                                   "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nmin = 0.2\nmax = 0.6\n");
  const RunTable l = expand_plan(read_sweep_plan(dir.file("lhs.toml")));
  REQUIRE(l.runs.size() == 12);
  std::set<long> decades;
  for (const auto& r : l.runs) {
    const double e = std::stod(r.values[0]), mu = std::stod(r.values[1]);
    CHECK(e >= 1e8);
    CHECK(e <= 1e10);
    CHECK(mu >= 0.2);
    CHECK(mu <= 0.6);
    decades.insert(static_cast<long>(std::floor(std::log10(e))));  // log scale: both decades sampled
  }
  CHECK(decades == std::set<long>{8, 9});
  CHECK(l.runs[3].description == "lhs_03");

  write_text(dir.file("sobol.toml"), "[sweep]\nconfig = \"base.toml\"\ndesign = \"sobol\"\nsamples = 4\n"
                                     "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nmin = 0.2\nmax = 0.6\n");
  const RunTable s = expand_plan(read_sweep_plan(dir.file("sobol.toml")));
  REQUIRE(s.runs.size() == 4);
  CHECK(s.runs[1].values[0] == "0.4");  // 0.2 + 0.5 × 0.4
  CHECK(s.runs[2].values[0] == "0.5");  // 0.2 + 0.75 × 0.4
}

TEST_CASE("batch: plan errors name the file, key and what is allowed", "[batch]") {
  TempDir dir("batch_plan_err");
  write_text(dir.file("base.toml"), "[job]\nkind = \"box\"\n");
  const std::string mu = "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nvalues = [0.3]\n";
  auto err = [&](const std::string& text) {
    write_text(dir.file("p.toml"), text);
    return input_error([&] { expand_plan(read_sweep_plan(dir.file("p.toml"))); });
  };
  CHECK(contains(err(grid_plan(mu, "design = \"halton\"\n")), "'sweep.design'"));
  CHECK(contains(err(grid_plan(mu, "jobz = 2\n")), "unknown key(s) 'sweep.jobz'"));
  CHECK(contains(err("[sweep]\nconfig = \"nope.toml\"\n" + mu), "not found"));
  CHECK(contains(err(grid_plan("")), "sweep.parameters"));
  CHECK(contains(err(grid_plan("[sweep.parameters.mu]\nvalues = [1]\n")), "sweep.parameters.mu.key"));
  CHECK(contains(err(grid_plan("[sweep.parameters.mu]\nkey = \"a\"\n")), "sweep.parameters.mu.values"));
  CHECK(contains(err(grid_plan("[sweep.parameters.mu]\nkey = \"a\"\nmin = 1\nmax = 0\n", "design = \"lhs\"\nsamples = 3\n")),
                 "must be larger than min"));
  CHECK(contains(err(grid_plan("[sweep.parameters.mu]\nkey = \"a\"\nmin = 0\nmax = 1\n", "design = \"lhs\"\n")),
                 "sweep.samples"));
  CHECK(contains(err(grid_plan(mu, "jobs = 0\n")), "allowed [1, 4096]"));
  CHECK(contains(err(grid_plan(mu, "set = [\"novalue\"]\n")), "sweep.set"));
  CHECK(contains(err(grid_plan(mu, "design = \"table\"\n")), "sweep.table"));
  const std::string bad_rebalance = err(grid_plan(mu, "rebalance = \"yes\"\n"));
  CHECK(contains(bad_rebalance, "p.toml"));
  CHECK(contains(bad_rebalance, "'sweep.rebalance'"));
  CHECK(contains(bad_rebalance, "expected true or false"));
  CHECK(contains(err(grid_plan(mu, "rebalance = 1\n")), "'sweep.rebalance'"));
  const std::string bad_seconds = err(grid_plan(mu, "rebalance_min_seconds = -1.0\n"));
  CHECK(contains(bad_seconds, "'sweep.rebalance_min_seconds'"));
  CHECK(contains(bad_seconds, "allowed"));
}

TEST_CASE("batch: yade-batch / GrainLearning tables with ! columns, = repeats and comments", "[batch]") {
  TempDir dir("batch_table");
  write_text(dir.file("base.toml"), "[job]\nkind = \"box\"\n");
  // GrainLearning's write_to_table layout, plus a yade-style comment and '=' repeat.
  write_text(dir.file("t.txt"), "!OMP_NUM_THREADS description key E_m mu\n"
                                "# a comment line\n"
                                "1 triax_Iter0_Sample00 0 7.0e8 0.35\n"
                                "2 triax_Iter0_Sample01 1 = 0.45   # trailing comment\n"
                                "1 triax_Iter0_Sample02 2 9 =\n");
  const ParameterTable t = read_parameter_table(dir.file("t.txt"));
  CHECK(t.parameters == std::vector<std::string>{"E_m", "mu"});
  CHECK(t.descriptions[1] == "triax_Iter0_Sample01");
  CHECK(t.keys == std::vector<std::int64_t>{0, 1, 2});
  CHECK(t.threads == std::vector<int>{1, 2, 1});
  CHECK(t.values[1] == std::vector<std::string>{"7e+08", "0.45"});  // '=' repeats the cell above
  CHECK(t.values[2] == std::vector<std::string>{"9", "0.45"});

  write_text(dir.file("plan.toml"), "[sweep]\nconfig = \"base.toml\"\ndesign = \"table\"\ntable = \"t.txt\"\nthreads = 3\n"
                                    "[sweep.parameters.E_m]\nkey = \"contact.ball_ball.emod\"\n"
                                    "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\n");
  const RunTable r = expand_plan(read_sweep_plan(dir.file("plan.toml")));
  REQUIRE(r.runs.size() == 3);
  CHECK(r.runs[2].description == "triax_Iter0_Sample02");
  CHECK(r.runs[1].threads == 2);
  CHECK(r.runs[1].overrides == std::vector<std::string>{"contact.ball_ball.emod=7e+08", "contact.ball_ball.friction=0.45"});
  CHECK(fs::path(r.runs[2].out_dir).filename() == "triax_Iter0_Sample02");
  // runs.tsv reads back as a table with the same rows
  write_text(dir.file("runs.tsv"), format_run_table(r));
  const ParameterTable back = read_parameter_table(dir.file("runs.tsv"));
  CHECK(back.descriptions == t.descriptions);
  CHECK(back.threads == std::vector<int>{1, 2, 1});

  auto table_err = [&](const std::string& text) {
    write_text(dir.file("bad.txt"), text);
    return input_error([&] { read_parameter_table(dir.file("bad.txt")); });
  };
  CHECK(contains(table_err("!SCRIPT description mu\nx a 1\n"), "'!SCRIPT' is not supported"));
  CHECK(contains(table_err("!CONFIG description mu\nnope.toml a 1\n"), "!CONFIG 'nope.toml': file"));

  // !CONFIG: each row its own config (relative to the table), '-' for the plan's; one plan over different jobs.
  fs::create_directories(dir.file("jobs"));
  write_text(dir.file("jobs/other.toml"), "[job]\nkind = \"box\"\n");
  write_text(dir.file("mixed.txt"), "!CONFIG description seed\njobs/other.toml a 1\n- b 2\n");
  write_text(dir.file("mixed.toml"), "[sweep]\nconfig = \"base.toml\"\ndesign = \"table\"\ntable = \"mixed.txt\"\n"
                                     "[sweep.parameters.seed]\nkey = \"job.seed\"\n");
  const RunTable mixed = expand_plan(read_sweep_plan(dir.file("mixed.toml")));
  REQUIRE(mixed.runs.size() == 2);
  CHECK(fs::path(mixed.runs[0].config) == fs::path(dir.file("jobs/other.toml")));
  CHECK(fs::path(mixed.runs[1].config) == fs::path(dir.file("base.toml")));
  CHECK(run_argv(mixed.runs[0], "grainlab")[2] == mixed.runs[0].config);
  CHECK(contains(table_err("description mu\na\n"), "bad.txt:2: row has 1 cells"));
  CHECK(contains(table_err("description mu\na x\n"), "not a finite number"));
  CHECK(contains(table_err("description mu\na =\n"), "first row"));
  CHECK(contains(table_err("description mu\na 1\na 2\n"), "appears twice"));
  write_text(dir.file("t2.txt"), "description mu extra\na 1 2\n");
  write_text(dir.file("plan2.toml"), "[sweep]\nconfig = \"base.toml\"\ndesign = \"table\"\ntable = \"t2.txt\"\n"
                                     "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\n");
  CHECK(contains(input_error([&] { expand_plan(read_sweep_plan(dir.file("plan2.toml"))); }),
                 "column 'extra' is not mapped"));
}

TEST_CASE("batch: specimens are built once per distinct specimen setting", "[batch]") {
  TempDir dir("batch_specimen");
  write_text(dir.file("base.toml"), "[job]\nkind = \"box\"\n");
  write_text(dir.file("genesis.toml"), "[job]\nkind = \"genesis\"\n");
  write_text(dir.file("plan.toml"), "[sweep]\nconfig = \"base.toml\"\n"
                                    "[sweep.specimen]\nconfig = \"genesis.toml\"\npath_key = \"specimen.dir\"\n"
                                    "[sweep.parameters.e]\nkey = \"genesis.target_void_ratio\"\nvalues = [0.6, 0.7]\ntarget = \"specimen\"\n"
                                    "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nvalues = [0.3, 0.4, 0.5]\n");
  const RunTable t = expand_plan(read_sweep_plan(dir.file("plan.toml")));
  REQUIRE(t.runs.size() == 6);
  REQUIRE(t.specimens.size() == 2);
  CHECK(t.specimens[1].overrides == std::vector<std::string>{"genesis.target_void_ratio=0.7"});
  for (const auto& r : t.runs) {
    const RunSpec& s = t.specimens[static_cast<std::size_t>(r.specimen)];
    CHECK(s.overrides[0] == "genesis.target_void_ratio=" + r.values[0]);
    CHECK(r.overrides.back() == "specimen.dir=\"" + s.out_dir + "\"");
    CHECK(r.overrides.size() == 2);  // the specimen key is not passed to the run
  }
}

TEST_CASE("batch: the numbers of a manifest flattened, and collect with runs not started", "[batch]") {
  const Json j = parse_json(
      "{\n  \"status\": \"finished\",\n  \"peak_q\": 1.5e5,\n  \"nested\": {\"a\": [1, 2, {\"b\": \"}\", \"c\": 4}]},\n"
      "  \"hit\": true,\n  \"none\": null,\n  \"msg\": \"say \\\"hi\\\"\\n\",\n  \"n\": -3, \"empty\": []\n}",
      "m.json");
  CHECK(string_member(j, "status") == "finished");
  CHECK(string_member(j, "msg") == "say \"hi\"\n");
  CHECK(string_member(j, "peak_q").empty());  // a number, not a string
  using Flat = std::vector<std::pair<std::string, double>>;
  CHECK(flatten_numbers(j) ==
        Flat{{"peak_q", 1.5e5}, {"nested.a.0", 1}, {"nested.a.1", 2}, {"nested.a.2.c", 4}, {"hit", 1}, {"n", -3}});
  CHECK(contains(input_error([] { parse_json("{\"a\": ", "x.json"); }), "x.json: not valid JSON: line 1, column 7"));

  TempDir dir("batch_collect");
  write_text(dir.file("runs.tsv"), "!THREADS\tdescription\tkey\tmu\n1\tr_0\t0\t0.3\n1\tr_1\t1\t0.5\n1\tr_2\t2\t0.7\n");
  fs::create_directories(dir.path() / "runs" / "r_0");
  fs::create_directories(dir.path() / "runs" / "r_2");
  write_text(dir.file("runs/r_0/manifest.json"), "{\"status\": \"finished\", \"phi_peak_deg\": 38.5, \"e0\": 0.61}");
  write_text(dir.file("runs/r_2/manifest.json"), "{\"status\": \"failed\", \"e0\": 0.7, \"wall_seconds\": 2}");
  write_text(dir.file("runs/r_0/series.tsv"), "# eps_a q eps_v\n# units: - Pa -\n0 0 0\n0.01 1e5 -0.001\n");
  const CollectTable t = collect_sweep(dir.path().string());
  REQUIRE(t.rows == 3);
  CHECK(t.find("status")->texts == std::vector<std::string>{"finished", "not_started", "failed"});
  CHECK(t.find("mu")->numbers[1] == 0.5);
  CHECK(t.find("e0")->numbers[2] == 0.7);
  CHECK(std::isnan(t.find("phi_peak_deg")->numbers[2]));
  CHECK(t.find("wall_seconds")->numbers[2] == 2.0);
  const std::string tsv = format_collect_tsv(t);
  CHECK(lines(tsv) == 4);
  CHECK(tsv.rfind("description\tkey\tstatus\tmu\tphi_peak_deg\te0\twall_seconds\nr_0\t0\tfinished\t0.3\t38.5\t0.61\tnan\n", 0) == 0);
  // GrainLearning's layout (tests/grainlearning/ checks it with GrainLearning's own reader logic): iter0/, the
  // parameter table of every run, a file pair per finished run at the observation's control points.
  write_text(dir.file("obs.txt"), "# eps_a q\n0.005 4e4\n0.01 9e4\n");
  GrainLearningOptions gl{{"q"}, dir.file("obs.txt"), "", "triax", -1, dir.file("gl")};
  const GrainLearningReport rep = write_grainlearning_files(dir.path().string(), gl);
  CHECK(rep.written == 1);
  CHECK(rep.samples == 3);
  CHECK(rep.table == dir.file("gl/iter0/triax_Iter0_Samples.txt"));
  CHECK(read_text(rep.table) ==
        "!OMP_NUM_THREADS description key mu\n1 triax_Iter0_Sample0 0 0.3\n"
        "1 triax_Iter0_Sample1 1 0.5\n1 triax_Iter0_Sample2 2 0.7\n");
  CHECK(read_text(dir.file("gl/iter0/triax_Iter0_Sample0_sim.txt")) == "# eps_a q\n0.005 50000\n0.01 1e+05\n");
  CHECK(read_text(dir.file("gl/iter0/triax_Iter0_Sample0_param.txt")) == "# mu\n0.3\n");
  CHECK_FALSE(fs::exists(dir.file("gl/iter0/triax_Iter0_Sample1_sim.txt")));  // not started
  gl.iteration = 2;
  write_grainlearning_files(dir.path().string(), gl);
  CHECK(fs::is_regular_file(dir.file("gl/iter2/triax_Iter2_Sample0_sim.txt")));
  auto gl_err = [&](GrainLearningOptions bad) {
    return input_error([&] { write_grainlearning_files(dir.path().string(), bad); });
  };
  GrainLearningOptions bad = gl;
  bad.columns = {"p"};
  CHECK(contains(gl_err(bad), "no column 'p'"));
  bad = gl;
  bad.sim_name = "triax_sim";
  CHECK(contains(gl_err(bad), "'_sim'"));
  bad = gl;
  bad.control = "strain";
  CHECK(contains(gl_err(bad), "obs.txt: no control column 'strain'"));
  write_text(dir.file("far.txt"), "# eps_a q\n0.005 4e4\n0.02 9e4\n");
  bad = gl;
  bad.observation_file = dir.file("far.txt");
  CHECK(contains(gl_err(bad), "far.txt: control point eps_a = 0.02 (row 2) lies outside run r_0 (0 to 0.01)"));
  bad = gl;
  bad.observation_file.clear();
  CHECK(contains(gl_err(bad), "needs --obs"));
}

TEST_CASE("batch: doubles round-trip exactly through a manifest, and collect flattens nested summaries", "[batch]") {
  TempDir dir("batch_json");
  write_text(dir.file("runs.tsv"), "!THREADS\tdescription\tkey\tmu\n1\tr_0\t0\t0.3\n1\tr_1\t1\t0.5\n");
  fs::create_directories(dir.path() / "runs" / "r_0");
  fs::create_directories(dir.path() / "runs" / "r_1");
  const double third = 2.0 / 3.0, tiny = 1e-300, denormal = 5e-324, huge = 1.7976931348623157e308;
  JsonObject m;
  m["status"] = "finished";
  m["e0"] = 0.1;
  m["third"] = third;
  m["tiny"] = tiny;
  m["denormal"] = denormal;
  m["huge"] = huge;
  m["steps"] = std::uint64_t{18446744073709551615u};
  m["lost"] = std::nan("");  // not finite: written as null, read back as missing
  m["summary"] = {{"peak", {{"q", 2.5e5}, {"eps_a", 0.031}}}, {"hit", true}};
  m["zone_e"] = {0.9, 1.1};
  const std::string path = dir.file("runs/r_0/manifest.json");
  write_json_file(path, m);
  const std::string text = read_text(path);
  INFO(text);
  for (const char* shortest : {"\"e0\": 0.1,", "\"third\": 0.6666666666666666,", "\"tiny\": 1e-300,",
                               "\"denormal\": 5e-324,", "\"huge\": 1.7976931348623157e+308,",
                               "\"steps\": 18446744073709551615,", "\"lost\": null,", "\"q\": 250000.0,"})
    CHECK(contains(text, shortest));
  const Json back = read_json_object(path);
  CHECK(back == parse_json(json_text(back), "again"));
  CHECK(back["e0"].get<double>() == 0.1);  // bit for bit
  CHECK(back["third"].get<double>() == third);
  CHECK(back["tiny"].get<double>() == tiny);
  CHECK(back["denormal"].get<double>() == denormal);
  CHECK(back["huge"].get<double>() == huge);
  CHECK(back["steps"].get<std::uint64_t>() == 18446744073709551615u);
  CHECK(back["lost"].is_null());
  CHECK(back["summary"]["peak"]["eps_a"].get<double>() == 0.031);
  std::vector<std::string> keys;
  for (const auto& [k, v] : back.items()) keys.push_back(k);
  CHECK(keys == std::vector<std::string>{"status", "e0", "third", "tiny", "denormal", "huge", "steps", "lost",
                                         "summary", "zone_e"});  // the order they were set in

  JsonObject other;
  other["status"] = "failed";
  other["lost"] = 3.0;
  other["zone_e"] = {1.0, 2.0, third};
  write_json_file(dir.file("runs/r_1/manifest.json"), other);
  const CollectTable t = collect_sweep(dir.path().string());
  std::vector<std::string> names;
  for (const auto& c : t.columns) names.push_back(c.name);
  CHECK(names == std::vector<std::string>{"description", "key", "status", "mu", "e0", "third", "tiny", "denormal",
                                          "huge", "steps", "summary.peak.q", "summary.peak.eps_a", "summary.hit",
                                          "zone_e.0", "zone_e.1", "lost", "zone_e.2"});
  CHECK(t.find("third")->numbers[0] == third);
  CHECK(t.find("summary.peak.q")->numbers[0] == 2.5e5);
  CHECK(t.find("summary.hit")->numbers[0] == 1.0);
  CHECK(t.find("zone_e.1")->numbers == std::vector<double>{1.1, 2.0});
  CHECK(std::isnan(t.find("zone_e.2")->numbers[0]));
  CHECK(t.find("zone_e.2")->numbers[1] == third);
  CHECK(std::isnan(t.find("lost")->numbers[0]));  // null: missing
  CHECK(t.find("lost")->numbers[1] == 3.0);
  REQUIRE(run_grainlab("collect " + quoted(dir.path().string()), dir.file("collect.err")) == 0);
  std::istringstream tsv(read_text(dir.file("collect.tsv")));  // and through collect.tsv
  std::string header, row;
  REQUIRE(std::getline(tsv, header));
  REQUIRE(std::getline(tsv, row));
  const auto cells = [](const std::string& line) {
    std::vector<std::string> out;
    std::istringstream in(line);
    for (std::string c; std::getline(in, c, '\t');) out.push_back(c);
    return out;
  };
  REQUIRE(cells(header) == names);
  const std::vector<std::string> first = cells(row);
  REQUIRE(first.size() == names.size());
  for (std::size_t c = 4; c + 2 < names.size(); ++c) {  // the numbers r_0 has
    INFO(names[c] << " = " << first[c]);
    CHECK(std::strtod(first[c].c_str(), nullptr) == t.columns[c].numbers[0]);
  }
}

TEST_CASE("batch: a manifest that is not valid JSON is refused naming the file and what is wrong", "[batch]") {
  TempDir dir("batch_bad_json");
  write_text(dir.file("runs.tsv"), "!THREADS\tdescription\tkey\tmu\n1\tr_0\t0\t0.3\n");
  fs::create_directories(dir.path() / "runs" / "r_0");
  JsonObject m;
  m["status"] = "finished";
  m["e0"] = 0.61;
  m["summary"] = {{"q", 1.0}};
  const std::string path = dir.file("runs/r_0/manifest.json");
  const std::string whole = json_text(m);
  write_text(path, whole.substr(0, whole.find("\"summary\"")));  // cut off after `"e0": 0.61,`
  const std::string what = input_error([&] { collect_sweep(dir.path().string()); });
  CHECK(contains(what, path + ": not valid JSON: line "));
  CHECK(contains(what, "unexpected end of input"));
  CHECK(contains(input_error([&] { manifest_status(dir.file("runs/r_0")); }), path + ": not valid JSON"));
  REQUIRE(run_grainlab("collect " + quoted(dir.path().string()), dir.file("collect.err")) == 2);
  CHECK(contains(read_text(dir.file("collect.err")), path + ": not valid JSON"));
  CHECK_FALSE(fs::exists(dir.file("collect.tsv")));
  write_text(path, whole + "x");
  CHECK(contains(input_error([&] { collect_sweep(dir.path().string()); }), path + ": not valid JSON"));
  write_text(path, "[1, 2]");
  CHECK(contains(input_error([&] { collect_sweep(dir.path().string()); }), path + ": the top level is a JSON array"));
  write_text(path, "{\"e0\": 0.61}");
  CHECK(contains(input_error([&] { manifest_status(dir.file("runs/r_0")); }), path + ": no \"status\" string"));
  write_text(path, whole);
  CHECK(manifest_status(dir.file("runs/r_0")) == "finished");
  CHECK(manifest_status(dir.file("runs/none")).empty());
}

TEST_CASE("batch: a parallel sweep killed part-way resumes without redoing finished runs", "[batch]") {
  TempDir dir("batch_resume");
  const int jobs = std::min<int>(2, static_cast<int>(allowed_cpus().size()));
  write_box_sweep(dir, 15000, jobs);  // about 0.4 s per run
  const std::string sweep = dir.file("sweep");
  const std::string log = dir.file("sweep1.log");
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 2);
    execl(GRAINLAB_BINARY, GRAINLAB_BINARY, "sweep", dir.file("plan.toml").c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Watch the run directories: two runs at once, then stop the sweep after the first run has finished, at
  // a moment when some run started less than a quarter of a finished run's wall time ago: that run is then
  // certainly interrupted, however loaded the machine (stopping as soon as one run is running and one is
  // finished raced with the running one finishing when the machine was busy).
  using Clock = std::chrono::steady_clock;
  int most_running = 0;
  std::vector<Clock::time_point> started(6);
  std::vector<bool> seen_running(6, false);
  double run_seconds = 0.0;  // wall time of a finished run
  const auto t0 = Clock::now();
  bool stop_now = false;
  while (!stop_now && Clock::now() - t0 < std::chrono::seconds(60)) {
    int running = 0;
    for (int k = 0; k < 6; ++k) {
      const std::string run = sweep + "/runs/box_" + std::to_string(k);
      const std::string st = manifest_status(run);
      if (st == "running" && !seen_running[k]) {
        seen_running[k] = true;
        started[k] = Clock::now();
      }
      running += st == "running";
      if (st == "finished" && run_seconds == 0.0)
        run_seconds = std::stod(json_value(read_text(run + "/manifest.json"), "wall_seconds"));
    }
    most_running = std::max(most_running, running);
    for (int k = 0; k < 6 && run_seconds > 0.0; ++k)
      if (seen_running[k] && manifest_status(sweep + "/runs/box_" + std::to_string(k)) == "running" &&
          std::chrono::duration<double>(Clock::now() - started[k]).count() < 0.25 * run_seconds)
        stop_now = true;
    if (!stop_now) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  REQUIRE(stop_now);
  REQUIRE(kill(pid, SIGTERM) == 0);
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  INFO(read_text(log));
  CHECK(exit_code(status) == 75);
  CHECK(most_running == jobs);
  const std::vector<std::string> first = statuses(sweep);
  REQUIRE(first.size() == 6);
  std::vector<std::string> finished_manifests(6);
  int n_finished = 0, n_interrupted = 0;
  for (std::size_t k = 0; k < 6; ++k) {
    if (first[k] == "finished") {
      ++n_finished;
      finished_manifests[k] = read_text(sweep + "/runs/box_" + std::to_string(k) + "/manifest.json");
    }
    n_interrupted += first[k] == "interrupted";
  }
  CHECK(n_finished >= 1);
  CHECK(n_finished < 6);
  CHECK(n_interrupted >= 1);  // the forwarded SIGTERM made a running run checkpoint and stop

  const std::string err = dir.file("sweep2.log");
  REQUIRE(run_grainlab("sweep " + quoted(dir.file("plan.toml")), err) == 0);
  const std::string second_log = read_text(err);
  INFO(second_log);
  CHECK(contains(second_log, std::to_string(n_finished) + " were finished before (skipped)"));
  const std::vector<std::string> second = statuses(sweep);
  CHECK(second == std::vector<std::string>(6, "finished"));
  int resumed = 0;
  for (std::size_t k = 0; k < 6; ++k) {
    const std::string m = read_text(sweep + "/runs/box_" + std::to_string(k) + "/manifest.json");
    if (!finished_manifests[k].empty()) CHECK(m == finished_manifests[k]);  // not redone
    resumed += !json_value(m, "resumed_from_step").empty();
  }
  CHECK(resumed == n_interrupted);
  // collect: one row per run
  CHECK(lines(read_text(sweep + "/collect.tsv")) == 7);
  // the run logs are kept per run
  CHECK(contains(read_text(sweep + "/runs/box_0/log.txt"), "[box] finished"));
}

TEST_CASE("batch: emitted GNU parallel and Slurm files run the same runs as the pool", "[batch]") {
  TempDir dir("batch_emit");
  write_box_sweep(dir, 2000, 2);
  const std::string plan = quoted(dir.file("plan.toml"));
  const std::string err = dir.file("err.log");
  // reference: the local pool
  REQUIRE(run_grainlab("sweep " + plan + " --out " + quoted(dir.file("pool")), err) == 0);
  const std::string pool_runs = read_text(dir.file("pool/runs.tsv"));
  const std::string pool_commands = read_text(dir.file("pool/commands.txt"));
  auto same_runs = [&](const std::string& other) {
    CHECK(read_text(other + "/runs.tsv") == pool_runs);
    std::string cmds = read_text(other + "/commands.txt");
    for (std::size_t at; (at = cmds.find(other)) != std::string::npos;) cmds.replace(at, other.size(), dir.file("pool"));
    CHECK(cmds == pool_commands);  // the same command lines, up to the sweep directory
    const CollectTable a = collect_sweep(dir.file("pool")), b = collect_sweep(other);
    CHECK(b.find("status")->texts == std::vector<std::string>(6, "finished"));
    for (const char* key : {"steps", "final_Z", "final_kinetic_energy"}) CHECK(a.find(key)->numbers == b.find(key)->numbers);
  };

  SECTION("GNU parallel") {
    if (std::system("command -v parallel >/dev/null 2>&1") != 0) {
      WARN("GNU parallel not installed (scripts/install-deps.sh installs it): emitted file not run");
      return;
    }
    const std::string out = dir.file("gnu");
    REQUIRE(run_grainlab("sweep " + plan + " --out " + quoted(out) + " --emit parallel", err) == 0);
    const std::string script = read_text(out + "/sweep.parallel.sh");
    CHECK(contains(script, "--jobs 2 --joblog parallel.joblog --resume-failed"));
    CHECK(exit_code(std::system(("bash " + quoted(out + "/sweep.parallel.sh") + " >/dev/null 2>" + quoted(err)).c_str())) == 0);
    same_runs(out);
    const std::string joblog = read_text(out + "/parallel.joblog");
    CHECK(lines(joblog) == 7);  // header + one line per run
    // resume: a second call runs nothing again (the job log is not extended)
    CHECK(exit_code(std::system(("bash " + quoted(out + "/sweep.parallel.sh") + " >/dev/null 2>" + quoted(err)).c_str())) == 0);
    CHECK(read_text(out + "/parallel.joblog") == joblog);
  }
  SECTION("Slurm array script, its tasks run by hand with SLURM_ARRAY_TASK_ID") {
    const std::string out = dir.file("slurm");
    REQUIRE(run_grainlab("sweep " + plan + " --out " + quoted(out) + " --emit slurm --throttle 3", err) == 0);
    const std::string script = read_text(out + "/sweep.slurm");
    CHECK(contains(script, "#SBATCH --array=0-5%3\n"));
    CHECK(contains(script, "#SBATCH --cpus-per-task=1\n"));
    CHECK(contains(read_text(out + "/submit.sh"), "--dependency=afterany:"));
    const std::string loop = "for i in 0 1 2 3 4 5; do SLURM_ARRAY_TASK_ID=$i SLURM_ARRAY_JOB_ID=1 bash " +
                             quoted(out + "/sweep.slurm") + " || exit 1; done; bash " + quoted(out + "/collect.slurm");
    CHECK(exit_code(std::system(("(" + loop + ") >/dev/null 2>" + quoted(err)).c_str())) == 0);
    same_runs(out);
    CHECK(lines(read_text(out + "/collect.tsv")) == 7);
    // a task id past the end is an error, not a silent success
    CHECK(exit_code(std::system(("SLURM_ARRAY_TASK_ID=6 bash " + quoted(out + "/sweep.slurm") + " 2>/dev/null").c_str())) == 2);
  }
}

TEST_CASE("batch: one-at-a-time design and linear sensitivity recover an exact linear response", "[batch]") {
  TempDir dir("batch_oat");
  write_text(dir.file("base.toml"), "[job]\nkind = \"box\"\n");
  write_text(dir.file("plan.toml"), "[sweep]\nconfig = \"base.toml\"\ndesign = \"oat\"\n"
                                    "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nbase = 0.5\nvalues = [0.4, 0.5, 0.6]\n"
                                    "[sweep.parameters.mur]\nkey = \"contact.ball_ball.rolling_friction\"\nbase = 0.1\nvalues = [0.2]\n");
  const SweepPlan plan = read_sweep_plan(dir.file("plan.toml"));
  const RunTable t = expand_plan(plan);
  REQUIRE(t.runs.size() == 4);  // base + 2 for mu + 1 for mur
  CHECK(t.runs[0].values == std::vector<std::string>{"0.5", "0.1"});
  CHECK(t.runs[1].values == std::vector<std::string>{"0.4", "0.1"});
  CHECK(t.runs[2].values == std::vector<std::string>{"0.6", "0.1"});
  CHECK(t.runs[3].values == std::vector<std::string>{"0.5", "0.2"});
  // Manifests with phi = 20 + 30 mu - 10 mur (degrees), exactly linear: slopes exact, R² = 1.
  fs::create_directories(plan.out_dir);
  write_text(plan.out_dir + "/runs.tsv", format_run_table(t));
  for (const auto& r : t.runs) {
    fs::create_directories(r.out_dir);
    const double phi = 20.0 + 30.0 * std::stod(r.values[0]) - 10.0 * std::stod(r.values[1]);
    write_text(r.out_dir + "/manifest.json", "{\"status\": \"finished\", \"phi_peak_deg\": " + toml_number(phi) + "}");
  }
  const auto rows = linear_sensitivity(collect_sweep(plan.out_dir), {"mu", "mur"}, {"phi_peak_deg"});
  REQUIRE(rows.size() == 2);
  CHECK(rows[0].slope == Approx(30.0).epsilon(1e-12));
  CHECK(rows[1].slope == Approx(-10.0).epsilon(1e-12));
  CHECK(rows[0].r_squared == Approx(1.0).epsilon(1e-12));
  // elasticity at the mean of the design: mean mu = 0.5, mean mur = 0.125, mean phi = 20 + 15 - 1.25
  CHECK(rows[0].elasticity == Approx(30.0 * 0.5 / 33.75).epsilon(1e-12));
  CHECK(rows[1].elasticity == Approx(-10.0 * 0.125 / 33.75).epsilon(1e-12));
  CHECK(rows[0].runs == 4);
  CHECK(contains(input_error([&] { linear_sensitivity(collect_sweep(plan.out_dir), {"mu"}, {"q"}); }), "metric 'q'"));
  REQUIRE(run_grainlab("sensitivity " + quoted(plan.out_dir), dir.file("err")) == 0);
  CHECK(contains(read_text(plan.out_dir + "/sensitivity.tsv"), "phi_peak_deg\tmu\t30"));
  CHECK(read_text(plan.out_dir + "/sensitivity_phi_peak_deg.png").substr(1, 3) == "PNG");
}
