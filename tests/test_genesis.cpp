// Specimen genesis by boundary contraction (docs/physics.md §5) at small size: criteria met on every stage,
// final wall stresses within tolerance, e grows with the packing friction, same result for 1 and 2 threads.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "protocols/genesis.hpp"
#include "protocols/specimen.hpp"
#include "runtime/errors.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/parallel.hpp"
#include "runtime/grain_size.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;

namespace {

CubeGenesisSpec small_spec(double packing_friction) {
  CubeGenesisSpec s;
  for (int k = 0; k < 400; ++k) s.diameters.push_back(0.25e-3 + 0.1e-3 * counter_uniform(7, kPurposeDiameter, 0, k));
  s.packing_friction = packing_friction;
  s.confining_stress = 100e3;
  s.ball_ball.emod = 700e6;
  s.ball_ball.kratio = 5.0;
  s.ball_ball.friction = 0.42;
  s.ball_ball.rolling_friction = 0.36;
  s.ball_wall.emod = 700e6;
  s.ball_wall.kratio = 5.0;
  s.seed = 3;
  s.max_steps_per_stage = 300000;
  return s;
}

}  // namespace

TEST_CASE("cube genesis meets every stage criterion and ends at the target stress", "[genesis]") {
  const CubeGenesisSpec spec = small_spec(0.1);
  const GenesisResult r = build_cube_specimen(spec);
  for (const GenesisStage& s : r.stages) INFO(s.name << ": " << s.steps << " steps, " << s.message);
  REQUIRE(r.stages.size() == 3);
  REQUIRE(r.ok);
  CHECK(r.max_overlap_ratio <= spec.overlap_ratio_limit);
  for (double s : r.wall_stress) REQUIRE(std::fabs(s - spec.confining_stress) <= spec.stress_tolerance * spec.confining_stress);
  const Diagnostics d = compute_diagnostics(*r.simulation);
  CHECK(d.ratio_average <= spec.ratio_limit);
  CHECK(d.coordination > 3.0);
  // the test's properties are installed at the end
  CHECK(r.simulation->materials().ball_ball[0].friction == 0.42);
  CHECK(r.void_ratio > 0.4);
  CHECK(r.void_ratio < 1.0);
  // the interior: a sphere 2 d50 inside the nearest wall holds fewer voids than the cell with its wall layer
  const InteriorVoidRatio in = interior_void_ratio(r);
  const double d50 = sample_gradation(spec.diameters).d50;
  CHECK(in.radius == Approx(0.5 * std::min({r.edge[0], r.edge[1], r.edge[2]}) - 2.0 * d50).epsilon(1e-12));
  INFO("e cell " << r.void_ratio << ", interior " << in.void_ratio << " (" << in.grains << " grains)");
  CHECK(in.grains >= 10);
  CHECK(in.void_ratio < r.void_ratio);
  CHECK(in.void_ratio > 0.3);
}

TEST_CASE("target-void-ratio mode aims the interior void ratio when asked", "[genesis]") {
  CubeGenesisSpec spec = small_spec(0.15);
  const GenesisResult first = build_cube_specimen(spec);
  REQUIRE(first.ok);
  const double interior = interior_void_ratio(first).void_ratio;
  REQUIRE(interior < first.void_ratio - 0.01);  // the two measures differ: the test can tell them apart
  VoidRatioTarget target;
  target.interior = true;
  target.target = interior;
  target.tolerance = 1e-9;
  const VoidRatioSearch s = build_cube_specimen_at_void_ratio(spec, target);
  REQUIRE(s.tried.size() >= 1);
  CHECK(s.tried[0].second == interior);  // the search measured the interior, not the cell
  CHECK(s.hit);
}

TEST_CASE("a higher packing friction gives a looser specimen", "[genesis]") {
  const GenesisResult dense = build_cube_specimen(small_spec(0.0));
  const GenesisResult loose = build_cube_specimen(small_spec(0.5));
  REQUIRE(dense.ok);
  REQUIRE(loose.ok);
  INFO("e(mu_pack = 0) = " << dense.void_ratio << ", e(mu_pack = 0.5) = " << loose.void_ratio);
  REQUIRE(loose.void_ratio > dense.void_ratio + 0.05);
}

TEST_CASE("genesis gives the same specimen for 1 and 2 threads", "[genesis]") {
  std::uint64_t hash[2];
  for (int t = 0; t < 2; ++t) {
    ThreadLimit limit(static_cast<std::size_t>(t + 1));
    CubeGenesisSpec spec = small_spec(0.2);
    spec.max_steps_per_stage = 20000;  // the hash compares the state, convergence is not needed here
    hash[t] = build_cube_specimen(spec).simulation->state_hash();
  }
  REQUIRE(hash[0] == hash[1]);
}

TEST_CASE("the genesis job writes the specimen's void ratio, densities, stress and grain count", "[genesis]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("grainlab_genesis_job_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string preset = std::string(GRAINLAB_SOURCE_DIR) + "/assets/genesis/table2_mu0.23.toml";
  const std::string cmd = std::string(GRAINLAB_BINARY) + " run " + preset + " --quiet --threads 1 --out " + dir.string() +
                          " --set genesis.final_edge=1.5e-3 --set genesis.confining_stress=100e3 2> " +
                          (dir.string() + ".err");
  REQUIRE(std::system(cmd.c_str()) == 0);
  std::ifstream in(dir / "manifest.json");
  std::stringstream s;
  s << in.rdbuf();
  const std::string m = s.str();
  for (const char* key : {"\"status\": \"finished\"", "\"void_ratio\"", "\"relative_density\"", "\"mean_stress\"",
                          "\"grains\"", "\"packing_friction\": 0.23", "\"relative_density_simulated_limits\""})
    CHECK(m.find(key) != std::string::npos);
  fs::remove_all(dir);
  fs::remove(dir.string() + ".err");
}

TEST_CASE("target-void-ratio mode finds the packing friction that gives the requested e", "[genesis]") {
  CubeGenesisSpec spec = small_spec(0.15);
  VoidRatioTarget target;
  target.target = 0.90;  // between e(μ_pack = 0) ≈ 0.75 and e(0.5) ≈ 1.04 for this small cube
  target.tolerance = 0.01;
  const VoidRatioSearch s = build_cube_specimen_at_void_ratio(spec, target);
  for (const auto& [mu, e] : s.tried) INFO("mu_pack " << mu << " -> e " << e);
  REQUIRE(s.hit);
  REQUIRE(std::fabs(s.specimen.void_ratio - target.target) <= target.tolerance);
  REQUIRE(s.specimen.ok);
  REQUIRE(s.tried.size() <= 6);
  // e grows with μ_pack over the builds tried
  for (std::size_t a = 0; a < s.tried.size(); ++a)
    for (std::size_t b = 0; b < s.tried.size(); ++b)
      if (s.tried[a].first < s.tried[b].first - 0.02) CHECK(s.tried[a].second < s.tried[b].second);
}

TEST_CASE("a partial contact set keeps the sand's calibrated values for the keys it does not give", "[genesis][input]") {
  const std::string sand = std::string(GRAINLAB_SOURCE_DIR) + "/assets/cuxhaven_sand.toml";
  auto inputs = [&](const std::string& contact) {
    ConfigReader cfg(toml::parse("[sand]\nfile = \"" + sand + "\"\n[genesis]\nfinal_edge = 2e-3\n" + contact), "t.toml");
    return read_cube_genesis_inputs(cfg, 100e3);
  };
  const MaterialPair calibrated = inputs("").sand.ball_ball;
  REQUIRE(calibrated.emod == 700e6);
  REQUIRE(calibrated.rolling_friction == Approx(0.36));
  // Only μ given: E*, κ* and μr stay the sand's (they used to drop to E* 700 MPa, κ 5, μr 0 silently).
  const MaterialPair mu = inputs("[contact.ball_ball]\nfriction = 0.5\n").spec.ball_ball;
  CHECK(mu.friction == 0.5);
  CHECK(mu.rolling_friction == calibrated.rolling_friction);
  CHECK(mu.emod == calibrated.emod);
  CHECK(mu.kratio == calibrated.kratio);
  const MaterialPair stiff = inputs("[contact.ball_ball]\nemod = 1.4e9\n").spec.ball_ball;
  CHECK(stiff.emod == 1.4e9);
  CHECK(stiff.friction == calibrated.friction);
  CHECK(stiff.rolling_friction == calibrated.rolling_friction);
  // The linear model has no rolling resistance; another stiffness form needs both of its values.
  CHECK(inputs("[contact.ball_ball]\nmodel = \"linear\"\n").spec.ball_ball.rolling_friction == 0.0);
  const MaterialPair direct = inputs("[contact.ball_ball]\nkn = 1e5\nks = 2e4\n").spec.ball_ball;
  CHECK(direct.emod == 0.0);
  CHECK(direct.kn == 1e5);
  CHECK(direct.friction == calibrated.friction);
  try {
    inputs("[contact.ball_ball]\nkn = 1e5\n");
    FAIL("kn without ks over the sand's E* must be refused");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("contact.ball_ball.ks") != std::string::npos);
  }
}
