#include "protocols/oedometer.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "runtime/output/csv.hpp"
#include "runtime/output/hdf5.hpp"
#include "runtime/output/plot.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

OedometerState measure_oedometer(const Simulation& sim, const CylinderCell& cell, double solid_volume,
                                 double initial_height, int stage) {
  OedometerState s;
  s.step = sim.step_count();
  s.time = sim.time();
  s.stage = stage;
  s.sigma_top = cell.plate_stress(sim, cell.top);
  s.sigma_bottom = cell.plate_stress(sim, cell.bottom);
  s.sigma_a = 0.5 * (s.sigma_top + s.sigma_bottom);
  s.height = cell.height(sim);
  s.eps_a = (initial_height - s.height) / initial_height;
  s.void_ratio = void_ratio(cell.area() * s.height, solid_volume);
  s.sigma_r = cell.radial_stress(sim);
  s.k0 = s.sigma_a > 0.0 ? s.sigma_r / s.sigma_a : 0.0;
  return s;
}

void validate_oedometer_spec(const OedometerSpec& spec, const std::string& source) {
  auto fail = [&](const std::string& key, const std::string& what) {
    throw InputError(source + ": key 'oedometer." + key + "': " + what);
  };
  if (spec.stages.empty()) fail("stages", "the stage list is empty (give at least one axial stress in Pa)");
  for (std::size_t k = 0; k < spec.stages.size(); ++k)
    if (!(spec.stages[k] > 0.0) || !std::isfinite(spec.stages[k]))
      fail("stages", "element " + std::to_string(k + 1) + " is " + std::to_string(spec.stages[k]) +
                         " Pa; every stage stress must be > 0 Pa (compression positive)");
  if (!(spec.stress_tolerance > 0.0 && spec.stress_tolerance <= 1.0)) fail("stress_tolerance", "must be in (0, 1]");
  if (!(spec.ratio_limit > 0.0)) fail("ratio_limit", "must be > 0");
  if (spec.max_steps_per_stage < 1) fail("max_steps_per_stage", "must be >= 1");
  if (spec.check_interval < 1) fail("check_interval", "must be >= 1");
  if (!(spec.servo_relaxation > 0.0 && spec.servo_relaxation <= 1.0)) fail("servo_relaxation", "must be in (0, 1]");
  if (!(spec.servo_max_speed >= 0.0)) fail("servo_max_speed", "must be >= 0 m/s");
}

OedometerResult run_oedometer(Simulation& sim, const CylinderCell& cell, double solid_volume,
                              const OedometerSpec& spec, const OedometerSample& sample) {
  validate_oedometer_spec(spec, "oedometer spec");
  if (!(solid_volume > 0.0)) throw InputError("oedometer: solid volume must be > 0 m^3");
  const double h0 = cell.height(sim);
  OedometerResult result;
  result.initial = measure_oedometer(sim, cell, solid_volume, h0, -1);
  result.initial.ratio_average = compute_diagnostics(sim).ratio_average;
  if (sample) sample(result.initial);

  // Quasi-static plate speed (Q29): I = (v/H) d sqrt(ρ/σ) ≤ 1e-3 at the stage's target, d the mean diameter.
  const ParticleStore& p = sim.particles();
  double d_mean = 0.0, mass = 0.0, volume = 0.0;
  for (std::uint32_t i = 0; i < p.size(); ++i) {
    d_mean += 2.0 * p.radius[i];
    mass += p.mass[i];
    volume += 4.0 / 3.0 * kPi * p.radius[i] * p.radius[i] * p.radius[i];
  }
  d_mean /= static_cast<double>(p.size());
  const double density = mass / volume;
  auto plate_speed = [&](double target) {
    return spec.servo_max_speed > 0.0 ? spec.servo_max_speed
                                      : 1e-3 * cell.height(sim) * std::sqrt(target / density) / d_mean;
  };

  ServoSettings settings;
  settings.relaxation = spec.servo_relaxation;
  settings.max_speed = plate_speed(spec.stages[0]);
  std::vector<PlanarServo> servos{PlanarServo(sim, cell.top, spec.stages[0], constant_area(cell.area()), settings)};
  ServoStageCriteria criteria;
  criteria.stress_tolerance = spec.stress_tolerance;
  criteria.ratio_limit = spec.ratio_limit;
  criteria.check_interval = spec.check_interval;
  criteria.max_steps = spec.max_steps_per_stage;

  OedometerState previous = result.initial;
  double previous_target = result.initial.sigma_top;
  for (std::size_t k = 0; k < spec.stages.size(); ++k) {
    const int index = static_cast<int>(k);
    const double target = spec.stages[k];
    servos[0].set_target_stress(target);
    servos[0].set_max_speed(plate_speed(target));
    const ServoStageReport r = run_servo_stage(sim, servos, criteria, [&](const ServoStageProgress& pr) {
      if (!sample) return;
      OedometerState s = measure_oedometer(sim, cell, solid_volume, h0, index);
      s.ratio_average = pr.ratio_average;
      sample(s);
    });
    servos[0].stop(sim);
    OedometerStage st;
    st.target = target;
    st.loading = target > previous_target;
    st.end = measure_oedometer(sim, cell, solid_volume, h0, index);
    st.end.ratio_average = r.last.ratio_average;
    const double de = st.end.eps_a - previous.eps_a;
    st.modulus = de != 0.0 ? (st.end.sigma_a - previous.sigma_a) / de : 0.0;
    st.steps = r.last.steps;
    st.converged = r.converged();
    st.stress_met = r.last.stresses_converged;
    st.ratio_met = r.last.ratio_converged;
    char head[160];
    std::snprintf(head, sizeof head, "oedometer stage %zu of %zu (sigma_a target %.6g Pa, %s): ", k + 1,
                  spec.stages.size(), target, st.loading ? "loading" : "unloading");
    st.message = head + r.message;
    result.stages.push_back(st);
    previous = st.end;
    previous_target = target;
    if (!st.converged) {
      result.message = st.message;
      return result;
    }
  }
  result.ok = true;
  result.message = "every oedometer stage met both criteria (" + std::to_string(spec.stages.size()) + " stages)";
  return result;
}

std::vector<SeriesColumn> oedometer_series_columns() {
  return {{"step", "-"},       {"time", "s"},        {"stage", "-"}, {"sigma_top", "Pa"},
          {"sigma_bottom", "Pa"}, {"sigma_a", "Pa"}, {"eps_a", "-"}, {"e", "-"},
          {"sigma_r", "Pa"},   {"K0", "-"},          {"R_avg", "-"}};
}

std::vector<double> oedometer_series_row(const OedometerState& s) {
  return {static_cast<double>(s.step), s.time,    static_cast<double>(s.stage), s.sigma_top, s.sigma_bottom,
          s.sigma_a,                   s.eps_a,   s.void_ratio,                 s.sigma_r,   s.k0,
          s.ratio_average};
}

MeasuredCompression read_measured_compression(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the measured compression curve (columns sigma_a eps_a [e])");
  MeasuredCompression c;
  c.name = std::filesystem::path(path).stem().string();
  std::string line;
  int lineno = 0;
  std::size_t columns = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> v;
    for (double x; fields >> x;) v.push_back(x);
    const std::string where = path + ":" + std::to_string(lineno) + ": ";
    if (!fields.eof() || v.size() < 2 || v.size() > 3 || (columns != 0 && v.size() != columns))
      throw InputError(where + "expected 'sigma_a eps_a' or 'sigma_a eps_a e' (Pa, fraction), the same on every row; got '" +
                       line + "'");
    columns = v.size();
    if (!(v[0] > 0.0) || !std::isfinite(v[0])) throw InputError(where + "sigma_a must be > 0 Pa (log axis)");
    if (!(std::fabs(v[1]) <= 1.0)) throw InputError(where + "eps_a outside [-1, 1]: give strains as fractions, not percent");
    c.sigma_a.push_back(v[0]);
    c.eps_a.push_back(v[1]);
    if (columns == 3) c.void_ratio.push_back(v[2]);
  }
  if (c.sigma_a.empty()) throw InputError(path + ": no rows");
  return c;
}

void write_oedometer_outputs(const std::string& out_dir, const OedometerResult& result,
                             const std::vector<MeasuredCompression>& measured) {
  const std::vector<SeriesColumn> columns{
      {"stage", "-"},   {"target", "Pa"}, {"loading", "-"},   {"sigma_a", "Pa"},     {"eps_a", "-"},
      {"e", "-"},       {"sigma_r", "Pa"}, {"K0", "-"},       {"M", "Pa"},           {"sigma_top", "Pa"},
      {"sigma_bottom", "Pa"}, {"height", "m"}, {"steps", "-"}, {"R_avg", "-"}, {"converged", "-"}};
  std::vector<std::vector<double>> rows;
  auto row = [&](int stage, double target, bool loading, const OedometerState& s, double modulus,
                 std::uint64_t steps, bool converged) {
    rows.push_back({static_cast<double>(stage), target, loading ? 1.0 : 0.0, s.sigma_a, s.eps_a, s.void_ratio,
                    s.sigma_r, s.k0, modulus, s.sigma_top, s.sigma_bottom, s.height, static_cast<double>(steps),
                    s.ratio_average, converged ? 1.0 : 0.0});
  };
  // stage −1: the seated specimen the strains are measured from
  row(-1, result.initial.sigma_top, true, result.initial, 0.0, 0, true);
  for (std::size_t k = 0; k < result.stages.size(); ++k) {
    const OedometerStage& s = result.stages[k];
    row(static_cast<int>(k), s.target, s.loading, s.end, s.modulus, s.steps, s.converged);
  }
  {
    SeriesWriter table(out_dir + "/stages.tsv", columns);
    for (const auto& r : rows) table.write_row(r);
  }
  write_csv(out_dir + "/stages.csv", columns, rows);
  {
    // A pending file, committed once complete: a kill while writing never leaves a partial results.h5.
    hdf5::File f = hdf5::File::create_pending(out_dir + "/results.h5");
    hdf5::set_provenance(f, "oedometer (rigid ring, fixed bottom plate, stress-controlled top plate)");
    std::vector<double> block;
    for (const auto& r : rows) block.insert(block.end(), r.begin(), r.end());
    hdf5::create_series_table(f, "stages", columns).append_rows(block);
    f.commit();
  }
  // Plots against log σ_a: the loading branch (seated state and loading stages) and the unloading branch.
  std::vector<double> s_load, ea_load, e_load, s_un, ea_un, e_un;
  bool unloading = false;
  for (const auto& r : rows) {
    unloading = unloading || r[2] == 0.0;
    if (unloading && s_un.empty() && !s_load.empty())  // the branch starts where loading ended
      s_un.push_back(s_load.back()), ea_un.push_back(ea_load.back()), e_un.push_back(e_load.back());
    (unloading ? s_un : s_load).push_back(r[3] / 1e3);
    (unloading ? ea_un : ea_load).push_back(100.0 * r[4]);
    (unloading ? e_un : e_load).push_back(r[5]);
  }
  plot::LinePlot pe, pv;
  pe.title("Oedometer: axial strain").x_label("sigma_a", "kPa").y_label("axial strain", "%").log_x();
  pv.title("Oedometer: void ratio").x_label("sigma_a", "kPa").y_label("void ratio e", "-").log_x();
  plot::Series load{"loading", s_load, ea_load, true, true};
  plot::Series unload{"unloading", s_un, ea_un, true, true};
  pe.add(load);
  pv.add(plot::Series{"loading", s_load, e_load, true, true});
  if (!s_un.empty()) {
    pe.add(unload);
    pv.add(plot::Series{"unloading", s_un, e_un, true, true});
  }
  for (const MeasuredCompression& m : measured) {
    std::vector<double> s_kpa(m.sigma_a), ea_pc(m.eps_a);
    for (double& x : s_kpa) x /= 1e3;
    for (double& x : ea_pc) x *= 100.0;
    pe.add_markers(m.name, s_kpa, ea_pc);
    if (!m.void_ratio.empty()) pv.add_markers(m.name, s_kpa, m.void_ratio);
  }
  pe.write_png(out_dir + "/axial_strain_log_stress.png");
  pv.write_png(out_dir + "/void_ratio_log_stress.png");
}

}  // namespace grainlab
