// Cylinder genesis and the oedometer protocol (docs/physics.md §5.3, §6.2) at small size: seating stress and
// plate force balance, the radial stress against a by-hand contact sum, the height correction, and a small
// oedometer run through the command line (monotonic compression, stiffer unloading, K0 range, both stage
// criteria, M = Δσ_a/Δε_a), plus bad configurations rejected with exit code 2 naming the key.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "protocols/genesis.hpp"
#include "protocols/oedometer.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/output/hdf5.hpp"
#include "tests/test_files.hpp"
#include "tests/vtk_reader.hpp"
#include "tests/xdmf_check.hpp"

using namespace grainlab;
using namespace grainlab::testing;

namespace {

/// A small ring (R = 12 mm) with ≈ 300 grains of 2.0–2.8 mm, the calibrated set, fast packing servo.
CylinderGenesisSpec small_cylinder_spec() {
  CylinderGenesisSpec s;
  s.radius = 12e-3;
  s.seating_stress = 10e3;
  s.packing_friction = 0.15;
  s.ball_ball.emod = 700e6;
  s.ball_ball.kratio = 5.0;
  s.ball_ball.friction = 0.42;
  s.ball_ball.rolling_friction = 0.36;
  s.ball_wall.emod = 700e6;
  s.ball_wall.kratio = 5.0;
  s.ratio_limit = 1e-3;
  s.max_wall_speed = 0.2;
  s.seed = 5;
  s.max_steps_per_stage = 200000;
  return s;
}

std::vector<double> uniform_diameters(double solid_volume, std::uint64_t seed) {
  std::vector<double> d;
  double v = 0.0;
  for (std::uint64_t k = 0; v < solid_volume; ++k) {
    d.push_back(2.0e-3 + 0.8e-3 * counter_uniform(seed, kPurposeDiameter, 0, k));
    v += kPi / 6.0 * d.back() * d.back() * d.back();
  }
  return d;
}

/// σ_r of the ring from the contact results, by hand: Σ F·(x, y)/ρ over its active contacts / (2π R H).
double radial_stress_by_hand(const Simulation& sim, const CylinderCell& cell) {
  const BallMeshContacts& mc = sim.mesh_contacts();
  const WallResultView r = mc.results();
  double f = 0.0;
  for (std::uint32_t c = 0; c < mc.size(); ++c) {
    if (r.overlap[c] < 0.0 || mc.wall[c] != cell.side) continue;
    const Vec3 x = column3(r.contact_point, c), F = column3(r.force_on_wall, c);
    f += (F.x * x.x + F.y * x.y) / std::hypot(x.x, x.y);
  }
  return f / (2.0 * kPi * cell.radius * cell.height(sim));
}

}  // namespace

TEST_CASE("cylinder cell area is the inscribed polygon's", "[oedometer]") {
  CylinderCell c;
  c.radius = 0.05;
  c.facets_around = 4;
  CHECK(c.area() == Approx(2.0 * 0.05 * 0.05).epsilon(1e-12));  // a square inscribed in the circle
  c.facets_around = 1024;
  CHECK(c.area() == Approx(kPi * 0.05 * 0.05).epsilon(1e-5));
}

TEST_CASE("cylinder genesis reaches its seating stress with every stage converged", "[oedometer][genesis]") {
  CylinderGenesisSpec spec = small_cylinder_spec();
  spec.diameters = uniform_diameters(kPi * spec.radius * spec.radius * 10e-3 / 1.7, 1);
  const GenesisResult g = build_cylinder_specimen(spec);
  for (const GenesisStage& s : g.stages) INFO(s.name << ": " << s.steps << " steps, " << s.message);
  REQUIRE(g.stages.size() == 3);
  REQUIRE(g.ok);
  const Simulation& sim = *g.simulation;
  const CylinderCell& cell = g.cylinder;
  CHECK(cell.facets_around >= 64);
  const double top = cell.plate_stress(sim, cell.top), bottom = cell.plate_stress(sim, cell.bottom);
  CHECK(std::fabs(top - spec.seating_stress) <= spec.stress_tolerance * spec.seating_stress);
  // no gravity, frictionless vertical ring: the plates carry the same force at equilibrium
  CHECK(std::fabs(top - bottom) <= 0.03 * spec.seating_stress);
  CHECK(compute_diagnostics(sim).ratio_average <= spec.ratio_limit);
  // radial stress: the ring's radial force equals the contact sum, and the ring is loaded (K0-like ratio)
  CHECK(cell.radial_stress(sim) == Approx(radial_stress_by_hand(sim, cell)).epsilon(1e-9));
  CHECK(g.wall_stress[0] > 0.2 * spec.seating_stress);
  CHECK(g.wall_stress[0] < 1.0 * spec.seating_stress);
  // geometry: the bottom never moved, the grains stayed inside the ring and between the plates
  CHECK(sim.plane(cell.bottom).point.z == 0.0);
  const ParticleStore& p = sim.particles();
  for (std::uint32_t i = 0; i < p.size(); ++i) {
    REQUIRE(std::hypot(p.x[i], p.y[i]) < spec.radius);
    REQUIRE(p.z[i] > 0.0);
    REQUIRE(p.z[i] < cell.height(sim));
  }
  CHECK(g.void_ratio == Approx(cell.area() * cell.height(sim) / g.solid_volume - 1.0).epsilon(1e-12));
  CHECK(g.void_ratio > 0.4);
  CHECK(g.void_ratio < 1.2);

  // a stage that cannot converge within its step limit ends the run with a message naming it (exit code 4)
  OedometerSpec ospec;
  ospec.stages = {400e3, 800e3};
  ospec.max_steps_per_stage = 50;
  const OedometerResult r = run_oedometer(*g.simulation, cell, g.solid_volume, ospec);
  INFO(r.message);
  CHECK_FALSE(r.ok);
  REQUIRE(r.stages.size() == 1);  // the second stage is not attempted
  CHECK_FALSE(r.stages[0].converged);
  CHECK(r.stages[0].steps == 50);
  CHECK(contains(r.message, "oedometer stage 1 of 2"));
  CHECK(contains(r.message, "not converged within the step limit of 50 steps"));
}

TEST_CASE("the height search corrects the grain count once towards the target height", "[oedometer][genesis]") {
  CylinderGenesisSpec spec = small_cylinder_spec();
  const double target = 7e-3;
  // a far too dense guess (e = 0.2) puts too many grains in: the first specimen is too high
  const CylinderHeightSearch s = build_cylinder_specimen_at_height(
      spec, target, 0.2, 0.03, [](double solid) { return uniform_diameters(solid, 2); });
  REQUIRE(s.heights.size() == 2);
  REQUIRE(s.specimen.ok);
  INFO("heights " << s.heights[0] << " -> " << s.heights[1] << " m");
  CHECK(s.heights[0] > 1.15 * target);
  CHECK(std::fabs(s.heights[1] - target) < 0.5 * std::fabs(s.heights[0] - target));
  CHECK(s.grains[1] < s.grains[0]);
  CHECK(s.grains[1] > 0.7 * s.grains[0]);  // the correction factor is bounded to [1/1.3, 1.3]
}

TEST_CASE("a spec with no stages or a stage stress <= 0 is refused before any step", "[oedometer]") {
  OedometerSpec spec;
  CHECK(contains(input_error([&] { validate_oedometer_spec(spec, "cfg.toml"); }), "oedometer.stages"));
  spec.stages = {25e3, -5e3};
  const std::string m = input_error([&] { validate_oedometer_spec(spec, "cfg.toml"); });
  CHECK(contains(m, "cfg.toml"));
  CHECK(contains(m, "element 2"));
}

TEST_CASE("a small oedometer compresses monotonically, unloads stiffer, and meets both stage criteria",
          "[oedometer]") {
  TempDir dir("oedometer");
  const std::string out = dir.file("run");
  const std::string config = std::string(GRAINLAB_SOURCE_DIR) + "/assets/oedometer/small_test.toml";
  const std::string measured = dir.file("measured.tsv");  // a measured curve to overlay (sigma_a eps_a e)
  write_text(measured, "# sigma_a eps_a e\n25e3 0.001 0.74\n50e3 0.002 0.738\n100e3 0.0035 0.735\n");
  const int rc = run_grainlab("run " + quoted(config) + " --quiet --threads 1 --out " + quoted(out) +
                                  " --set measured.files=[" + quoted("\"" + measured + "\"") + "]",
                              dir.file("err"));
  INFO(read_text(dir.file("err")));
  REQUIRE(rc == 0);
  for (const char* f : {"results.h5", "stages.csv", "axial_strain_log_stress.png", "void_ratio_log_stress.png"}) {
    INFO(f);
    CHECK(std::filesystem::file_size(out + "/" + f) > 500);
  }
  const std::string manifest = read_text(out + "/manifest.json");
  const auto grains = static_cast<std::size_t>(std::stoll(json_value(manifest, "grains")));
  {  // results.h5 (docs/hdf5_layout.md): stages, series, final particles and contacts, described by results.xmf
    const hdf5::File h5 = hdf5::File::open_read_only(out + "/results.h5");
    CHECK(h5.string_attribute("units") == "SI");
    CHECK(h5.string_attribute("job") == "oedometer");
    CHECK(contains(h5.string_attribute("manifest"), "\"status\": \"finished\""));
    CHECK(h5.read<double>("stages").rows() == table_rows(read_text(out + "/stages.tsv")).size());
    CHECK(h5.read<double>("series").rows() == table_rows(read_text(out + "/series.tsv")).size());
    const auto position = h5.read<double>("final/particles/position");
    CHECK(position.rows() == grains);
    CHECK(position.cols() == 3);
    CHECK(h5.read<double>("final/contacts/force").cols() == 3);
    CHECK(check_xdmf_against_h5(out + "/results.xmf", h5, "results.h5") == 4);  // position, radius, velocity, mass
    // the final particles lie inside the ring (diameter from the config) and below the final height
    const double radius = 0.5 * std::stod(json_value(manifest, "diameter"));
    const auto t = table_rows(read_text(out + "/stages.tsv"));
    double r_max = 0.0, z_max = 0.0;
    for (std::size_t i = 0; i < grains; ++i) {
      const double* x = &position.values[3 * i];
      r_max = std::max(r_max, std::hypot(x[0], x[1]));
      z_max = std::max(z_max, x[2]);
    }
    CHECK(r_max < radius);
    CHECK(z_max < t.back()[11]);  // height of the last stage
    CHECK(z_max > 0.5 * t.back()[11]);
  }
  {  // ParaView frames: the seated specimen and the end of each stage, with the collection naming them
    const std::string pvd = read_text(out + "/oedometer.pvd");
    std::size_t sets = 0;
    for (std::size_t at = pvd.find("<DataSet"); at != std::string::npos; at = pvd.find("<DataSet", at + 1)) ++sets;
    CHECK(sets == 2u * 5u);  // seated + 4 stages, particles and contacts
    for (const char* stem : {"seated", "stage01", "stage04"}) {
      INFO(stem);
      CHECK(contains(pvd, std::string("vtk/particles_") + stem + ".vtp"));
      const testing::VtpFile p = testing::read_vtp(read_text(out + "/vtk/particles_" + stem + ".vtp"));
      CHECK(p.piece.at("NumberOfPoints") == grains);
      const testing::VtpFile c = testing::read_vtp(read_text(out + "/vtk/contacts_" + stem + ".vtp"));
      CHECK(c.piece.at("NumberOfLines") > 0);
    }
  }
  CHECK(json_value(manifest, "status") == "\"finished\"");
  CHECK(json_value(manifest, "genesis_ok") == "true");
  // stages.tsv: stage target loading sigma_a eps_a e sigma_r K0 M sigma_top sigma_bottom height steps R_avg converged
  const auto t = table_rows(read_text(out + "/stages.tsv"));
  REQUIRE(t.size() == 5);  // seated state + 4 stages (25, 50, 100, 50 kPa)
  for (const auto& row : t) REQUIRE(row.size() == 15);
  for (std::size_t k = 1; k < t.size(); ++k) {
    INFO("stage " << k);
    CHECK(t[k][14] == 1.0);                                            // converged
    CHECK(std::fabs(t[k][9] - t[k][1]) <= 0.01 * t[k][1]);             // top stress within 1 %
    CHECK(t[k][13] <= 1e-3);                                           // R_avg
    CHECK(t[k][4] == Approx((t[0][11] - t[k][11]) / t[0][11]).epsilon(1e-5));  // ε_a = (H0 − H)/H0 (10 digits in the table)
    const double m = (t[k][3] - t[k - 1][3]) / (t[k][4] - t[k - 1][4]);
    CHECK(t[k][8] == Approx(m).epsilon(1e-5));                         // M = Δσ_a/Δε_a
    CHECK(t[k][7] == Approx(t[k][6] / t[k][3]).epsilon(1e-8));        // K0 = σ_r/σ_a
  }
  // loading: strain up, void ratio down, K0 in [0.3, 0.7]
  for (std::size_t k = 1; k <= 3; ++k) {
    INFO("loading stage " << k << ": eps_a " << t[k][4] << ", e " << t[k][5] << ", K0 " << t[k][7]);
    CHECK(t[k][2] == 1.0);
    CHECK(t[k][4] > t[k - 1][4]);
    CHECK(t[k][5] < t[k - 1][5]);
    CHECK(t[k][7] >= 0.3);
    CHECK(t[k][7] <= 0.7);
  }
  // unloading 100 → 50 kPa is stiffer than loading 50 → 100 kPa
  CHECK(t[4][2] == 0.0);
  INFO("M loading 50->100 kPa " << t[3][8] << " Pa, M unloading 100->50 kPa " << t[4][8] << " Pa");
  CHECK(t[3][8] > 0.0);
  CHECK(t[4][8] > t[3][8]);
  CHECK(t[4][4] < t[3][4]);  // swelling on unloading
  // the series: header, then rows from the seated state through the last stage
  const std::string series = read_text(out + "/series.tsv");
  CHECK(series.rfind(
            "step\ttime\tstage\tsigma_top\tsigma_bottom\tsigma_a\teps_a\te\tsigma_r\tK0\tR_avg\n# units:\t-\ts\t", 0) ==
        0);
  const auto rows = table_rows(series);
  REQUIRE(rows.size() > 5);
  CHECK(rows.front()[2] == -1.0);
  CHECK(rows.back()[2] == 3.0);
}

TEST_CASE("measured compression curves are read strictly", "[oedometer][input]") {
  TempDir dir("oedometer_measured");
  const std::string good = dir.file("lab.tsv");
  write_text(good, "# sigma_a eps_a\n12.5e3 0.0005\n800e3 0.012\n");
  const MeasuredCompression c = read_measured_compression(good);
  CHECK(c.name == "lab");
  CHECK(c.sigma_a.size() == 2);
  CHECK(c.void_ratio.empty());
  const std::string percent = dir.file("percent.tsv");
  write_text(percent, "12.5e3 0.05\n800e3 1.2\n");
  CHECK(contains(input_error([&] { read_measured_compression(percent); }), "percent.tsv:2"));
  const std::string zero = dir.file("zero.tsv");
  write_text(zero, "0 0.01\n");
  CHECK(contains(input_error([&] { read_measured_compression(zero); }), "> 0 Pa"));
  const std::string mixed = dir.file("mixed.tsv");
  write_text(mixed, "1e4 0.01 0.7\n2e4 0.02\n");
  CHECK(contains(input_error([&] { read_measured_compression(mixed); }), "mixed.tsv:2"));
}

TEST_CASE("bad oedometer configurations exit with code 2 naming the key", "[oedometer]") {
  TempDir dir("oedometer_bad");
  const std::string config = std::string(GRAINLAB_SOURCE_DIR) + "/assets/oedometer/small_test.toml";
  const struct {
    const char* set;
    const char* key;
  } cases[] = {{"oedometer.stages=[25e3,-10e3]", "oedometer.stages"},
               {"oedometer.stages=[]", "oedometer.stages"},
               {"oedometer.height=0", "oedometer.height"},
               {"oedometer.diameter=-0.1", "oedometer.diameter"},
               {"oedometer.genesis_servo_gain_boost_max=0.9", "oedometer.genesis_servo_gain_boost_max"},
               {"oedometer.genesis_servo_gain_boost_max=2e4", "[1, 10000]"}};
  for (const auto& c : cases) {
    const std::string out = dir.file("run");
    const int rc = run_grainlab("run " + quoted(config) + " --quiet --out " + quoted(out) + " --set " + quoted(c.set),
                                dir.file("err"));
    const std::string err = read_text(dir.file("err"));
    INFO(c.set << ": " << err);
    CHECK(rc == 2);
    CHECK(contains(err, c.key));
    CHECK_FALSE(std::filesystem::exists(out));  // nothing is written
  }
}

TEST_CASE("oedometer job: a run stopped half-way through loading resumes bit for bit, and a checkpoint of other "
          "inputs is refused",
          "[oedometer][checkpoint]") {
  TempDir dir("oedometer_checkpoint");
  const std::string config = std::string(GRAINLAB_SOURCE_DIR) + "/assets/oedometer/small_test.toml";
  // ~300 grains, a fast genesis servo and three stages: a few seconds a run
  const std::string small = " --set oedometer.scale=16 --set oedometer.genesis_max_wall_speed=1.0"
                            " --set " + quoted("oedometer.stages=[25e3,50e3,25e3]");
  const std::string a = dir.file("a"), b = dir.file("b"), err = dir.file("err");
  REQUIRE(run_grainlab("run " + quoted(config) + " --quiet --threads 1 --out " + quoted(a) + small, err) == 0);
  const std::string ma = read_text(a + "/manifest.json");
  REQUIRE(json_value(ma, "status") == "\"finished\"");
  CHECK_FALSE(std::filesystem::exists(a + "/checkpoint.bin"));  // a finished run does not keep it
  const auto series_a = table_rows(read_text(a + "/series.tsv"));
  REQUIRE(series_a.size() > 10);
  const auto first = static_cast<long long>(series_a.front()[0]);  // the seated state: loading starts here
  const auto last = std::stoll(json_value(ma, "steps"));
  const long long stop = first + (last - first) / 2;

  // stopped half-way (as on SIGTERM): exit 75, the checkpoint and readable outputs up to there
  REQUIRE(run_grainlab("run " + quoted(config) + " --quiet --threads 1 --out " + quoted(b) + small +
                           " --set output.stop_after_steps=" + std::to_string(stop), err) == 75);
  CHECK(std::filesystem::is_regular_file(b + "/checkpoint.bin"));
  const std::string mb = read_text(b + "/manifest.json");
  CHECK(json_value(mb, "status") == "\"interrupted\"");
  CHECK(json_value(mb, "checkpoint_step") == std::to_string(stop));
  CHECK(json_value(read_text(b + "/status.json"), "state") == "\"checkpointed\"");
  const auto series_b = table_rows(read_text(b + "/series.tsv"));
  REQUIRE(series_b.size() > 1);
  REQUIRE(series_b.size() < series_a.size());
  for (std::size_t k = 0; k < series_b.size(); ++k) REQUIRE(series_b[k] == series_a[k]);

  // other trajectory-defining inputs: refused with exit 2, the stopped run left as it was
  REQUIRE(run_grainlab("run " + quoted(config) + " --quiet --out " + quoted(b) + small +
                           " --set oedometer.ratio_limit=2e-3", err) == 2);
  CHECK(contains(read_text(err), "written for other inputs"));
  CHECK(read_text(b + "/manifest.json") == mb);
  CHECK(std::filesystem::is_regular_file(b + "/checkpoint.bin"));

  // resumed with 2 threads (output.* may differ: periodic step checkpoints on the way): the same end, bit for bit,
  // from the kept specimen (no second genesis)
  REQUIRE(run_grainlab("run " + quoted(config) + " --quiet --threads 2 --out " + quoted(b) + small +
                           " --set output.checkpoint_interval=300", err) == 0);
  const std::string mr = read_text(b + "/manifest.json");
  INFO(read_text(err));
  CHECK(json_value(mr, "status") == "\"finished\"");
  CHECK(json_value(mr, "resumed_from_step") == std::to_string(stop));
  CHECK(json_value(mr, "genesis_seconds") == json_value(mb, "genesis_seconds"));
  CHECK(!json_value(mr, "state_hash").empty());
  CHECK(json_value(mr, "state_hash") == json_value(ma, "state_hash"));
  CHECK(json_value(mr, "steps") == json_value(ma, "steps"));
  CHECK(json_value(mr, "stage3_M") == json_value(ma, "stage3_M"));
  for (const char* f : {"series.tsv", "stages.tsv", "stages.csv"}) {
    INFO(f);
    CHECK(read_text(b + "/" + f) == read_text(a + "/" + f));
  }
  CHECK_FALSE(std::filesystem::exists(b + "/checkpoint.bin"));
}
