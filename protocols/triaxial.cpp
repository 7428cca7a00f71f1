#include "protocols/triaxial.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "runtime/analysis/measurement_sphere.hpp"
#include "runtime/analysis/snapshot.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

namespace {

constexpr double kDegree = 180.0 / 3.14159265358979323846;
const BoxWalls kBox{};

/// Linear interpolation of y(x) on increasing xs; NaN outside [xs.front(), xs.back()].
double interpolate(const std::vector<double>& xs, const std::vector<double>& ys, double x) {
  if (xs.empty() || x < xs.front() || x > xs.back()) return NAN;
  const auto it = std::lower_bound(xs.begin(), xs.end(), x);
  const auto k = static_cast<std::size_t>(it - xs.begin());
  if (k == 0 || xs[k] == x) return ys[k];
  const double t = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
  return ys[k - 1] + t * (ys[k] - ys[k - 1]);
}

}  // namespace

const std::vector<RecordColumn<TriaxialRecord>>& triaxial_record_fields() {
  using R = TriaxialRecord;
  static const std::vector<RecordColumn<R>> fields{
      {"step", "-", &R::step},
      {"time", "s", &R::time},
      {"eps_a", "-", &R::eps_a},
      {"eps_x", "-", &R::eps_x},
      {"eps_y", "-", &R::eps_y},
      {"eps_v", "-", &R::eps_v},
      {"eps_a_log", "-", &R::eps_a_log},
      {"eps_v_log", "-", &R::eps_v_log},
      {"sigma_xx", "Pa", &R::sigma_xx},
      {"sigma_yy", "Pa", &R::sigma_yy},
      {"sigma_zz", "Pa", &R::sigma_zz},
      {"p", "Pa", &R::p},
      {"q", "Pa", &R::q},
      {"void_ratio", "-", &R::void_ratio},
      {"phi_mob", "deg", &R::phi_mob_deg},
      {"b_value", "-", &R::b_value},
      {"Z", "-", &R::Z},
      {"Z_mechanical", "-", &R::Z_mechanical},
      {"Z_walls", "-", &R::Z_walls},
      {"ratio_average", "-", &R::ratio_average},
      {"inertial_number", "-", &R::inertial_number},
      {"kinetic_energy", "J", &R::kinetic_energy},
      {"lateral_stress_error", "-", &R::lateral_stress_error},
      {"secant_modulus", "Pa", &R::secant_modulus},
      {"tangent_modulus", "Pa", &R::tangent_modulus},
      {"dilatancy_angle", "deg", &R::dilatancy_angle_deg},
      {"void_ratio_sphere", "-", &R::void_ratio_sphere},
      {"p_sphere", "Pa", &R::p_sphere},
      {"q_sphere", "Pa", &R::q_sphere},
  };
  return fields;
}

double strain_rate_for_inertial_number(double inertial_number, double mean_stress, double density, double d50) {
  return inertial_number * std::sqrt(mean_stress / density) / (1.5 * d50);
}

TriaxialTest::TriaxialTest(Simulation& sim, const TriaxialSpec& spec, double d50, double density)
    : sim_(sim), spec_(spec), d50_(d50), density_(density) {
  for (int a = 0; a < 3; ++a) state_.initial_edge[a] = edge(a);
  state_.solid_volume = compute_diagnostics(sim).solid_volume;
  state_.next_record_strain = 0.0;
  state_.last_record_time = sim.time();
  start_walls();
}

TriaxialTest::TriaxialTest(Simulation& sim, const TriaxialSpec& spec, double d50, double density,
                           const TriaxialState& state)
    : sim_(sim), spec_(spec), d50_(d50), density_(density), state_(state) {
  start_walls();
  servos_[0].restore(state.servo_x);
  servos_[1].restore(state.servo_y);
}

void TriaxialTest::start_walls() {
  if (!(spec_.confining_stress > 0.0)) throw InputError("triaxial: confining stress must be > 0 Pa");
  if (!(spec_.axial_strain_rate > 0.0)) throw InputError("triaxial: axial strain rate must be > 0 1/s");
  if (!(spec_.max_axial_strain > 0.0 && spec_.max_axial_strain < 1.0))
    throw InputError("triaxial: maximum axial strain must be in (0, 1)");
  if (!(spec_.record_strain_increment > 0.0)) throw InputError("triaxial: record strain increment must be > 0");
  if (!(spec_.b_value >= 0.0 && spec_.b_value <= 1.0)) throw InputError("triaxial: b-value must be in [0, 1]");
  if (sim_.wall_count() < 6) throw InputError("triaxial: the specimen needs the six planes of a cubical cell");
  const double s2 = spec_.intermediate_stress > 0.0 ? spec_.intermediate_stress : spec_.confining_stress;
  servos_.clear();
  servos_.emplace_back(sim_, kBox.wall[0][0], kBox.wall[0][1], spec_.confining_stress, box_face_area_rule(kBox, 0),
                       spec_.lateral_servo);
  servos_.emplace_back(sim_, kBox.wall[1][0], kBox.wall[1][1], s2, box_face_area_rule(kBox, 1), spec_.lateral_servo);
  axial_speed_ = 0.5 * spec_.axial_strain_rate * state_.initial_edge[2];
  sim_.set_wall_velocity(kBox.wall[2][0], Vec3{0, 0, axial_speed_});
  sim_.set_wall_velocity(kBox.wall[2][1], Vec3{0, 0, -axial_speed_});
}

double TriaxialTest::edge(int axis) const { return box_dimension(sim_, kBox, axis); }

double TriaxialTest::axial_strain() const {
  return (state_.initial_edge[2] - edge(2)) / state_.initial_edge[2];
}

void TriaxialTest::step() {
  if (!(spec_.intermediate_stress > 0.0) && spec_.b_value > 0.0) {
    const double s1 = box_stress(sim_, kBox, 2), s3 = servos_[0].stress(sim_);
    servos_[1].set_target_stress(std::max(spec_.confining_stress, s3 + spec_.b_value * (s1 - s3)));
  }
  for (PlanarServo& s : servos_) s.update(sim_);
  request_contact_records_near(sim_, axial_strain(), axial_speed_ * sim_.timestep() / state_.initial_edge[2],
                               std::min(state_.next_record_strain, spec_.max_axial_strain));
  sim_.step();
}

TriaxialRecord TriaxialTest::measure() const {
  TriaxialRecord r;
  r.step = static_cast<double>(sim_.step_count());
  r.time = sim_.time();
  const double* L0 = state_.initial_edge;
  const double L[3] = {edge(0), edge(1), edge(2)};
  r.eps_x = (L0[0] - L[0]) / L0[0];
  r.eps_y = (L0[1] - L[1]) / L0[1];
  r.eps_a = (L0[2] - L[2]) / L0[2];
  const double V0 = L0[0] * L0[1] * L0[2], V = L[0] * L[1] * L[2];
  r.eps_v = (V0 - V) / V0;
  r.eps_a_log = std::log(L0[2] / L[2]);
  r.eps_v_log = std::log(V0 / V);
  r.sigma_xx = box_stress(sim_, kBox, 0);
  r.sigma_yy = box_stress(sim_, kBox, 1);
  r.sigma_zz = box_stress(sim_, kBox, 2);
  r.p = (r.sigma_xx + r.sigma_yy + r.sigma_zz) / 3.0;
  r.q = r.sigma_zz - 0.5 * (r.sigma_xx + r.sigma_yy);
  r.void_ratio = void_ratio(V, state_.solid_volume);
  const double s1 = r.sigma_zz, s3 = std::min(r.sigma_xx, r.sigma_yy), s2 = std::max(r.sigma_xx, r.sigma_yy);
  r.phi_mob_deg = (s1 + s3) > 0.0 ? std::asin(std::clamp((s1 - s3) / (s1 + s3), -1.0, 1.0)) * kDegree : 0.0;
  r.b_value = s1 - s3 > 1e-9 * std::fabs(s1) ? (s2 - s3) / (s1 - s3) : 0.0;
  const Diagnostics d = compute_diagnostics(sim_);
  r.Z = d.coordination;
  r.Z_mechanical = d.mechanical_coordination;
  r.Z_walls = d.coordination_with_walls;
  r.ratio_average = d.ratio_average;
  r.kinetic_energy = d.kinetic_energy;
  const double dt = r.time - state_.last_record_time;
  const double rate = dt > 0.0 ? ((r.eps_a - state_.last_record_eps_a) - (r.eps_x - state_.last_record_eps_x)) / dt
                               : 1.5 * spec_.axial_strain_rate;
  r.inertial_number = r.p > 0.0 ? std::fabs(rate) * d50_ / std::sqrt(r.p / density_) : 0.0;
  double err = 0.0;
  for (const PlanarServo& s : servos_) err = std::max(err, std::fabs(s.stress(sim_) - s.target_stress()) / s.target_stress());
  r.lateral_stress_error = err;
  {  // the interior: sphere at the centre of the walls, 2 d50 inside the nearest one
    const double radius = 0.5 * std::min({L[0], L[1], L[2]}) - kInteriorWallClearance * d50_;
    r.void_ratio_sphere = r.p_sphere = r.q_sphere = NAN;
    if (radius > 0.0) {
      const Vec3 c{0.5 * (sim_.plane(kBox.wall[0][0]).point.x + sim_.plane(kBox.wall[0][1]).point.x),
                   0.5 * (sim_.plane(kBox.wall[1][0]).point.y + sim_.plane(kBox.wall[1][1]).point.y),
                   0.5 * (sim_.plane(kBox.wall[2][0]).point.z + sim_.plane(kBox.wall[2][1]).point.z)};
      const SphereMeasurement m = measure_sphere(grain_state(sim_), contact_list(sim_), MeasurementSphere{c, radius});
      r.void_ratio_sphere = m.porosity / (1.0 - m.porosity);
      const Tensor3& t = m.stress.contact;
      r.p_sphere = (t(0, 0) + t(1, 1) + t(2, 2)) / 3.0;
      r.q_sphere = t(2, 2) - 0.5 * (t(0, 0) + t(1, 1));
    }
  }
  r.secant_modulus = r.tangent_modulus = r.dilatancy_angle_deg = NAN;
  if (state_.has_record) {
    const double dea = r.eps_a - state_.last_record_eps_a, dev = r.eps_v - state_.last_record_eps_v;
    if (r.eps_a > 0.0) r.secant_modulus = (r.q - state_.initial_q) / r.eps_a;
    if (dea > 0.0) {
      r.tangent_modulus = (r.q - state_.last_record_q) / dea;
      r.dilatancy_angle_deg = std::asin(std::clamp(-dev / (2.0 * dea - dev), -1.0, 1.0)) * kDegree;
    }
  }
  return r;
}

TriaxialRecord TriaxialTest::record() {
  const TriaxialRecord r = measure();
  while (state_.next_record_strain <= r.eps_a) state_.next_record_strain += spec_.record_strain_increment;
  state_.last_record_eps_a = r.eps_a;
  state_.last_record_eps_x = r.eps_x;
  state_.last_record_time = r.time;
  state_.last_record_q = r.q;
  state_.last_record_eps_v = r.eps_v;
  if (!state_.has_record) state_.initial_q = r.q;
  state_.has_record = true;
  return r;
}

const TriaxialState& TriaxialTest::state() const {
  state_.servo_x = servos_[0].state();
  state_.servo_y = servos_[1].state();
  return state_;
}

TriaxialSummary summarize_triaxial(const std::vector<TriaxialRecord>& rec, double critical_from,
                                   double dilatancy_window) {
  TriaxialSummary s;
  if (rec.empty()) return s;
  const std::size_t n = rec.size();
  s.e0 = rec.front().void_ratio;
  s.final_void_ratio = rec.back().void_ratio;
  const double q0 = rec.front().q;
  std::size_t ipeak = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (rec[i].q > rec[ipeak].q) ipeak = i;
    s.phi_peak_deg = std::max(s.phi_peak_deg, rec[i].phi_mob_deg);
  }
  s.peak_q = rec[ipeak].q;
  s.peak_axial_strain = rec[ipeak].eps_a;
  // Critical state: means over the tail of the test.
  double phi_sum = 0.0;
  std::size_t tail = 0;
  for (const auto& r : rec)
    if (r.eps_a >= critical_from) phi_sum += r.phi_mob_deg, ++tail;
  s.phi_cs_deg = tail > 0 ? phi_sum / static_cast<double>(tail) : NAN;
  {
    double e = 0, p = 0, es = 0, ps = 0;
    for (const auto& r : rec)
      if (r.eps_a >= critical_from) e += r.void_ratio, p += r.p, es += r.void_ratio_sphere, ps += r.p_sphere;
    const double n_tail = static_cast<double>(tail);
    s.e_cs = tail ? e / n_tail : NAN;
    s.p_cs = tail ? p / n_tail : NAN;
    s.e_cs_sphere = tail ? es / n_tail : NAN;
    s.p_cs_sphere = tail ? ps / n_tail : NAN;
  }
  // Dilatancy: slopes of ε_v(ε_a) over a window of ±w/2 about each record.
  std::vector<double> ea(n), ev(n);
  for (std::size_t i = 0; i < n; ++i) ea[i] = rec[i].eps_a, ev[i] = rec[i].eps_v;
  double psi_max = -90.0, psi_tail = 0.0;
  std::size_t psi_tail_n = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = ea[i] - 0.5 * dilatancy_window, b = ea[i] + 0.5 * dilatancy_window;
    if (a < ea.front() || b > ea.back()) continue;
    const double dv = interpolate(ea, ev, b) - interpolate(ea, ev, a), da = b - a;
    const double psi = std::asin(std::clamp(-dv / (2.0 * da - dv), -1.0, 1.0)) * kDegree;
    psi_max = std::max(psi_max, psi);
    if (ea[i] >= critical_from) psi_tail += psi, ++psi_tail_n;
  }
  s.dilatancy_angle_deg = psi_max > -90.0 ? psi_max : NAN;
  s.critical_state_dilatancy_deg = psi_tail_n > 0 ? psi_tail / static_cast<double>(psi_tail_n) : NAN;
  // E50: secant modulus from the start to half the peak deviator.
  const double half = 0.5 * (s.peak_q - q0);
  s.e50 = NAN;
  for (std::size_t i = 1; i <= ipeak; ++i)
    if (rec[i].q - q0 >= half) {
      const double t = (half - (rec[i - 1].q - q0)) / (rec[i].q - rec[i - 1].q);
      const double e50_strain = rec[i - 1].eps_a + t * (rec[i].eps_a - rec[i - 1].eps_a) - rec.front().eps_a;
      if (e50_strain > 0.0) s.e50 = half / e50_strain;
      break;
    }
  // Initial Poisson ratio: lateral over axial strain at the first record with ε_a ≥ 0.05 % (elastic range).
  s.initial_poisson_ratio = NAN;
  for (std::size_t i = 1; i < n; ++i)
    if (rec[i].eps_a >= 5e-4) {
      s.initial_poisson_ratio = -0.5 * (rec[i].eps_x + rec[i].eps_y) / rec[i].eps_a;
      break;
    }
  s.eps_v_at_10 = interpolate(ea, ev, 0.10);
  std::size_t imax = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (ev[i] > ev[imax]) imax = i;
  s.max_contraction = ev[imax];
  s.contraction_to_dilation_strain = ea[imax];
  double i_sum = 0.0;
  for (std::size_t i = 1; i < n; ++i) {
    i_sum += rec[i].inertial_number;
    s.max_inertial_number = std::max(s.max_inertial_number, rec[i].inertial_number);
    s.max_lateral_stress_error = std::max(s.max_lateral_stress_error, rec[i].lateral_stress_error);
  }
  s.mean_inertial_number = n > 1 ? i_sum / static_cast<double>(n - 1) : 0.0;
  return s;
}

MeasuredCurve read_measured_curve(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the measured curve (expected columns eps_a q eps_v)");
  MeasuredCurve c;
  c.name = std::filesystem::path(path).stem().string();
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream s(line);
    double v[3];
    std::string extra;
    if (!(s >> v[0] >> v[1] >> v[2]) || (s >> extra))
      throw InputError(path + ":" + std::to_string(lineno) + ": expected three numbers 'eps_a q eps_v' (strains as " +
                       "fractions, q in Pa), got '" + line + "'");
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
      throw InputError(path + ":" + std::to_string(lineno) + ": non-finite value");
    if (std::fabs(v[0]) > 1.0 || std::fabs(v[2]) > 1.0)
      throw InputError(path + ":" + std::to_string(lineno) + ": strain " + std::to_string(std::max(std::fabs(v[0]), std::fabs(v[2]))) +
                       " outside [-1, 1]: give strains as fractions (0.05 for 5 %), not percent");
    if (!c.eps_a.empty() && !(v[0] > c.eps_a.back()))
      throw InputError(path + ":" + std::to_string(lineno) + ": eps_a must increase from row to row");
    c.eps_a.push_back(v[0]);
    c.q.push_back(v[1]);
    c.eps_v.push_back(v[2]);
  }
  if (c.eps_a.size() < 2) throw InputError(path + ": a measured curve needs at least two rows");
  return c;
}

MisfitScales misfit_scales(const MeasuredCurve& m) {
  double q_max = 0.0, ev_min = INFINITY, ev_max = -INFINITY;
  for (std::size_t k = 0; k < m.eps_a.size(); ++k) {
    q_max = std::max(q_max, std::fabs(m.q[k]));
    ev_min = std::min(ev_min, m.eps_v[k]);
    ev_max = std::max(ev_max, m.eps_v[k]);
  }
  return {q_max > 0.0 ? q_max : 1.0, std::max(ev_max - ev_min, 1e-3)};
}

CurveMisfit curve_misfit(const std::vector<double>& sim_eps_a, const std::vector<double>& sim_q,
                         const std::vector<double>& sim_eps_v, const MeasuredCurve& m) {
  CurveMisfit out;
  const MisfitScales scale = misfit_scales(m);
  double sq = 0.0, sv = 0.0;
  for (std::size_t k = 0; k < m.eps_a.size(); ++k) {
    const double q = interpolate(sim_eps_a, sim_q, m.eps_a[k]);
    const double ev = interpolate(sim_eps_a, sim_eps_v, m.eps_a[k]);
    if (std::isnan(q) || std::isnan(ev)) continue;
    sq += (q - m.q[k]) * (q - m.q[k]);
    sv += (ev - m.eps_v[k]) * (ev - m.eps_v[k]);
    ++out.points;
  }
  if (out.points == 0) return {NAN, NAN, 0};
  const double np = static_cast<double>(out.points);
  out.q_nrmse = std::sqrt(sq / np) / scale.q;
  out.eps_v_nrmse = std::sqrt(sv / np) / scale.eps_v;
  return out;
}

}  // namespace grainlab
