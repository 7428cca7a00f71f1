// The table of bad inputs (issue 9): every entry, across the box, genesis and triaxial jobs and sweep plans,
// exits with code 2 before any work, names the file (and key or line) and what is allowed, and leaves no run
// directory. With GRAINLAB_BAD_INPUT_TABLE=FILE set, the test writes the input → message table as Markdown
// (the "What bad input gives" section of docs/config.md is made this way).
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/test_files.hpp"

using namespace grainlab::testing;
namespace fs = std::filesystem;

namespace {

struct BadInput {
  std::string what;                   ///< the mistake, for the table
  std::string base;                   ///< "box", "genesis", "triaxial", "sweep", or a literal config text
  std::string args;                   ///< extra command-line arguments (--set ...)
  std::vector<std::string> expected;  ///< substrings of the message
};

const char* kSand = "cuxhaven_sand.toml";

std::string sand_text() { return read_text(std::string(GRAINLAB_SOURCE_DIR) + "/assets/cuxhaven_sand.toml"); }

std::string replaced(std::string text, const std::string& a, const std::string& b) {
  const auto at = text.find(a);
  REQUIRE(at != std::string::npos);
  return text.replace(at, a.size(), b);
}

std::string genesis_config() {
  return "[job]\nkind = \"genesis\"\nseed = 1\n[sand]\nfile = \"" + std::string(kSand) +
         "\"\n[genesis]\nfinal_edge = 1.5e-3\nexpected_void_ratio = 0.65\npacking_friction = 0.23\n"
         "confining_stress = 100e3\n";
}

std::string triaxial_config() {
  return "[job]\nkind = \"triaxial\"\nseed = 3\n[sand]\nfile = \"" + std::string(kSand) +
         "\"\n[genesis]\nfinal_edge = 1.95e-3\nexpected_void_ratio = 0.6\npacking_friction = 0.03\n"
         "[triaxial]\nconfining_stress = 200e3\nmax_axial_strain = 0.03\ninertial_number = 1e-3\n"
         "critical_state_from = 0.02\nrecord_strain_increment = 0.002\n";
}

}  // namespace

TEST_CASE("bad inputs: each exits with code 2, names file, key or line and what is allowed, writes nothing",
          "[input][badinput]") {
  TempDir dir("bad_input");
  write_small_packing(dir.file("packing.txt"));
  write_text(dir.file("box.toml"), small_box_config(50));
  write_text(dir.file("genesis.toml"), genesis_config());
  write_text(dir.file("triaxial.toml"), triaxial_config());
  write_text(dir.file(kSand), sand_text());
  write_text(dir.file("simple_shear.toml"),
             replaced(read_text(std::string(GRAINLAB_SOURCE_DIR) + "/assets/simple_shear/tiny.toml"),
                      "\"../cuxhaven_sand.toml\"", "\"" + std::string(kSand) + "\""));
  write_text(dir.file("sweep.toml"), "[sweep]\nconfig = \"box.toml\"\ndesign = \"grid\"\n"
                                     "[sweep.parameters.v]\nkey = \"box.wall_speed\"\nvalues = [0.01, 0.02]\n");
  // Broken side files.
  write_text(dir.file("p_header.txt"), "# 2.5 0.01\n0.001 0.001 0.001 0.0005\n");
  write_text(dir.file("p_line.txt"), "# 2 0.01\n0.001 0.001 0.001 0.0005\n0.002 0.002 0.0005\n");
  write_text(dir.file("p_count.txt"), "# 3 0.01\n0.001 0.001 0.001 0.0005\n0.005 0.005 0.005 0.0005\n");
  write_text(dir.file("p_outside.txt"), "# 1 0.01\n0.02 0.001 0.001 0.0005\n");
  write_text(dir.file("p_big.txt"), "# 1 0.01\n0.005 0.005 0.005 0.006\n");
  write_text(dir.file("p_nan.txt"), "# 1 0.01\n0.005 nan 0.005 0.001\n");
  write_text(dir.file("sand_sizes.toml"), replaced(sand_text(), "1.60e-4, 2.00e-4", "2.00e-4, 1.60e-4"));
  write_text(dir.file("sand_passing.toml"), replaced(sand_text(), "8.2, 18.5", "18.5, 8.2"));
  write_text(dir.file("sand_density.toml"), replaced(sand_text(), "density = 2650.0", "density = 2000.0"));
  write_text(dir.file("sand_limits.toml"), replaced(sand_text(), "e_min = 0.48\nroundness", "e_min = 0.80\nroundness"));
  write_text(dir.file("percent.tsv"), "0 0 0\n1.5 4e5 0.1\n");
  write_text(dir.file("backwards.tsv"), "0 0 0\n0.02 4e5 0\n0.01 4e5 0\n");
  write_text(dir.file("sweep_nocfg.toml"), "[sweep]\ndesign = \"grid\"\n[sweep.parameters.v]\nkey = \"a\"\nvalues = [1]\n");
  write_text(dir.file("sweep_design.toml"), "[sweep]\nconfig = \"box.toml\"\ndesign = \"random\"\n"
                                            "[sweep.parameters.v]\nkey = \"a\"\nvalues = [1]\n");

  const std::vector<BadInput> table{
      // box job: keys
      {"`job.steps = 0`", "box", "--set job.steps=0", {"box.toml", "job.steps", "[1, "}},
      {"warm-up not shorter than the run", "box", "--set job.warmup_steps=50", {"job.warmup_steps", "smaller than job.steps"}},
      {"no packing file given", "box", "--set packing.file=\"\"", {"packing.file", "is required"}},
      {"packing file missing", "box", "--set packing.file=nope.txt", {"nope.txt", "cannot open"}},
      {"negative density", "box", "--set packing.density=-1", {"packing.density", "(0, inf]", "kg/m^3"}},
      {"a word where a number belongs", "box", "--set box.wall_speed=fast", {"box.wall_speed", "expected a number"}},
      {"unknown timestep mode", "box", "--set timestep.mode=adaptive", {"timestep.mode", "choose one of \"auto\", \"fixed\""}},
      {"zero fixed timestep", "box", "--set timestep.value=0", {"timestep.value", "(0, inf]"}},
      {"local damping 1", "box", "--set damping.local=1.0", {"damping.local", "[0, 1)"}},
      {"unknown damping velocity", "box", "--set damping.velocity=midpoint",
       {"damping.velocity", "choose one of \"half_step\", \"predictor\""}},
      {"negative skin", "box", "--set neighbor.skin=-1e-6", {"neighbor.skin", "(0, inf]", "m"}},
      {"negative normal stiffness", "box", "--set contact.ball_ball.kn=-5", {"contact.ball_ball.kn", "(0, inf]", "N/m"}},
      {"unknown contact model", "box", "--set contact.ball_ball.model=hertz", {"contact.ball_ball.model", "\"rrlinear\""}},
      {"negative friction", "box", "--set contact.ball_wall.friction=-0.1", {"contact.ball_wall.friction", "[0, inf]"}},
      {"dashpot mode out of range", "box", "--set contact.ball_wall.dashpot_mode=7", {"dashpot_mode", "[0, 3]"}},
      {"series interval 0", "box", "--set output.series_interval=0", {"output.series_interval", "[1, "}},
      {"negative checkpoint period", "box", "--set output.checkpoint_seconds=-1", {"output.checkpoint_seconds", "[0, inf]"}},
      {"overlap limit 0", "box", "--set health.max_overlap_fraction=0", {"health.max_overlap_fraction", "(0, inf]"}},
      {"energy growth factor below 1", "box", "--set health.energy_growth_factor=0.5", {"health.energy_growth_factor", "(1, inf]"}},
      {"gravity with 2 components", "box", "--set 'simulation.gravity=[0,0]'", {"simulation.gravity", "3 numbers"}},
      {"misspelt key", "box", "--set box.wal_speed=0.1", {"box.wal_speed", "unknown key"}},
      {"TOML syntax error", "[job]\nsteps = = 3\n", "", {"cfg.toml:2:", "TOML syntax error"}},
      {"unknown job kind", "box", "--set job.kind=centrifuge", {"job.kind", "\"triaxial\""}},
      // packing files
      {"packing header count not an integer", "box", "--set packing.file=p_header.txt", {"p_header.txt:1:", "not an integer"}},
      {"packing line with 3 numbers", "box", "--set packing.file=p_line.txt", {"p_line.txt:3:", "expected 4 numbers"}},
      {"fewer spheres than the header says", "box", "--set packing.file=p_count.txt", {"p_count.txt", "header says N = 3"}},
      {"sphere centre outside the cube", "box", "--set packing.file=p_outside.txt", {"p_outside.txt:2:", "outside the cube"}},
      {"sphere larger than the cube", "box", "--set packing.file=p_big.txt", {"p_big.txt:2:", "does not fit", "r <= L/2"}},
      {"NaN coordinate", "box", "--set packing.file=p_nan.txt", {"p_nan.txt:2:"}},
      // genesis job
      {"grains do not fit the vessel", "genesis", "--set genesis.final_edge=6e-4 --set genesis.truncate_low=0.95", {"genesis.final_edge", "do not fit the vessel", "allowed final_edge >="}},
      {"too few grains", "genesis", "--set genesis.final_edge=1e-3 --set genesis.truncate_low=0.9", {"genesis.final_edge", "at least 10"}},
      {"a cube of 1 m (unit slip)", "genesis", "--set genesis.final_edge=1.0", {"genesis.final_edge", "grains expected (more than"}},
      {"truncation limits crossed", "genesis", "--set genesis.truncate_low=0.99", {"genesis.truncate_low", "smaller than genesis.truncate_high"}},
      {"cloud porosity 1", "genesis", "--set genesis.cloud_porosity=1", {"genesis.cloud_porosity", "(0, 1)"}},
      {"servo gain boost below 1", "genesis", "--set genesis.servo_gain_boost_max=0.5",
       {"genesis.toml", "genesis.servo_gain_boost_max", "0.5", "[1, 10000]"}},
      {"target friction bracket reversed", "genesis", "--set genesis.target_void_ratio=0.6 --set genesis.target_friction_low=0.6",
       {"genesis.target_friction_low", "smaller than genesis.target_friction_high"}},
      {"negative seed", "genesis", "--set job.seed=-1", {"job.seed", "[0, "}},
      {"uniformity coefficient 1 (no width)", "genesis", "--set sand.uniformity_coefficient=1",
       {"genesis.toml", "sand.uniformity_coefficient", "(1, 20]"}},
      {"unknown compaction contact set", "genesis", "--set genesis.compaction_contact=calibrated",
       {"genesis.compaction_contact", "choose one of \"packing\", \"test\""}},
      {"compaction with the test's set and a packing friction", "genesis", "--set genesis.compaction_contact=test",
       {"genesis.toml", "genesis.packing_friction", "genesis.compaction_contact", "remove one of them"}},
      {"sand asset missing", "genesis", "--set sand.file=missing.toml", {"missing.toml", "not found"}},
      {"sieve sizes not increasing", "genesis", "--set sand.file=sand_sizes.toml", {"sand_sizes.toml", "gsd.size' row 4", "strictly increasing"}},
      {"passing decreasing", "genesis", "--set sand.file=sand_passing.toml", {"sand_passing.toml", "gsd.passing_percent' row 4", "must not decrease"}},
      {"grain density against Gs", "genesis", "--set sand.file=sand_density.toml", {"sand_density.toml", "sand.density", "disagrees with"}},
      {"e_min above e_max", "genesis", "--set sand.file=sand_limits.toml", {"sand_limits.toml", "sand.e_min", "less than sand.e_max"}},
      // triaxial job
      {"b value above 1", "triaxial", "--set triaxial.b_value=1.5", {"triaxial.toml", "triaxial.b_value", "[0, 1]"}},
      {"negative confining stress", "triaxial", "--set triaxial.confining_stress=-5", {"triaxial.confining_stress", "(0, inf]", "Pa"}},
      {"record increment not below the strain target", "triaxial", "--set triaxial.record_strain_increment=0.04",
       {"triaxial.record_strain_increment", "smaller than triaxial.max_axial_strain"}},
      {"critical state window beyond the strain target", "triaxial", "--set triaxial.critical_state_from=0.5",
       {"triaxial.critical_state_from", "smaller than triaxial.max_axial_strain"}},
      {"sigma2 and b both given", "triaxial", "--set triaxial.intermediate_stress=250e3 --set triaxial.b_value=0.5",
       {"triaxial.intermediate_stress", "give one of them"}},
      {"specimen file missing", "triaxial", "--set specimen.file=missing.bin", {"specimen.file", "no such file"}},
      {"measured curve in percent", "triaxial", "--set 'measured.files=[\"percent.tsv\"]'", {"percent.tsv:2:", "not percent"}},
      {"measured strain going back", "triaxial", "--set 'measured.files=[\"backwards.tsv\"]'", {"backwards.tsv:3:", "must increase"}},
      {"negative checkpoint interval", "triaxial", "--set output.checkpoint_interval=-1", {"output.checkpoint_interval", "[0, "}},
      // simple shear job
      {"unknown vertical control of the cap", "simple_shear", "--set shear.vertical_control=volume",
       {"simple_shear.toml", "shear.vertical_control", "\"volume\"", "choose one of \"stress\", \"height\""}},
      // sweep plans and the command line
      {"sweep plan without a config", "sweep_nocfg.toml", "", {"sweep_nocfg.toml", "sweep.config", "is required"}},
      {"sweep plan with an unknown design", "sweep_design.toml", "", {"sweep_design.toml", "sweep.design", "\"sobol\""}},
      {"`--threads 0`", "box", "--threads 0", {"--threads", "[1, 4096]"}},
      {"malformed `--set`", "box", "--set nonsense", {"nonsense", "expected key=value"}},
      {"a memory size that is not one", "box", "--max-memory 3q", {"--max-memory '3q'", "2G, 512M"}},
      {"a job that cannot fit in `--max-memory`", "box", "--max-memory 1M", {"grains needs about", "--max-memory"}},
  };

  const char* table_out = std::getenv("GRAINLAB_BAD_INPUT_TABLE");
  std::ofstream md;
  if (table_out) {
    md.open(table_out);
    md << "| Input | Message (exit code 2, nothing written) |\n|---|---|\n";
  }
  const std::string err = dir.file("err.txt");
  int n = 0;
  for (const BadInput& c : table) {
    const std::string out = dir.file("out_" + std::to_string(n++));
    std::string cmd;
    const bool sweep = c.base.rfind("sweep", 0) == 0;
    if (sweep) {
      cmd = "sweep " + grainlab::testing::quoted(dir.file(c.base)) + " --out " + grainlab::testing::quoted(out) + " --dry-run";
    } else {
      std::string cfg = dir.file(c.base + ".toml");
      if (c.base.find('\n') != std::string::npos) {
        cfg = dir.file("cfg.toml");
        write_text(cfg, c.base);
      }
      cmd = "run " + grainlab::testing::quoted(cfg) + " --quiet --out " + grainlab::testing::quoted(out) + " " + c.args;
    }
    const int rc = run_grainlab(cmd, err);
    const std::string msg = read_text(err);
    INFO("case '" << c.what << "': grainlab " << cmd << "\nstderr: " << msg);
    CHECK(rc == 2);
    CHECK_FALSE(fs::exists(out));
    for (const std::string& e : c.expected) CHECK(contains(msg, e));
    if (md.is_open()) {
      std::string m = msg.substr(0, msg.find('\n'));
      const std::string root = dir.path().string() + "/";
      for (auto at = m.find(root); at != std::string::npos; at = m.find(root)) m.erase(at, root.size());
      for (auto at = m.find('|'); at != std::string::npos; at = m.find('|', at + 2)) m.replace(at, 1, "\\|");
      md << "| " << c.what << (c.args.empty() ? "" : " (`" + c.args + "`)") << " | " << m << " |\n";
    }
  }
  WARN(table.size() << " bad inputs tried");
  CHECK(table.size() >= 30);
}
