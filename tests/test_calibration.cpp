// Calibration (protocols/calibration.hpp): the local linear curve model and its trust-region minimiser against
// an exactly linear response, the stiffness target of the misfit, plan errors, collect.h5 and the sweep's specimen
// cache, and a synthetic calibration of tiny triaxials against curves grainlab itself produced at known parameters.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>

#include "protocols/calibration.hpp"
#include "runtime/batch/collect.hpp"
#include "runtime/batch/plan.hpp"
#include "runtime/output/hdf5.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using namespace grainlab::calibration;
using namespace grainlab::testing;
namespace fs = std::filesystem;

namespace {

/// Outputs (q at 10 measured strains, then ε_v at them) exactly linear in u ∈ [0,1]²: q rises with u0 (a
/// stiffness) and u1 (a friction), ε_v falls with u1 (dilation).
std::vector<double> linear_outputs(const std::vector<double>& u, const std::vector<double>& ea) {
  std::vector<double> out;
  for (double e : ea) out.push_back(1e5 + 4e7 * e * (1.0 + u[0]) + 6e6 * e * u[1]);
  for (double e : ea) out.push_back(0.3 * e - 0.8 * e * u[1] + 0.05 * e * u[0]);
  return out;
}

std::vector<Curve> measured_at(const std::vector<double>& u_true) {
  Curve c;
  c.name = "synthetic";
  for (int i = 1; i <= 10; ++i) c.measured.eps_a.push_back(0.003 * i);
  const auto out = linear_outputs(u_true, c.measured.eps_a);
  c.measured.q.assign(out.begin(), out.begin() + 10);
  c.measured.eps_v.assign(out.begin() + 10, out.end());
  return {c};
}

Sample sample_at(const std::vector<double>& u, const std::vector<Curve>& curves) {
  return {u, {linear_outputs(u, curves[0].measured.eps_a)}};
}

}  // namespace

TEST_CASE("calibration: normalised coordinates, linear and logarithmic", "[calibration]") {
  Parameter lin{"mu", "k", 0.2, 0.6, false, 0.4};
  Parameter lg{"E", "k", 1e8, 1e10, true, 1e9};
  CHECK(to_unit(lin, 0.5) == Approx(0.75));
  CHECK(from_unit(lin, 0.25) == Approx(0.3));
  CHECK(from_unit(lg, 0.5) == Approx(1e9).epsilon(1e-12));  // geometric middle
  CHECK(to_unit(lg, from_unit(lg, 0.37)) == Approx(0.37).epsilon(1e-12));
  CHECK(unit_derivative(lin, 0.1) == Approx(0.4));
  CHECK(unit_derivative(lg, 0.5) == Approx(1e9 * std::log(100.0)).epsilon(1e-12));
}

TEST_CASE("calibration: the linear curve model and its minimiser recover an exactly linear response", "[calibration]") {
  const std::vector<double> truth = {0.3, 0.7};
  const auto curves = measured_at(truth);
  // curve_outputs of a simulated curve sampled finer than the measured one reproduces it at the measured strains.
  {
    std::vector<double> ea, q, ev;
    for (int i = 0; i <= 60; ++i) ea.push_back(0.0005 * i);
    const auto fine = linear_outputs(truth, ea);
    q.assign(fine.begin(), fine.begin() + 61);
    ev.assign(fine.begin() + 61, fine.end());
    const auto out = curve_outputs(ea, q, ev, curves[0].measured);
    for (std::size_t i = 0; i < 10; ++i) {
      CHECK(out[i] == Approx(curves[0].measured.q[i]).epsilon(1e-12));
      CHECK(out[10 + i] == Approx(curves[0].measured.eps_v[i]).epsilon(1e-12));
    }
    const auto total = total_misfit({ea}, {q}, {ev}, curves, MisfitWeights{});
    CHECK(total.total < 1e-20);
    // a simulated curve that stops early leaves NaN beyond its range
    ea.resize(21), q.resize(21), ev.resize(21);  // up to ε_a = 1 %
    const auto short_out = curve_outputs(ea, q, ev, curves[0].measured);
    CHECK(std::isfinite(short_out[2]));
    CHECK(std::isnan(short_out[3]));
  }
  const std::vector<double> c = {0.5, 0.5};
  const std::vector<Sample> samples = {sample_at(c, curves), sample_at({0.75, 0.5}, curves), sample_at({0.5, 0.75}, curves),
                                       sample_at({0.25, 0.5}, curves)};
  const CurveModel m = fit_model(samples, c, 0.25);
  CHECK(m.runs == 4);
  // exact slopes: dq_i/du0 = 4e7 ε_i, dε_v/du1 = −0.8 ε_i
  CHECK(m.slope[0][4][0] == Approx(4e7 * 0.015).epsilon(1e-9));
  CHECK(m.slope[0][14][1] == Approx(-0.8 * 0.015).epsilon(1e-9));
  // Without the stiffness term F is exactly quadratic in u; with it (the default) it is not, and the Gauss–Newton
  // minimiser must reach the same points.
  for (const MisfitWeights w : {MisfitWeights{1.0, 0.0}, MisfitWeights{}}) {
    INFO("stiffness weight " << w.stiffness);
    CHECK(model_misfit(m, truth, curves, w) < 1e-20);
    // The minimiser over the whole box lands on the truth; with a small radius it stops on the trust-region edge
    // in the direction of the truth (u0 down, u1 up), not beyond it.
    const auto x = minimise_model(m, curves, w, 0.5);
    CHECK(x[0] == Approx(truth[0]).margin(1e-6));
    CHECK(x[1] == Approx(truth[1]).margin(1e-6));
    const auto y = minimise_model(m, curves, w, 0.05);
    CHECK(y[0] == Approx(0.45).margin(1e-9));
    CHECK(y[1] == Approx(0.55).margin(1e-9));
    std::vector<double> g;
    std::vector<std::vector<double>> h;
    double f = 0;
    model_quadratic(fit_model(samples, truth, 0.25), curves, w, g, h, f);
    CHECK(f < 1e-20);
    CHECK(std::fabs(g[0]) < 1e-12);
    CHECK(std::fabs(g[1]) < 1e-12);
    CHECK(h[0][0] > 0);
    CHECK(h[0][0] * h[1][1] - h[0][1] * h[1][0] > 0);  // positive definite: both parameters identifiable
    // Exactly quadratic without the stiffness term: the Gauss–Newton quadratic predicts F anywhere.
    if (w.stiffness == 0.0) {
      const std::vector<double> u = {0.9, 0.1};
      const double s0 = u[0] - truth[0], s1 = u[1] - truth[1];
      const double predicted = f + g[0] * s0 + g[1] * s1 + 0.5 * (h[0][0] * s0 * s0 + 2 * h[0][1] * s0 * s1 + h[1][1] * s1 * s1);
      CHECK(model_misfit(m, u, curves, w) == Approx(predicted).epsilon(1e-6));
    }
  }
  // Two samples cannot span two parameters.
  CHECK_THROWS_AS(fit_model({samples[0], samples[1]}, c, 0.25), std::runtime_error);
}

TEST_CASE("calibration: the stiffness target compares secant moduli at fractions of the measured peak", "[calibration]") {
  // Measured: q rises linearly to 1 MPa at ε_a = 1 %, then stays; E25 = E50 = 100 MPa.
  Curve c;
  c.name = "m";
  for (int i = 1; i <= 20; ++i) {
    const double e = 0.001 * i;
    c.measured.eps_a.push_back(e);
    c.measured.q.push_back(1e6 * std::min(e / 0.01, 1.0));
    c.measured.eps_v.push_back(-0.1 * e);
  }
  const auto& ea = c.measured.eps_a;
  // the polyline starts at the origin: 25 % of the peak at 0.25 %, between the second and third point
  CHECK(strain_at_deviator(ea, c.measured.q, 0.25e6) == Approx(0.0025).epsilon(1e-12));
  CHECK(strain_at_deviator(ea, c.measured.q, 0.05e6) == Approx(0.0005).epsilon(1e-12));  // before the first point
  CHECK(strain_at_deviator(ea, c.measured.q, 2e6) == Approx(0.02));                      // never reached: the end
  CHECK(std::isnan(strain_at_deviator({}, {}, 1.0)));
  const auto outputs = [&](double stiffer, double dq) {
    std::vector<double> out;
    for (double e : ea) out.push_back(1e6 * std::min(stiffer * e / 0.01, 1.0) + dq);
    for (double v : c.measured.eps_v) out.push_back(v);
    return out;
  };
  const MisfitWeights w{1.0, 2.0};
  const CurveTerms same = curve_terms(outputs(1.0, 0.0), c, w);
  CHECK(same.residuals.size() == 2 * 20 + std::size(kStiffnessLevels));
  for (double r : same.residuals) CHECK(r == 0.0);  // exactly, not approximately
  // 25 % stiffer below the peak: each secant modulus is 1.25× the measured one.
  const CurveTerms stiff = curve_terms(outputs(1.25, 0.0), c, w);
  CHECK(stiff.stiffness_error == Approx(std::log(1.25)).epsilon(1e-9));
  double f = 0.0;
  for (double r : stiff.residuals) f += r * r;
  const double q2 = stiff.misfit.q_nrmse * stiff.misfit.q_nrmse;
  CHECK(f == Approx(q2 + w.stiffness * std::log(1.25) * std::log(1.25)).epsilon(1e-12));
  CHECK(stiff.misfit.eps_v_nrmse == 0.0);
  // A constant offset of q is no stiffness difference but shows in q_nrmse: 10 kPa over a 1 MPa peak.
  const CurveTerms offset = curve_terms(outputs(1.0, 1e4), c, w);
  CHECK(offset.misfit.q_nrmse == Approx(0.01).epsilon(1e-12));
  // total_misfit of a finer simulated curve through the same points is the same F.
  std::vector<double> fine_ea = {0.0}, fine_q = {0.0}, fine_ev = {0.0};
  for (int i = 1; i <= 40; ++i) {
    fine_ea.push_back(0.0005 * i);
    fine_q.push_back(1e6 * std::min(1.25 * fine_ea.back() / 0.01, 1.0));
    fine_ev.push_back(-0.1 * fine_ea.back());
  }
  const Misfit total = total_misfit({fine_ea}, {fine_q}, {fine_ev}, {c}, w);
  CHECK(total.total == Approx(f).epsilon(1e-9));
  CHECK(total.residuals == stiff.residuals.size());
  // Points the run did not reach are left out (NaN), the stiffness target uses the points it has.
  auto short_out = outputs(1.25, 0.0);
  short_out[19] = short_out[39] = std::numeric_limits<double>::quiet_NaN();
  const CurveTerms part = curve_terms(short_out, c, w);
  CHECK(part.misfit.points == 19);
  CHECK(part.stiffness_error == Approx(std::log(1.25)).epsilon(1e-9));
}

TEST_CASE("calibration: plan errors name the file and key", "[calibration]") {
  TempDir dir("calib_plan");
  write_text(dir.file("base.toml"), "[job]\nkind = \"triaxial\"\n");
  write_text(dir.file("m.tsv"), "0.001 1e5 0.0001\n0.002 2e5 0.0002\n");
  const auto err = [&](const std::string& text) {
    write_text(dir.file("plan.toml"), text);
    return input_error([&] { read_plan(dir.file("plan.toml")); });
  };
  const std::string head = "[calibration]\nconfig = \"base.toml\"\n";
  const std::string mu = "[calibration.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nmin = 0.2\nmax = 0.6\n";
  const std::string curve = "[[calibration.curves]]\nfile = \"m.tsv\"\nset = [\"triaxial.confining_stress=1e5\"]\n";
  CHECK(contains(err(head + mu), "calibration.curves"));
  CHECK(contains(err(head + curve), "calibration.parameters"));
  CHECK(contains(err(head + "[calibration.parameters.mu]\nkey = \"k\"\nmin = 0.6\nmax = 0.2\n" + curve), "parameters.mu.max"));
  CHECK(contains(err(head + "[calibration.parameters.E]\nkey = \"k\"\nmin = 0\nmax = 1\nscale = \"log\"\n" + curve), "must be > 0"));
  CHECK(contains(err(head + mu + "[[calibration.curves]]\nfile = \"m.tsv\"\nsett = []\n"), "curves[0].sett"));
  CHECK(contains(err(head + mu + "[[calibration.curves]]\nfile = \"missing.tsv\"\n"), "not found"));
  CHECK(contains(err(head + "jobz = 2\n" + mu + curve), "jobz"));
  CHECK(contains(err(head + "stiffness_weight = -1\n" + mu + curve), "calibration.stiffness_weight"));
  CHECK(contains(err(head + "stiffness_weight = \"high\"\n" + mu + curve), "calibration.stiffness_weight"));
  write_text(dir.file("plan.toml"), head + mu + curve);
  const Plan p = read_plan(dir.file("plan.toml"));
  REQUIRE(p.curves.size() == 1);
  CHECK(p.curves[0].name == "m");
  CHECK(p.curves[0].overrides == std::vector<std::string>{"triaxial.confining_stress=1e5"});
  CHECK(p.parameters[0].start == Approx(0.4));
}

TEST_CASE("batch: collect.h5 holds one row per run with its column names and text columns", "[batch][calibration]") {
  TempDir dir("calib_collect_h5");
  write_text(dir.file("base.toml"), "[job]\nkind = \"box\"\n");
  write_text(dir.file("plan.toml"), "[sweep]\nconfig = \"base.toml\"\ndesign = \"grid\"\n"
                                    "[sweep.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nvalues = [0.3, 0.4, 0.5]\n");
  const batch::SweepPlan plan = batch::read_sweep_plan(dir.file("plan.toml"));
  const batch::RunTable t = batch::expand_plan(plan);
  batch::write_or_check_run_table(plan, t);
  for (std::size_t r = 0; r < 2; ++r) {  // the third run has not started
    fs::create_directories(t.runs[r].out_dir);
    write_text(t.runs[r].out_dir + "/manifest.json",
               "{\"status\": \"finished\", \"peak_q\": " + std::to_string(1000 * (r + 1)) + "}");
  }
  REQUIRE(run_grainlab("collect " + quoted(plan.out_dir), dir.file("err")) == 0);
  const hdf5::File f = hdf5::File::open_read_only(plan.out_dir + "/collect.h5");
  CHECK(f.int_attribute("rows") == 3);
  const auto table = f.read<double>("table");
  REQUIRE(table.rows() == 3);
  const auto cols = f.open_dataset("table").string_array_attribute("columns");
  REQUIRE(cols.size() == table.cols());
  const auto col = [&](const std::string& n) { return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin()); };
  REQUIRE(col("peak_q") < cols.size());
  REQUIRE(col("mu") < cols.size());
  CHECK(table.values[0 * table.cols() + col("peak_q")] == 1000.0);
  CHECK(table.values[1 * table.cols() + col("peak_q")] == 2000.0);
  CHECK(std::isnan(table.values[2 * table.cols() + col("peak_q")]));
  CHECK(table.values[2 * table.cols() + col("mu")] == 0.5);
  CHECK(f.read<double>("columns/peak_q").values.size() == 3);
  const auto status = f.open_dataset("table").string_array_attribute("status");
  CHECK(status == std::vector<std::string>{"finished", "finished", "not_started"});
  CHECK(f.open_dataset("table").string_array_attribute("description").size() == 3);
}

namespace {

/// A measured-curve file (ε_a q ε_v) from every other row of a run's series.tsv.
void write_measured_from_run(const std::string& run_dir, const std::string& file) {
  const auto s = batch::read_series_file(run_dir + "/series.tsv");
  std::ostringstream out;
  out << "# eps_a q eps_v (from " << run_dir << ")\n";
  for (std::size_t i = 1; i < s.at("eps_a").size(); i += 2)
    out << batch::toml_number(s.at("eps_a")[i]) << " " << batch::toml_number(s.at("q")[i]) << " "
        << batch::toml_number(s.at("eps_v")[i]) << "\n";
  write_text(file, out.str());
}

}  // namespace

TEST_CASE("batch: a sweep with specimen_cache builds the specimen once and the other runs load it", "[batch][calibration]") {
  TempDir dir("calib_specimen_cache");
  small_triaxial_config(dir, "[output]\nhdf5 = false\nplots = false\n");
  write_text(dir.file("plan.toml"), "[sweep]\nconfig = \"tx.toml\"\ndesign = \"grid\"\nname = \"tx\"\njobs = 2\nout = \"sweep\"\n"
                                    "specimen_cache = true\n"
                                    "[sweep.parameters.I]\nkey = \"triaxial.inertial_number\"\nvalues = [1e-3, 2e-3]\n");
  const std::string err = dir.file("err.txt");
  REQUIRE(run_grainlab("sweep " + quoted(dir.file("plan.toml")) + " --quiet", err) == 0);
  const std::string out = dir.file("sweep");
  std::size_t cached = 0;
  for (const auto& e : fs::directory_iterator(out + "/specimens")) cached += e.path().extension() == ".h5";
  CHECK(cached == 1);
  const std::string m0 = read_text(out + "/runs/tx_0/manifest.json"), m1 = read_text(out + "/runs/tx_1/manifest.json");
  CHECK(contains(json_value(m0, "specimen_source"), "built by this run"));
  CHECK(contains(json_value(m1, "specimen_source"), "(cache)"));
  CHECK(json_value(m0, "e0") == json_value(m1, "e0"));  // the same specimen
  CHECK(json_value(m0, "peak_q") != json_value(m1, "peak_q"));  // sheared at other rates
  CHECK(contains(read_text(out + "/commands.txt"), "specimen.cache_dir="));
  const batch::CollectTable t = batch::collect_sweep(out);
  CHECK(t.find("status")->texts == std::vector<std::string>{"finished", "finished"});
}

TEST_CASE("calibration: synthetic triaxial curves give back the modulus, friction and rolling friction they were made with",
          "[calibration][synthetic]") {
  // Truth E* = 1 GPa, μ = 0.5, μr = 0.3; the start is the middle of the normalised box (E* = 632 MPa, μ = 0.4,
  // μr = 0.35). The acceptance: μ and μr within 10 %, E* within 15 %, in 20 runs (docs/validation.md
  // "Calibration": the same holds for four other truths and two other specimen seeds).
  TempDir dir("calib_synthetic");
  // One specimen for every run (built with the sand's set; each run installs its own contact set and re-equilibrates),
  // so the misfit varies with the parameters only, not with specimen-to-specimen scatter.
  small_triaxial_config(dir, "[output]\nhdf5 = false\nplots = false\nfinal_particles = false\n[specimen]\n"
                             "genesis_contact = \"sand\"\ncache_dir = \"specimens\"\n");
  const std::string err = dir.file("err.txt");
  REQUIRE(run_grainlab("run " + quoted(dir.file("tx.toml")) +
                           " --set contact.ball_ball.friction=0.5 --set contact.ball_ball.emod=1e9"
                           " --set contact.ball_ball.rolling_friction=0.3"
                           " --set triaxial.record_strain_increment=0.0005 --quiet --threads 2 --out " +
                           quoted(dir.file("truth")),
                       err) == 0);
  write_measured_from_run(dir.file("truth"), dir.file("measured.tsv"));
  write_text(dir.file("plan.toml"), "[calibration]\nconfig = \"tx.toml\"\njobs = 2\nmax_runs = 20\nmin_radius = 0.02\nout = \"cal\"\n"
                                    "set = [\"triaxial.record_strain_increment=0.0005\"]\n"
                                    "[calibration.parameters.emod]\nkey = \"contact.ball_ball.emod\"\nmin = 2e8\nmax = 2e9\nscale = \"log\"\n"
                                    "[calibration.parameters.mu]\nkey = \"contact.ball_ball.friction\"\nmin = 0.2\nmax = 0.6\n"
                                    "[calibration.parameters.mur]\nkey = \"contact.ball_ball.rolling_friction\"\nmin = 0.1\nmax = 0.6\n"
                                    "[[calibration.curves]]\nfile = \"measured.tsv\"\nname = \"p200\"\n");
  REQUIRE(run_grainlab("calibrate " + quoted(dir.file("plan.toml")) + " --quiet", err) == 0);
  const std::string result = read_text(dir.file("cal/result.json"));
  INFO(result);
  const auto value = [&](const std::string& group, const std::string& key) {
    const auto g = result.find("\"" + group + "\"");
    const auto k = result.find("\"" + key + "\": ", g);
    return std::stod(result.substr(k + key.size() + 4));
  };
  CHECK(std::fabs(value("parameters", "mu") / 0.5 - 1.0) < 0.10);
  CHECK(std::fabs(value("parameters", "mur") / 0.3 - 1.0) < 0.10);
  CHECK(std::fabs(value("parameters", "emod") / 1e9 - 1.0) < 0.15);
  CHECK(std::stoi(json_value(result, "runs")) <= 20);
  CHECK(read_text(dir.file("cal/fit_p200.png")).substr(1, 3) == "PNG");
  // calibration.tsv: a header and one line per parameter set
  std::istringstream tsv(read_text(dir.file("cal/calibration.tsv")));
  std::string line;
  std::getline(tsv, line);
  CHECK(contains(line, "q_nrmse_p200"));
  CHECK(contains(line, "stiffness_error_p200"));
  std::size_t rows = 0;
  while (std::getline(tsv, line)) ++rows;
  CHECK(rows == std::stoul(json_value(result, "parameter_sets")));
}
