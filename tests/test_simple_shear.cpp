// Stacked-ring simple shear (protocols/simple_shear.hpp): the ring kinematics without grains, a small
// consolidation + shear against the physics of §6.3/§7, and the job's run directory.
#include <cmath>
#include <filesystem>

#include "protocols/job.hpp"
#include "protocols/simple_shear.hpp"
#include "protocols/simple_shear_outputs.hpp"
#include "runtime/errors.hpp"
#include "runtime/grain_size.hpp"
#include <sstream>

#include "runtime/analysis/principal.hpp"
#include "runtime/output/hdf5.hpp"
#include "tests/test_files.hpp"
#include "tests/xdmf_check.hpp"

using namespace grainlab;
using namespace grainlab::testing;
namespace fs = std::filesystem;

namespace {

MaterialPair linear_pair(double emod, double friction) {
  MaterialPair m;
  m.emod = emod;
  m.kratio = 5.0;
  m.friction = friction;
  return m;
}

/// The small ring cell of the protocol tests (~440 grains ×5, D = 16 mm, 4 rings; as assets/simple_shear/tiny.toml).
RingGenesisSpec tiny_ring_genesis(const SandAsset& sand, double packing_friction) {
  RingGenesisSpec g;
  g.cell.radius = 0.008;
  g.cell.height = 0.008;
  g.cell.rings = 4;
  g.cell.ring_width = 0.002;
  g.cell.facets_around = 32;
  g.diameters = sample_diameters(sand.gsd, ring_cell_solid_volume(g.cell, 0.95), 5.0, 0.2, sand.sampling.trunc_hi, 3);
  g.density = sand.density;
  g.packing_friction = packing_friction;
  g.ball_ball = sand.ball_ball;
  g.ball_ring = linear_pair(1.5e9, 0.1);
  g.ball_cap = linear_pair(1.5e9, 0.42);
  g.ratio_limit = 1e-3;
  g.overlap_ratio_limit = 0.02;
  return g;
}

}  // namespace

TEST_CASE("simple shear: a ring stack without grains moves exactly with its prescribed velocities", "[shear]") {
  ParticleStore store;  // the engine needs one particle: it sits on the axis touching nothing
  store.add({0.0, 0.0, 0.005}, 1e-3, 2650.0);
  MaterialTable mat;
  mat.wall_materials = 2;
  mat.ball_ball = {linear_pair(700e6, 0.5)};
  mat.ball_wall = {linear_pair(1.5e9, 0.1), linear_pair(1.5e9, 0.42)};
  SimulationSettings set;
  set.timestep = 1e-5;
  set.skin = 1e-4;
  Simulation sim(std::move(store), mat, set);
  ShearCellSpec spec;
  spec.radius = 0.02;
  spec.height = 0.01;
  spec.rings = 5;
  spec.facets_around = 24;
  const ShearCell cell = add_shear_cell(sim, spec, 0, 1);
  REQUIRE(cell.rings.size() == 5);
  std::vector<std::vector<Vec3>> v0;
  for (std::uint32_t w : cell.rings) {
    const MeshWall& m = sim.mesh_wall(w);
    v0.emplace_back(sim.mesh_walls().vertices.begin() + m.first_vertex,
                    sim.mesh_walls().vertices.begin() + m.first_vertex + m.vertex_count);
    CHECK(m.fixed[2]);
  }
  // ring 1 (index 0) on top: its base is at H − h_r
  CHECK(sim.mesh_wall(cell.rings[0]).reference_point.z == Approx(0.008).epsilon(1e-12));
  CHECK(sim.mesh_wall(cell.rings[4]).reference_point.z == Approx(0.0).margin(1e-15));
  CHECK(grains_outside_cell(sim, cell, 0.02) == 0);
  {  // ring 1 reaches the headroom above the cap: its highest vertex at H (1 + 0.25)
    const MeshWall& m = sim.mesh_wall(cell.rings[0]);
    double top = 0.0;
    for (std::uint32_t i = 0; i < m.vertex_count; ++i) top = std::max(top, sim.mesh_walls().vertices[m.first_vertex + i].z);
    CHECK(top == Approx(0.0125).epsilon(1e-12));
  }
  const double V = 0.01;
  set_laminar_shear(sim, cell, V);
  sim.set_mesh_wall_velocity(cell.rings[2], {0.5 * V, 0.0, 1.0});  // a z component is refused (fixed in z)
  const int steps = 200;
  sim.run(steps);
  const double t = sim.time();
  REQUIRE(t == Approx(steps * 1e-5).epsilon(1e-12));
  for (std::size_t k = 0; k < cell.rings.size(); ++k) {
    const MeshWall& m = sim.mesh_wall(cell.rings[k]);
    const double vx = V * static_cast<double>(k) / 4.0;
    CHECK(m.velocity.z == 0.0);
    for (std::uint32_t i = 0; i < m.vertex_count; ++i) {
      const Vec3 d = sim.mesh_walls().vertices[m.first_vertex + i] - v0[k][i];
      REQUIRE(std::abs(d.x - vx * t) <= 1e-15);
      REQUIRE(std::abs(d.y) <= 1e-18);
      REQUIRE(std::abs(d.z) <= 1e-18);
    }
  }
  CHECK(sim.plane(cell.bottom).point.x == Approx(V * t).epsilon(1e-12));
  CHECK(sim.mesh_contacts().size() == 0);
  CHECK(sim.plane(cell.top).point.x == 0.0);
  CHECK(sim.plane(cell.top).point.z == Approx(0.01).epsilon(1e-15));
  CHECK(shear_cell_height(sim, cell) == Approx(0.01).epsilon(1e-12));
  CHECK(shear_cell_radius(sim, cell) == Approx(0.02).epsilon(1e-12));
  CHECK_THROWS_AS(add_shear_cell(sim, ShearCellSpec{0.02, 0.01, 1, 0.005, 24}, 0, 1), InputError);
}

TEST_CASE("simple shear: inertial-number rate and record fields", "[shear]") {
  // V = I sqrt(σ/ρ) H / d: I = 1e-3, σ = 200 kPa, ρ = 2000 → sqrt = 10 m/s; H/d = 10 → 0.1 m/s
  CHECK(shear_velocity_for_inertial_number(1e-3, 200e3, 2000.0, 1e-3, 1e-2) == Approx(0.1).epsilon(1e-12));
  CHECK_THROWS_AS(shear_velocity_for_inertial_number(0.0, 200e3, 2000.0, 1e-3, 1e-2), InputError);
  const auto& f = shear_record_fields();
  CHECK(f.size() > 30);
  CHECK(std::string(f[2].name) == "gamma");
}

TEST_CASE("simple shear: consolidation holds the stresses, shear follows the laminar kinematics", "[shear][protocol]") {
  const SandAsset sand = load_sand_asset(std::string(GRAINLAB_SOURCE_DIR) + "/assets/cuxhaven_sand.toml");
  const RingGenesisSpec g = tiny_ring_genesis(sand, 0.1);
  RingSpecimen sp = build_ring_specimen(g);
  INFO("grains " << g.diameters.size());
  std::string stages;
  for (const RingStage& s : sp.stages) stages += s.name + ": " + s.message + " (" + std::to_string(s.steps) + " steps); ";
  INFO(stages << " e " << sp.void_ratio << " R " << sp.radius << " H " << sp.height);
  REQUIRE(sp.ok);
  CHECK(sp.vertical_stress == Approx(200e3).epsilon(0.02));
  CHECK(sp.radius < g.cell.radius);  // contracted by the radial servo
  CHECK(sp.void_ratio > 0.45);
  CHECK(sp.void_ratio < 0.95);  // a cell ~5 grains across: the wall layers keep it loose (the cloud is at 0.95)
  Simulation& sim = *sp.simulation;
  const double d50 = sample_gradation(g.diameters).d50;
  SimpleShearSpec s;
  s.shear_velocity = shear_velocity_for_inertial_number(1e-3, 200e3, sand.density, d50, sp.height);
  s.max_shear_strain = 0.03;
  s.record_strain_increment = 0.005;
  s.full_records = {0.0, 0.01};
  s.sphere_radius = 0.35 * sp.height;
  s.cap_servo.max_speed = 10.0 * s.shear_velocity;
  SimpleShearTest test(sim, sp.cell, s, d50, sand.density);
  const double r0 = shear_cell_radius(sim, sp.cell);
  std::vector<ShearRecord> rec{test.record()};
  int full = test.full_record_due() ? 1 : 0;
  if (full) test.full_record();
  while (!test.finished()) {
    test.step();
    if (test.record_due()) rec.push_back(test.record());
    if (test.full_record_due()) {
      test.full_record();
      ++full;
    }
  }
  CHECK(full == 2);
  CHECK(rec.size() >= 6);
  CHECK(std::isnan(rec[0].theta_strain_increment));
  // frozen ring radius; ring k at (k−1)/(n−1) of the bottom plate's displacement
  CHECK(shear_cell_radius(sim, sp.cell) == Approx(r0).epsilon(1e-12));
  const double u = sim.plane(sp.cell.bottom).point.x;
  for (std::size_t k = 0; k < 4; ++k)
    CHECK(sim.mesh_wall(sp.cell.rings[k]).reference_point.x == Approx(u * k / 3.0).margin(1e-12));
  double theta_sum = 0.0;
  for (std::size_t i = 1; i < rec.size(); ++i) {
    const ShearRecord& r = rec[i];
    INFO("gamma " << r.gamma << " tau " << r.tau << " sigma_v " << r.sigma_v << " theta_inc "
                  << r.theta_strain_increment << " theta_sigma " << r.theta_sigma_sphere);
    CHECK(r.sigma_v == Approx(200e3).epsilon(0.1));
    CHECK(r.tau > 0.0);  // bottom plate moving +x: compression-positive σ_xz > 0
    CHECK(r.sphere_sigma_xz > 0.0);
    // the incremental strain of laminar shear: major compression at +45°. In this cell ~5 grains across the
    // sphere's value scatters: over seeds 1–8 of the diameters (two timestep rules) single records ranged
    // 20–62° and the mean over a run's records 35–57°. So each record within ±25°, the mean (below) ±15°:
    // a reversed shear sense (−45°) or a halved/doubled angle still fails.
    CHECK(std::abs(r.theta_strain_increment - 45.0) < 25.0);
    theta_sum += r.theta_strain_increment;
    CHECK(r.theta_sigma_sphere > 0.0);  // the stress rotates towards the shear direction
    CHECK(r.Z_mechanical > 3.0);
    double mean_zone = 0.0;
    for (double z : r.zone_e) mean_zone += z / 6.0;
    CHECK(mean_zone == Approx(1.0).epsilon(0.1));
    CHECK(r.inertial_number < 2e-3);
    CHECK(r.grains_outside == 0);
  }
  CHECK(std::abs(theta_sum / static_cast<double>(rec.size() - 1) - 45.0) < 15.0);
  CHECK(rec.back().gamma >= 0.03);
}

TEST_CASE("simple shear at constant height: H held exactly, σ_v rises for a dense and falls for a loose specimen, "
          "strain at 45°", "[shear][protocol]") {
  const SandAsset sand = load_sand_asset(std::string(GRAINLAB_SOURCE_DIR) + "/assets/cuxhaven_sand.toml");
  struct Case {
    const char* name;
    double packing_friction;
    bool dense;
  };
  for (const Case c : {Case{"dense (packed frictionless)", 0.0, true}, Case{"loose (packed at mu 0.5)", 0.5, false}}) {
    INFO(c.name);
    RingSpecimen sp = build_ring_specimen(tiny_ring_genesis(sand, c.packing_friction));
    REQUIRE(sp.ok);
    Simulation& sim = *sp.simulation;
    const double d50 = sample_gradation(tiny_ring_genesis(sand, c.packing_friction).diameters).d50;
    SimpleShearSpec s;
    s.vertical_control = VerticalControl::height;
    s.shear_velocity = shear_velocity_for_inertial_number(1e-3, 200e3, sand.density, d50, sp.height);
    s.max_shear_strain = 0.04;
    s.record_strain_increment = 0.005;
    s.full_records = {};
    s.sphere_radius = 0.5 * sp.height;
    SimpleShearTest test(sim, sp.cell, s, d50, sand.density);
    const double H0 = shear_cell_height(sim, sp.cell), cap_z = sim.plane(sp.cell.top).point.z;
    std::vector<ShearRecord> rec{test.record()};
    while (!test.finished()) {
      test.step();
      REQUIRE(shear_cell_height(sim, sp.cell) == H0);  // the cap does not move: H to the last bit
      if (test.record_due()) rec.push_back(test.record());
    }
    CHECK(sim.plane(sp.cell.top).point.z == cap_z);
    CHECK(sim.plane(sp.cell.top).point.x == 0.0);
    CHECK(sim.plane(sp.cell.top).point.y == 0.0);
    REQUIRE(rec.size() >= 8);
    const double s0 = rec.front().sigma_v;
    CHECK(s0 == Approx(200e3).epsilon(0.02));  // consolidated under the servo
    double lowest = s0, highest = s0;
    for (const ShearRecord& r : rec) {
      CHECK(r.height == H0);
      CHECK(r.void_ratio == Approx(rec.front().void_ratio).epsilon(1e-6));  // constant volume (up to the lenses)
      CHECK(r.sigma_v_change == Approx(s0 - r.sigma_v).margin(1e-9));
      lowest = std::min(lowest, r.sigma_v);
      highest = std::max(highest, r.sigma_v);
    }
    INFO("sigma_v0 " << s0 << " lowest " << lowest << " highest " << highest << " end " << rec.back().sigma_v);
    // Measured (seed 3): dense 200 -> 1020 kPa (a dilative specimen held at constant volume: σ_v grows), loose
    // 198 -> 46 kPa (a contractive one: σ_v drops, as in an undrained test). Both by far more than ±50 %.
    if (c.dense) {
      CHECK(rec.back().sigma_v > 1.5 * s0);
      CHECK(lowest > 0.9 * s0);
    } else {
      CHECK(rec.back().sigma_v < 0.5 * s0);
      CHECK(highest < 1.1 * s0);
    }
    // the strain of the whole shear in the measurement sphere: constant volume and frozen rings leave ε_xz = γ/2
    // with ε_xx = ε_zz = 0 — the major compression at 45° from z towards x (45° + γ/4 rad for finite γ)
    const GradientFit fit = displacement_gradient(test.initial_state(), grain_state(sim), test.sphere());
    REQUIRE(fit.valid);
    const double theta = 180.0 / M_PI * major_principal_angle_xz(fit.strain_compression());
    INFO("theta " << theta << " deg, eps_xx " << fit.strain(0, 0) << " eps_zz " << fit.strain(2, 2) << " eps_xz "
                  << fit.strain(0, 2) << " gamma " << test.shear_strain());
    // measured: dense 47.1°, loose 47.8° (ε_xx, ε_zz of the ~200 grains inside stay below 0.005 against
    // ε_xz = 0.02); a reversed shear sense (−45°), a halved or doubled angle or a dilating cell fail
    CHECK(std::abs(theta - 45.0) < 4.0);
    CHECK(2.0 * -fit.strain(0, 2) == Approx(test.shear_strain()).epsilon(0.25));
  }
}

TEST_CASE("simple shear job: the tiny preset runs the whole procedure and writes every output", "[shear][cli]") {
  TempDir dir("simple_shear_job");
  const std::string cfg = std::string(GRAINLAB_SOURCE_DIR) + "/assets/simple_shear/tiny.toml";
  const std::string a = dir.file("a"), err = dir.file("err.txt");
  REQUIRE(run_grainlab("run " + quoted(cfg) + " --threads 2 --out " + quoted(a), err) == 0);
  const std::string manifest = read_text(a + "/manifest.json");
  INFO(read_text(err));
  CHECK(json_value(manifest, "status") == "\"finished\"");
  for (const char* key : {"grains", "e0", "final_void_ratio", "peak_stress_ratio", "Z0", "Z_final", "inertial_number",
                          "consolidated_void_ratio", "preparation_seconds", "shear_seconds", "shear_velocity"}) {
    INFO(key);
    const std::string v = json_value(manifest, key);
    REQUIRE(!v.empty());
    CHECK(std::isfinite(std::stod(v)));
  }
  CHECK(std::stod(json_value(manifest, "max_sigma_v_error")) < 0.1);
  CHECK(json_value(manifest, "max_grains_outside") == "0");
  CHECK(std::stod(json_value(manifest, "full_records")) == 4);
  std::istringstream series(read_text(a + "/series.tsv"));
  std::string header, units, line;
  std::getline(series, header);
  std::getline(series, units);
  for (const char* c : {"gamma", "tau", "sigma_v", "void_ratio", "Z_mechanical", "theta_sigma", "non_coaxiality",
                        "zone6_e_norm"})
    CHECK(contains(header, c));
  std::size_t rows = 0;
  while (std::getline(series, line)) ++rows;
  CHECK(rows >= 8);
  for (const char* f : {"results.h5", "tau_gamma.png", "sigma_v_gamma.png", "void_ratio_gamma.png",
                        "zone_void_ratios.png", "zone_void_ratios_gamma.png", "non_coaxiality_gamma.png",
                        "coordination_gamma.png", "columns.png", "rose_xz.png", "force_chains_front_000.png",
                        "force_chains_top_000.png", "force_chains_front_002.png", "force_chains_top_004.png",
                        "curves.csv", "shear.pvd", "vtk/particles_0000_gamma000.vtp",
                        "vtk/contacts_0003_gamma004.vtp", "vtk/rings_0003_gamma004.vtp", "config.resolved.toml"}) {
    INFO(f);
    REQUIRE(std::filesystem::is_regular_file(a + "/" + f));
    CHECK(std::filesystem::file_size(a + "/" + f) > 200);
  }
  const hdf5::File h5 = hdf5::File::open_read_only(a + "/results.h5");
  CHECK(h5.read<double>("series").rows() == rows);
  const auto zones = h5.read<double>("records/gamma_004/zone_void_ratio_normalised");
  CHECK(zones.values.size() == 6);
  CHECK(h5.read<double>("records/gamma_000/columns/0/position").cols() == 3);
  CHECK(h5.read<double>("records/gamma_004/fabric").values.size() == 9);
  // results.xmf: the four full records' grains (position and radius each), datasets as stated; SVG twins of figures
  CHECK(check_xdmf_against_h5(a + "/results.xmf", h5, "results.h5") == 8);
  CHECK(contains(read_text(a + "/results.xmf"), "CollectionType=\"Temporal\""));
  for (const char* f : {"tau_gamma.svg", "force_chains_front_000.svg", "columns.svg"})
    CHECK(contains(read_text(a + "/" + f), "<svg"));
  // a wall-time limit ends the shear early with every output up to there, status "incomplete", exit code 4
  const std::string b = dir.file("b");
  REQUIRE(run_grainlab("run " + quoted(cfg) + " --out " + quoted(b) + " --set output.wall_time_limit=1e-9", err) == 4);
  CHECK(json_value(read_text(b + "/manifest.json"), "status") == "\"incomplete\"");
  CHECK(std::filesystem::is_regular_file(b + "/tau_gamma.png"));
  CHECK(std::filesystem::is_regular_file(b + "/force_chains_front_000.png"));
  // bad input is refused before any work
  CHECK(run_grainlab("run " + quoted(cfg) + " --out " + quoted(dir.file("x")) + " --set shear.rings=1", err) == 2);
  CHECK(contains(read_text(err), "shear.rings"));
  CHECK(run_grainlab("run " + quoted(cfg) + " --out " + quoted(dir.file("x")) + " --set shear.sphere_radius=0.01",
                     err) == 2);
  CHECK(contains(read_text(err), "shear.sphere_radius"));
}

TEST_CASE("simple shear: the summary interpolates the curve and finds the peak stress ratio", "[shear]") {
  std::vector<ShearRecord> rec;
  for (int k = 0; k <= 50; ++k) {  // τ = 1 MPa × γ up to γ = 0.3, σ_v 200 kPa ± 2 %, Δθ = 100 γ degrees
    ShearRecord r;
    r.gamma = 0.01 * k;
    r.tau = 1e6 * std::min(r.gamma, 0.3);
    r.sigma_v = 200e3 * (k % 2 ? 1.02 : 0.99);
    r.stress_ratio = r.tau / r.sigma_v;
    r.void_ratio = 0.6 + 0.1 * r.gamma;
    r.non_coaxiality = 100.0 * r.gamma;
    r.Z = 4.0 - r.gamma;
    r.inertial_number = 1e-4;
    rec.push_back(r);
  }
  const ShearSummary s = summarize_simple_shear(rec, 200e3);
  CHECK(s.e0 == Approx(0.6));
  CHECK(s.final_void_ratio == Approx(0.65));
  CHECK(s.tau_at[1] == Approx(1e5).epsilon(1e-9));   // γ = 10 %
  CHECK(s.tau_at[4] == Approx(3e5).epsilon(1e-9));   // γ = 40 %: on the plateau
  CHECK(s.non_coaxiality_at[3] == Approx(20.0).epsilon(1e-9));
  CHECK(s.peak_stress_ratio == Approx(3e5 / (200e3 * 0.99)).epsilon(1e-12));
  CHECK(s.max_sigma_v_error == Approx(0.02).epsilon(1e-9));
  CHECK(s.Z0 == Approx(4.0));
  CHECK(s.mean_inertial_number == Approx(1e-4));
  rec.resize(10);  // γ ≤ 9 %: later strains not reached
  CHECK(std::isnan(summarize_simple_shear(rec, 200e3).tau_at[2]));
  const auto lines = default_column_lines(0.03);
  REQUIRE(lines.size() == 4);
  CHECK(lines[0].x == Approx(-0.015));
  CHECK(lines[2].x == Approx(0.005));
}

TEST_CASE("simple shear job: a run stopped half-way through the shear resumes bit for bit, a checkpoint of other "
          "inputs is refused, and a wall-time stop continues on a rerun",
          "[shear][cli][checkpoint]") {
  TempDir dir("simple_shear_checkpoint");
  const std::string cfg = std::string(GRAINLAB_SOURCE_DIR) + "/assets/simple_shear/tiny.toml";
  const std::string a = dir.file("a"), b = dir.file("b"), c = dir.file("c"), err = dir.file("err.txt");
  const std::string lean = " --quiet --set output.plots=false";  // the PNGs are not what is compared here
  REQUIRE(run_grainlab("run " + quoted(cfg) + lean + " --threads 1 --out " + quoted(a), err) == 0);
  const std::string ma = read_text(a + "/manifest.json");
  REQUIRE(json_value(ma, "status") == "\"finished\"");
  CHECK_FALSE(std::filesystem::exists(a + "/checkpoint.bin"));
  const auto steps = std::stoll(json_value(ma, "steps")), shear_steps = std::stoll(json_value(ma, "shear_steps"));
  REQUIRE(shear_steps > 100);
  const long long stop = steps - shear_steps / 2;

  // stopped half-way (as on SIGTERM): exit 75, the checkpoint and readable outputs up to there
  REQUIRE(run_grainlab("run " + quoted(cfg) + lean + " --threads 1 --out " + quoted(b) +
                           " --set output.stop_after_steps=" + std::to_string(stop), err) == 75);
  CHECK(std::filesystem::is_regular_file(b + "/checkpoint.bin"));
  const std::string mb = read_text(b + "/manifest.json");
  CHECK(json_value(mb, "status") == "\"interrupted\"");
  CHECK(json_value(read_text(b + "/status.json"), "state") == "\"checkpointed\"");
  const auto rows_a = table_rows(read_text(a + "/series.tsv")), rows_b = table_rows(read_text(b + "/series.tsv"));
  REQUIRE(rows_b.size() >= 2);
  REQUIRE(rows_b.size() < rows_a.size());
  for (std::size_t k = 0; k < rows_b.size(); ++k) REQUIRE(rows_b[k] == rows_a[k]);
  CHECK(std::filesystem::is_regular_file(b + "/shear.pvd"));

  // other trajectory-defining inputs: refused with exit 2, the stopped run left as it was
  REQUIRE(run_grainlab("run " + quoted(cfg) + lean + " --out " + quoted(b) + " --set shear.servo_relaxation=0.4",
                       err) == 2);
  CHECK(contains(read_text(err), "written for other inputs"));
  CHECK(read_text(b + "/manifest.json") == mb);

  // resumed with 2 threads: the same end state, series, curves and full-record frames, bit for bit
  REQUIRE(run_grainlab("run " + quoted(cfg) + lean + " --threads 2 --out " + quoted(b), err) == 0);
  const std::string mr = read_text(b + "/manifest.json");
  INFO(read_text(err));
  CHECK(json_value(mr, "status") == "\"finished\"");
  CHECK(json_value(mr, "resumed_from_step") == std::to_string(stop));
  CHECK(json_value(mr, "preparation_seconds") == json_value(mb, "preparation_seconds"));  // not prepared again
  CHECK(!json_value(mr, "state_hash").empty());
  CHECK(json_value(mr, "state_hash") == json_value(ma, "state_hash"));
  for (const char* key : {"steps", "shear_steps", "records", "full_records", "peak_stress_ratio", "e0", "Z_final",
                          "tau_at_5_percent", "zone_e_norm_at_004", "column_max_deviation_m_at_004"}) {
    INFO(key);
    CHECK(json_value(mr, key) == json_value(ma, key));
  }
  for (const char* f : {"series.tsv", "shear.pvd", "vtk/particles_0000_gamma000.vtp", "vtk/contacts_0003_gamma004.vtp",
                        "vtk/rings_0003_gamma004.vtp"}) {
    INFO(f);
    CHECK(read_text(b + "/" + f) == read_text(a + "/" + f));
  }
  CHECK_FALSE(std::filesystem::exists(b + "/checkpoint.bin"));

  // a wall-time stop (exit 4, "incomplete") keeps a checkpoint: the rerun without the limit finishes the same test
  REQUIRE(run_grainlab("run " + quoted(cfg) + lean + " --out " + quoted(c) + " --set output.wall_time_limit=1e-9",
                       err) == 4);
  CHECK(json_value(read_text(c + "/manifest.json"), "status") == "\"incomplete\"");
  REQUIRE(run_grainlab("run " + quoted(cfg) + lean + " --threads 2 --out " + quoted(c), err) == 0);
  CHECK(json_value(read_text(c + "/manifest.json"), "state_hash") == json_value(ma, "state_hash"));
  CHECK(read_text(c + "/series.tsv") == read_text(a + "/series.tsv"));
}

TEST_CASE("compare: simple shear runs share one figure and one summary table; kinds are not mixed", "[shear][compare]") {
  using namespace grainlab::testing;
  TempDir tmp("compare");
  auto run_dir = [&](const std::string& name, const std::string& header, const std::string& rows,
                     const std::string& manifest) {
    const fs::path d = tmp.path() / name;
    fs::create_directories(d);
    write_text((d / "series.tsv").string(), header + rows);
    write_text((d / "manifest.json").string(), manifest);
    return d.string();
  };
  const std::string shear_header = "# step gamma stress_ratio void_ratio sigma_v\n# units: - - - - Pa\n";
  const std::string a = run_dir("slow", shear_header, "0 0 0 0.58 200000\n10 0.1 0.40 0.62 205000\n20 0.2 0.45 0.66 203000\n",
                                R"({"e0": 0.58, "peak_stress_ratio": 0.45, "grains": 1000})");
  const std::string b = run_dir("fast", shear_header, "0 0 0 0.58 200000\n10 0.1 0.42 0.63 210000\n",
                                R"({"e0": 0.58, "peak_stress_ratio": 0.42, "grains": 1000})");
  const std::string out = tmp.file("cmp");
  REQUIRE(grainlab::compare_runs_command({{a, b}, out, {}}) == 0);
  for (const char* f : {"compare_simple_shear.png", "compare_stress_ratio.png", "compare_void_ratio.png",
                        "compare_vertical_stress.png", "compare_summary.tsv"})
    CHECK(fs::file_size(fs::path(out) / f) > 0);
  std::istringstream table(read_text(out + "/compare_summary.tsv"));
  std::string header, row_a, row_b, extra;
  std::getline(table, header);
  std::getline(table, row_a);
  std::getline(table, row_b);
  CHECK(contains(header, "peak_stress_ratio"));
  CHECK(row_a.rfind("slow\t0.58\t0.45\t", 0) == 0);  // runs in the order given, numbers from their manifests
  CHECK(row_b.rfind("fast\t0.58\t0.42\t", 0) == 0);
  CHECK(!std::getline(table, extra));

  const std::string tri = run_dir("tri", "# step eps_a q eps_v phi_mob\n", "0 0 0 0 0\n1 0.01 1e5 0.001 20\n", "{}");
  CHECK(contains(input_error([&] { grainlab::compare_runs_command({{a, tri}, out, {}}); }), "not the same kind"));
  write_text(tmp.file("measured.tsv"), "# eps_a q eps_v\n0 0 0\n0.01 1e5 0.001\n");
  CHECK(contains(input_error([&] { grainlab::compare_runs_command({{a}, "", {tmp.file("measured.tsv")}}); }),
                 "--measured"));
  const std::string odd = run_dir("odd", "# step time kinetic_energy\n", "0 0 0\n", "{}");
  CHECK(contains(input_error([&] { grainlab::compare_runs_command({{odd}, "", {}}); }), "neither a triaxial series"));
  // A triaxial run alone still draws the triaxial figures.
  REQUIRE(grainlab::compare_runs_command({{tri}, out, {}}) == 0);
  CHECK(fs::file_size(fs::path(out) / "compare_q.png") > 0);
}
