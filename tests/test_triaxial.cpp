// Triaxial protocol: curve analysis against analytic curves, misfit, measured-curve input, and small tests
// of the whole protocol (servo holds σ3, dense dilates / loose contracts, run directory, resume).
#include <catch2/catch.hpp>

#include <cmath>

#include "protocols/genesis.hpp"
#include "protocols/triaxial.hpp"
#include "runtime/analysis/measurement_sphere.hpp"
#include "runtime/analysis/snapshot.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/output/hdf5.hpp"
#include "runtime/servo.hpp"
#include "tests/test_files.hpp"
#include "tests/vtk_reader.hpp"
#include "tests/xdmf_check.hpp"

using namespace grainlab;
using namespace grainlab::testing;

namespace {

constexpr double kDeg = 180.0 / 3.14159265358979323846;

/// A synthetic test: q rises linearly (slope E) to q_peak at ε_p, then falls linearly to q_cs at 10 % and
/// stays; ε_v contracts with slope c up to ε_t, then dilates with slope −k (dε_v/dε_a = −k) until 12 %, then 0.
std::vector<TriaxialRecord> synthetic_test(double s3, double E, double eps_p, double q_cs, double c, double eps_t,
                                           double k) {
  std::vector<TriaxialRecord> out;
  const double q_peak = E * eps_p;
  for (int i = 0; i <= 200; ++i) {
    TriaxialRecord r;
    r.eps_a = 1e-3 * i;
    r.q = r.eps_a <= eps_p ? E * r.eps_a
                           : (r.eps_a <= 0.10 ? q_peak + (q_cs - q_peak) * (r.eps_a - eps_p) / (0.10 - eps_p) : q_cs);
    r.sigma_xx = r.sigma_yy = s3;
    r.sigma_zz = s3 + r.q;
    r.phi_mob_deg = std::asin(r.q / (r.sigma_zz + s3)) * kDeg;
    const double ea = std::min(r.eps_a, 0.12);
    r.eps_v = ea <= eps_t ? c * ea : c * eps_t - k * (ea - eps_t);
    r.eps_x = r.eps_y = -0.5 * (r.eps_a - r.eps_v);  // ε_v = ε_a + ε_x + ε_y (small strains)
    r.void_ratio = 0.6 - 1.6 * r.eps_v;
    r.inertial_number = 1e-4;
    out.push_back(r);
  }
  return out;
}

}  // namespace

TEST_CASE("triaxial: curve analysis recovers the peak, E50, friction and dilatancy angles of an analytic curve",
          "[triaxial]") {
  const double s3 = 100e3, E = 50e6, eps_p = 0.04, q_cs = 1.5e6, c = 0.2, eps_t = 0.01, k = 0.5;
  const auto rec = synthetic_test(s3, E, eps_p, q_cs, c, eps_t, k);
  const TriaxialSummary s = summarize_triaxial(rec, 0.15, 0.01);
  const double q_peak = E * eps_p;
  CHECK(s.peak_q == Approx(q_peak).epsilon(1e-12));
  CHECK(s.peak_axial_strain == Approx(eps_p).margin(1e-12));
  CHECK(s.e50 == Approx(E).epsilon(1e-9));  // secant to q_peak/2 on the linear branch
  CHECK(s.phi_peak_deg == Approx(std::asin(q_peak / (q_peak + 2 * s3)) * kDeg).epsilon(1e-9));
  CHECK(s.phi_cs_deg == Approx(std::asin(q_cs / (q_cs + 2 * s3)) * kDeg).epsilon(1e-9));
  // sin ψ = −dε_v/(2dε_a − dε_v) with dε_v = −k dε_a: ψ = asin(k/(2 + k)) = 11.54° (not its double, not negative).
  CHECK(s.dilatancy_angle_deg == Approx(std::asin(k / (2.0 + k)) * kDeg).epsilon(1e-9));
  CHECK(std::fabs(s.critical_state_dilatancy_deg) < 1e-9);
  CHECK(s.max_contraction == Approx(c * eps_t).epsilon(1e-12));
  CHECK(s.contraction_to_dilation_strain == Approx(eps_t).margin(1e-12));
  CHECK(s.eps_v_at_10 == Approx(c * eps_t - k * (0.10 - eps_t)).epsilon(1e-9));
  // ν = −ε_3/ε_1 with ε_3 = −(ε_a − ε_v)/2 and ε_v = c ε_a: ν = (1 − c)/2.
  CHECK(s.initial_poisson_ratio == Approx((1.0 - c) / 2.0).epsilon(1e-9));
  CHECK(s.e0 == Approx(0.6));
  CHECK(s.mean_inertial_number == Approx(1e-4));
}

TEST_CASE("triaxial: misfit is zero for identical curves and scales with an offset", "[triaxial]") {
  const auto rec = synthetic_test(100e3, 50e6, 0.04, 1.5e6, 0.2, 0.01, 0.5);
  std::vector<double> ea, q, ev;
  for (const auto& r : rec) ea.push_back(r.eps_a), q.push_back(r.q), ev.push_back(r.eps_v);
  MeasuredCurve m;
  for (std::size_t i = 5; i < rec.size(); i += 10) m.eps_a.push_back(ea[i]), m.q.push_back(q[i]), m.eps_v.push_back(ev[i]);
  const CurveMisfit same = curve_misfit(ea, q, ev, m);
  CHECK(same.points == m.eps_a.size());
  CHECK(same.q_nrmse == Approx(0.0).margin(1e-12));
  CHECK(same.eps_v_nrmse == Approx(0.0).margin(1e-12));
  double q_max = 0.0;
  for (double v : m.q) q_max = std::max(q_max, v);
  MeasuredCurve shifted = m;
  for (double& v : shifted.q) v += 0.1 * q_max;  // sim − measured = −0.1 q_max everywhere
  CHECK(curve_misfit(ea, q, ev, shifted).q_nrmse == Approx(0.1 / 1.1).epsilon(1e-9));  // scaled by the new max
  MeasuredCurve beyond = m;
  beyond.eps_a.push_back(0.5), beyond.q.push_back(0.0), beyond.eps_v.push_back(0.0);  // outside the sim range
  CHECK(curve_misfit(ea, q, ev, beyond).points == m.eps_a.size());
}

TEST_CASE("triaxial: measured curves are read strictly", "[triaxial][input]") {
  TempDir dir("measured");
  const std::string good = dir.file("dense.tsv");
  write_text(good, "# eps_a q eps_v\n0 0 0\n0.01 4e5 0.001\n0.02 6e5 -0.002\n");
  const MeasuredCurve c = read_measured_curve(good);
  CHECK(c.name == "dense");
  CHECK(c.q.size() == 3);
  CHECK(c.eps_v[2] == Approx(-0.002));
  const std::string percent = dir.file("percent.tsv");
  write_text(percent, "0 0 0\n1.5 4e5 0.1\n");
  CHECK(contains(input_error([&] { read_measured_curve(percent); }), "not percent"));
  const std::string bad = dir.file("bad.tsv");
  write_text(bad, "0 0 0\n0.01 4e5\n");
  const std::string msg = input_error([&] { read_measured_curve(bad); });
  CHECK(contains(msg, "bad.tsv:2"));
  CHECK(contains(msg, "three numbers"));
  const std::string back = dir.file("back.tsv");
  write_text(back, "0 0 0\n0.02 4e5 0\n0.01 4e5 0\n");
  CHECK(contains(input_error([&] { read_measured_curve(back); }), "increase"));
}

TEST_CASE("triaxial: loading rate from the inertial number", "[triaxial]") {
  const double I = 1e-4, p = 300e3, rho = 2650.0, d = 0.3e-3;
  const double rate = strain_rate_for_inertial_number(I, p, rho, d);
  CHECK(1.5 * rate * d / std::sqrt(p / rho) == Approx(I).epsilon(1e-12));
  CHECK(rate == Approx(2.366).epsilon(1e-3));  // docs/physics.md §6.4: γ̇ ≈ 3.5 s⁻¹ ↔ ε̇_a ≈ 2.4 s⁻¹
}

TEST_CASE("triaxial: a dense specimen dilates, a loose one contracts first, and the lateral servo holds sigma3",
          "[triaxial][protocol]") {
  const SandAsset sand = load_sand_asset(std::string(GRAINLAB_SOURCE_DIR) + "/assets/cuxhaven_sand.toml");
  const double edge = 1.95e-3, s3 = 200e3;
  double eps_v_end[2], eps_v_early[2], peak[2], first_modulus[2];
  for (int loose = 0; loose < 2; ++loose) {
    CubeGenesisSpec spec;
    spec.diameters = sample_diameters(sand.gsd, solid_volume_at_void_ratio(edge * edge * edge, 0.6), 1.0,
                                      sand.sampling.trunc_lo, sand.sampling.trunc_hi, 5);
    spec.density = sand.density;
    spec.packing_friction = loose ? 0.5 : 0.03;
    spec.confining_stress = s3;
    spec.ball_ball = sand.ball_ball;
    spec.ball_wall.emod = 700e6;
    spec.ball_wall.kratio = 5.0;
    GenesisResult g = build_cube_specimen(spec);
    REQUIRE(g.ok);
    const double d50 = sample_gradation(spec.diameters).d50;
    TriaxialSpec ts;
    ts.confining_stress = s3;
    ts.axial_strain_rate = strain_rate_for_inertial_number(1e-3, s3, sand.density, d50);
    ts.max_axial_strain = 0.04;
    ts.record_strain_increment = 0.002;
    ts.lateral_servo.max_speed = 10.0 * 0.5 * ts.axial_strain_rate * g.edge[2];
    TriaxialTest test(*g.simulation, ts, d50, sand.density);
    std::vector<TriaxialRecord> rec{test.record()};
    while (!test.finished()) {
      test.step();
      if (test.record_due()) rec.push_back(test.record());
    }
    rec.push_back(test.record());
    {  // walls against the particle-based average stress of the whole specimen (particle form, walls included)
      const BoxWalls box;
      const double volume = box_dimension(*g.simulation, box, 0) * box_dimension(*g.simulation, box, 1) *
                            box_dimension(*g.simulation, box, 2);
      const StressForms st = specimen_stress(grain_state(*g.simulation), contact_list(*g.simulation), volume);
      INFO("loose " << loose);
      CHECK(st.particle(0, 0) == Approx(rec.back().sigma_xx).epsilon(0.03));
      CHECK(st.particle(1, 1) == Approx(rec.back().sigma_yy).epsilon(0.03));
      CHECK(st.particle(2, 2) == Approx(rec.back().sigma_zz).epsilon(0.03));
    }
    // The lateral servo is proportional: its walls follow a dilating specimen with a lag, σ − σ3 = v_wall / G.
    // Measured over the 21 records of this 2 mm specimen: dense +1.1 … +3.3 % (growing with the dilation
    // rate), loose −0.2 … +1.1 %. Each record within 5 % and the mean of each wall within 3 %.
    double mean_error[2] = {0.0, 0.0};
    for (std::size_t i = 1; i < rec.size(); ++i) {
      INFO("loose " << loose << " eps_a " << rec[i].eps_a);
      CHECK(rec[i].sigma_xx == Approx(s3).epsilon(0.05));
      CHECK(rec[i].sigma_yy == Approx(s3).epsilon(0.05));
      CHECK(rec[i].q > 0.0);
      mean_error[0] += (rec[i].sigma_xx - s3) / s3 / static_cast<double>(rec.size() - 1);
      mean_error[1] += (rec[i].sigma_yy - s3) / s3 / static_cast<double>(rec.size() - 1);
    }
    INFO("loose " << loose << ": mean lateral stress error x " << mean_error[0] << ", y " << mean_error[1]);
    CHECK(std::abs(mean_error[0]) < 0.03);
    CHECK(std::abs(mean_error[1]) < 0.03);
    // Along the test: both contract at first (ψ < 0 over the first increment), the dense one dilates at the end
    // (ψ > 0); the first secant modulus is the first tangent modulus; moduli are undefined at the first record.
    CHECK(std::isnan(rec[0].tangent_modulus));
    CHECK(rec[1].dilatancy_angle_deg < 0.0);
    CHECK(rec[1].secant_modulus == Approx(rec[1].tangent_modulus).epsilon(1e-9));
    first_modulus[loose] = rec[1].tangent_modulus;
    if (!loose) CHECK(rec[rec.size() - 2].dilatancy_angle_deg > 0.0);
    const TriaxialSummary s = summarize_triaxial(rec, 0.03, 0.01);
    eps_v_end[loose] = rec.back().eps_v;
    eps_v_early[loose] = rec[1].eps_v;  // ε_a = 0.2 %
    peak[loose] = s.phi_peak_deg;
    INFO("loose " << loose << ": e0 " << s.e0 << " phi_peak " << s.phi_peak_deg << " eps_v(4 %) " << eps_v_end[loose]);
    CHECK(eps_v_early[loose] > 0.0);  // both contract at first (elastic compression)
    CHECK(s.phi_peak_deg > 15.0);
    CHECK(s.phi_peak_deg < 60.0);
  }
  CHECK(eps_v_end[0] < 0.0);            // dense: dilated overall by 4 %
  CHECK(eps_v_end[1] > eps_v_end[0]);   // loose: less dilative
  CHECK(eps_v_end[1] > 0.0);            // loose: still contracted at 4 %
  CHECK(peak[0] > peak[1]);             // dense is stronger
  CHECK(first_modulus[0] > first_modulus[1]);  // and stiffer
}

TEST_CASE("triaxial job: run directory outputs, no recompute, and a stopped run resumes to the same state",
          "[triaxial][cli]") {
  TempDir dir("triaxial_job");
  const std::string cfg = small_triaxial_config(dir);
  const std::string a = dir.file("a"), err = dir.file("err.txt");
  REQUIRE(run_grainlab("run " + quoted(cfg) + " --threads 2 --out " + quoted(a), err) == 0);
  const std::string manifest = read_text(a + "/manifest.json");
  CHECK(json_value(manifest, "status") == "\"finished\"");
  for (const char* key : {"peak_q", "peak_axial_strain", "phi_peak_deg", "phi_cs_deg", "dilatancy_angle_deg", "e0",
                          "inertial_number", "e50_pa", "preparation_seconds", "shear_seconds"}) {
    INFO(key);
    const std::string v = json_value(manifest, key);
    REQUIRE(!v.empty());
    CHECK(std::isfinite(std::stod(v)));
  }
  // A proportional servo lags a dilating specimen (see the protocol test above): measured 2.3–3.7 % here.
  CHECK(std::stod(json_value(manifest, "max_lateral_stress_error")) < 0.05);
  // series.tsv: header of names, units line, rows of as many numbers, strain reaching the target.
  std::istringstream series(read_text(a + "/series.tsv"));
  std::string header, units, line, last;
  std::getline(series, header);
  std::getline(series, units);
  CHECK(contains(header, "eps_a"));
  CHECK(contains(units, "Pa"));
  std::size_t rows = 0;
  while (std::getline(series, line)) last = line, ++rows;
  CHECK(rows >= 15);
  {  // the specimen artefact: provenance attributes and particles readable without grainlab
    const hdf5::File sp = hdf5::File::open_read_only(a + "/specimen.h5");
    CHECK(sp.double_attribute("void_ratio") == Approx(std::stod(json_value(manifest, "void_ratio"))).epsilon(1e-12));
    CHECK(sp.double_attribute("packing_friction") == Approx(0.03));
    CHECK(sp.string_attribute("fingerprint") == json_value(manifest, "specimen_fingerprint").substr(1, 16));
    CHECK(sp.read<double>("particles/position").cols() == 3);
    CHECK(sp.read<double>("particles/radius").values.size() ==
          static_cast<std::size_t>(std::stoll(json_value(manifest, "grains"))));
    CHECK(sp.read<double>("gsd/passing").values.back() <= 1.0);
  }
  for (const char* f : {"results.h5", "q_axial_strain.png", "volumetric_axial_strain.png", "friction_axial_strain.png",
                        "curves.csv"}) {
    INFO(f);
    CHECK(std::filesystem::file_size(a + "/" + f) > 1000);
  }
  {  // the HDF5 file: self-describing series of the same rows as series.tsv, final particles and contacts
    const hdf5::File h5 = hdf5::File::open_read_only(a + "/results.h5");
    CHECK(h5.string_attribute("units") == "SI");
    CHECK(contains(h5.string_attribute("sign_convention"), "compression positive"));
    const auto series_h5 = h5.read<double>("series");
    CHECK(series_h5.rows() == rows);
    CHECK(h5.open_dataset("series").string_array_attribute("columns").at(2) == "eps_a");
    const auto radius = h5.read<double>("final/particles/radius");
    CHECK(radius.values.size() == static_cast<std::size_t>(std::stoll(json_value(manifest, "grains"))));
    const auto stress = h5.read<double>("final/average_stress_particles");
    const auto wall = h5.open_dataset("final/average_stress_particles").double_array_attribute("wall_stress_xx_yy_zz");
    CHECK(stress.values[8] == Approx(wall[2]).epsilon(0.05));
    CHECK(h5.read<double>("final/contacts/force").cols() == 3);
    // results.xmf: every dataset it names exists in results.h5 with the dimensions it states.
    const std::string xmf = read_text(a + "/results.xmf");
    CHECK(contains(xmf, "TopologyType=\"Polyvertex\" NumberOfElements=\"" + std::to_string(radius.values.size()) + "\""));
    CHECK(check_xdmf_against_h5(a + "/results.xmf", h5, "results.h5") == 4);  // position, radius, velocity, mass
  }
  {  // ParaView frames at 0 % and each 5 % of axial strain reached, with the collection naming them
    const std::string pvd = read_text(a + "/triaxial.pvd");
    const double eps_end = std::stod(json_value(manifest, "max_axial_strain"));
    const int frames = 1 + static_cast<int>(std::floor(eps_end / 0.05 + 1e-9));
    std::size_t sets = 0;
    for (std::size_t at = pvd.find("<DataSet"); at != std::string::npos; at = pvd.find("<DataSet", at + 1)) ++sets;
    CHECK(sets == 2u * static_cast<std::size_t>(frames));
    const testing::VtpFile p0 = testing::read_vtp(read_text(a + "/vtk/particles_eps000.vtp"));
    CHECK(p0.piece.at("NumberOfPoints") == static_cast<std::size_t>(std::stoll(json_value(manifest, "grains"))));
    const testing::VtpFile c0 = testing::read_vtp(read_text(a + "/vtk/contacts_eps000.vtp"));
    CHECK(c0.piece.at("NumberOfLines") > 0);
  }
  CHECK(std::filesystem::is_regular_file(a + "/config.resolved.toml"));
  // A finished run directory is not recomputed.
  REQUIRE(run_grainlab("run " + quoted(cfg) + " --out " + quoted(a), err) == 0);
  CHECK(contains(read_text(err), "not recomputed"));
  // The same shear from the stored specimen, stopped part-way and resumed, ends in the same state.
  const std::string b = dir.file("b");
  // (its config names another seed: the specimen's own seed and grain count are the ones reported)
  const std::string from_specimen = " --set specimen.file=" + quoted(a + "/specimen.h5") + " --set job.seed=7";
  const auto steps = std::stoll(json_value(manifest, "steps"));
  const auto stop = steps - std::stoll(json_value(manifest, "shear_steps")) / 2;
  REQUIRE(run_grainlab("run " + quoted(cfg) + " --threads 1 --out " + quoted(b) + from_specimen +
                           " --set output.stop_after_steps=" + std::to_string(stop), err) == 75);
  CHECK(json_value(read_text(b + "/manifest.json"), "status") == "\"interrupted\"");
  REQUIRE(run_grainlab("run " + quoted(cfg) + " --threads 2 --out " + quoted(b) + from_specimen, err) == 0);
  const std::string mb = read_text(b + "/manifest.json");
  CHECK(json_value(mb, "state_hash") == json_value(manifest, "state_hash"));
  CHECK(json_value(mb, "peak_q") == json_value(manifest, "peak_q"));
  CHECK(read_text(b + "/series.tsv") == read_text(a + "/series.tsv"));
  CHECK(json_value(mb, "seed") == json_value(manifest, "seed"));
  CHECK(json_value(mb, "grains") == json_value(manifest, "grains"));
  CHECK(contains(json_value(mb, "specimen_file"), "specimen.h5"));
  // Runs that differ only in contact parameters share one specimen (built with the sand's set, then this run's set is
  // installed and re-equilibrated at sigma3 before shearing).
  const std::string shared = " --set specimen.genesis_contact=sand --set specimen.cache_dir=" + quoted(dir.file("cache"));
  REQUIRE(run_grainlab("run " + quoted(cfg) + " --threads 2 --out " + quoted(dir.file("c")) + shared, err) == 0);
  const std::string mc = read_text(dir.file("c") + "/manifest.json");
  CHECK(json_value(mc, "specimen_source") == "\"built by this run\"");
  CHECK(json_value(mc, "reequilibration_steps").empty());  // the sand's set is this run's set
  const std::string other_contact = " --set contact.ball_ball.emod=1.2e9 --set contact.ball_ball.kratio=4"
                                    " --set contact.ball_ball.friction=0.3 --set contact.ball_ball.rolling_friction=0.2";
  REQUIRE(run_grainlab("run " + quoted(cfg) + " --threads 2 --out " + quoted(dir.file("d")) + shared + other_contact,
                       err) == 0);
  const std::string md = read_text(dir.file("d") + "/manifest.json");
  CHECK(contains(json_value(md, "specimen_source"), "(cache)"));
  CHECK(json_value(md, "specimen_fingerprint") == json_value(mc, "specimen_fingerprint"));
  CHECK(std::stoll(json_value(md, "reequilibration_steps")) > 0);
  CHECK(json_value(md, "peak_q") != json_value(mc, "peak_q"));  // and the contact set changed the response
}

TEST_CASE("triaxial job: bad input is refused before any work", "[triaxial][input]") {
  TempDir dir("triaxial_input");
  const std::string err = dir.file("err.txt");
  const std::string cfg = small_triaxial_config(dir);
  CHECK(run_grainlab("run " + quoted(cfg) + " --out " + quoted(dir.file("x")) + " --set triaxial.confining_stress=-5",
                     err) == 2);
  CHECK(contains(read_text(err), "triaxial.confining_stress"));
  CHECK(run_grainlab("run " + quoted(cfg) + " --out " + quoted(dir.file("x")) + " --set triaxial.b_value=1.5", err) == 2);
  CHECK(contains(read_text(err), "triaxial.b_value"));
  CHECK(run_grainlab("run " + quoted(cfg) + " --out " + quoted(dir.file("x")) +
                         " --set specimen.file=" + quoted(dir.file("missing.bin")), err) == 2);
  CHECK(contains(read_text(err), "specimen.file"));
  CHECK(run_grainlab("run " + quoted(cfg) + " --out " + quoted(dir.file("x")) + " --set specimen.file=" + quoted(cfg),
                     err) == 2);  // a file that is not a specimen
  CHECK(contains(read_text(err), "not a readable specimen file"));
  const std::string m = dir.file("m.tsv");
  write_text(m, "0 0 0\n5 1e5 1\n");
  CHECK(run_grainlab("run " + quoted(cfg) + " --out " + quoted(dir.file("x")) + " --set measured.files=[" +
                         quoted("\"" + m + "\"") + "]", err) == 2);
  CHECK(contains(read_text(err), "percent"));
  CHECK(!std::filesystem::exists(dir.file("x")));
}
