#include "runtime/servo.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "runtime/diagnostics.hpp"

namespace grainlab {

namespace {

void check_settings(double target_stress, double relaxation, double max_speed, std::uint32_t gain_interval) {
  if (!(target_stress > 0.0) || !std::isfinite(target_stress))
    throw std::invalid_argument("PlanarServo: target stress must be > 0 Pa (compression positive)");
  if (!(relaxation > 0.0 && relaxation <= 1.0))
    throw std::invalid_argument("PlanarServo: relaxation factor alpha must be in (0, 1]");
  if (!(max_speed > 0.0) || !std::isfinite(max_speed))
    throw std::invalid_argument("PlanarServo: maximum wall speed must be > 0 m/s");
  if (gain_interval == 0) throw std::invalid_argument("PlanarServo: gain interval must be >= 1 cycle");
}

/// Compressive stress on plane w for a wall area A: −(F · n)/A.
double plane_stress(const Simulation& sim, std::uint32_t w, double area) {
  return -dot(sim.wall_load(w).force, sim.plane(w).normal) / area;
}

}  // namespace

PlanarServo::PlanarServo(const Simulation& sim, std::uint32_t wall, double target_stress, AreaFunction area,
                         const ServoSettings& settings)
    : PlanarServo(sim, wall, wall, false, target_stress, std::move(area), settings) {}

PlanarServo::PlanarServo(const Simulation& sim, std::uint32_t wall_a, std::uint32_t wall_b, double target_stress,
                         AreaFunction area, const ServoSettings& settings)
    : PlanarServo(sim, wall_a, wall_b, true, target_stress, std::move(area), settings) {}

PlanarServo::PlanarServo(const Simulation& sim, std::uint32_t wall_a, std::uint32_t wall_b, bool pair,
                         double target_stress, AreaFunction area, const ServoSettings& settings)
    : walls_{wall_a, wall_b}, pair_(pair), area_(std::move(area)) {
  state_.target_stress = target_stress;
  state_.relaxation = settings.relaxation;
  state_.max_speed = settings.max_speed;
  state_.gain_interval = settings.gain_interval;
  check_settings(target_stress, settings.relaxation, settings.max_speed, settings.gain_interval);
  if (!(settings.gain_boost_max >= 1.0) || !std::isfinite(settings.gain_boost_max))
    throw std::invalid_argument("PlanarServo: gain boost limit must be >= 1 (1: fixed gain)");
  if (settings.boost_window == 0) throw std::invalid_argument("PlanarServo: boost window must be >= 1 cycle");
  boost_.max = settings.gain_boost_max;
  boost_.window = settings.boost_window;
  check_walls(sim);
}

void PlanarServo::restore(const ServoState& state) {
  ServoBase::restore(state);
  reset_boost();
}

void PlanarServo::reset_boost() {
  boost_.factor = 1.0;
  boost_.started = false;
}

double PlanarServo::boosted_speed(double error) {
  Boost& b = boost_;
  if (!b.started) {  // first cycle with contacts: the filter starts at the error
    b.started = true;
    b.filtered = b.window_error = error;
    b.cycles = 0;
  } else {
    const double before = b.filtered;
    b.filtered += (error - b.filtered) / static_cast<double>(b.window);  // low pass over about one window
    if (b.filtered * before <= 0.0) {  // the (filtered) stress crossed its target: back to the fixed gain
      b.factor = 1.0;
      b.window_error = b.filtered;
      b.cycles = 0;
    } else if (++b.cycles >= b.window) {  // a whole window on one side: double B if the approach is slow
      if (std::abs(b.filtered) > 0.5 * std::abs(b.window_error)) b.factor = std::min(2.0 * b.factor, b.max);
      b.window_error = b.filtered;
      b.cycles = 0;
    }
  }
  // The raw error keeps the fixed gain (the elastic response); only its low-passed part is boosted.
  return state_.gain * error + (b.factor - 1.0) * state_.gain * b.filtered;
}

void PlanarServo::check_walls(const Simulation& sim) const {
  if (!area_) throw std::invalid_argument("PlanarServo: an area rule is required");
  for (std::uint32_t k = 0; k < wall_count(); ++k)
    if (walls_[k] >= sim.wall_count())
      throw std::invalid_argument("PlanarServo: wall " + std::to_string(walls_[k]) + " does not exist");
  if (pair_) {
    if (walls_[0] == walls_[1]) throw std::invalid_argument("PlanarServo: a wall pair needs two different walls");
    if (!(dot(sim.plane(walls_[0]).normal, sim.plane(walls_[1]).normal) < -1.0 + 1e-6))
      throw std::invalid_argument("PlanarServo: the walls of a pair must be opposite (antiparallel normals)");
  }
}

double PlanarServo::wall_stress(const Simulation& sim, std::uint32_t k) const {
  return plane_stress(sim, walls_[k], area_(sim));
}

double PlanarServo::stress(const Simulation& sim) const {
  const double a = area_(sim);
  if (!pair_) return plane_stress(sim, walls_[0], a);
  return 0.5 * (plane_stress(sim, walls_[0], a) + plane_stress(sim, walls_[1], a));
}

double PlanarServo::relative_error(const Simulation& sim) const {
  const double a = area_(sim);
  double e = 0.0;
  for (std::uint32_t k = 0; k < wall_count(); ++k)
    e = std::max(e, std::abs(plane_stress(sim, walls_[k], a) - state_.target_stress) / state_.target_stress);
  return e;
}

bool PlanarServo::converged(double tolerance) const {
  if (!state_.measured) return false;
  for (std::uint32_t k = 0; k < wall_count(); ++k)
    if (!(std::abs(state_.wall_stress[k] - state_.target_stress) <= tolerance * state_.target_stress)) return false;
  return true;
}

double PlanarServo::gain_now(const Simulation& sim) const {
  double kn = 0.0;
  for (std::uint32_t k = 0; k < wall_count(); ++k) kn += sim.wall_load(walls_[k]).normal_stiffness;
  if (!(kn > 0.0)) return 0.0;
  return state_.relaxation * static_cast<double>(wall_count()) * area_(sim) / (kn * sim.timestep());
}

void PlanarServo::update(Simulation& sim) {
  const double a = area_(sim);
  if (!(a > 0.0) || !std::isfinite(a)) throw std::domain_error("PlanarServo: wall area must be > 0 m^2");
  ServoState& s = state_;
  double force_sum = 0.0, kn = 0.0;
  std::uint32_t contacts = 0;
  for (std::uint32_t k = 0; k < wall_count(); ++k) {
    const std::uint32_t w = walls_[k];
    const WallLoad& load = sim.wall_load(w);
    const double f = -dot(load.force, sim.plane(w).normal);  // compressive normal force, N
    s.wall_stress[k] = f / a;
    force_sum += f;
    kn += load.normal_stiffness;
    contacts += load.contacts;
  }
  if (!pair_) s.wall_stress[1] = 0.0;
  const double servo_area = static_cast<double>(wall_count()) * a;  // the pair acts as one wall of area 2A
  s.stress = force_sum / servo_area;
  s.area = a;
  s.normal_stiffness = kn;
  s.contacts = contacts;
  s.measured = true;
  ++s.updates;

  double v_out;
  if (contacts == 0 || !(kn > 0.0)) {
    v_out = -s.max_speed;  // nothing to push against: close in at full speed
    s.gain = 0.0;          // the next contact forces a fresh gain
    s.cycles_since_gain = 0;
    reset_boost();
  } else {
    if (s.gain <= 0.0 || s.cycles_since_gain + 1 >= s.gain_interval) {
      s.gain = s.relaxation * servo_area / (kn * sim.timestep());  // G = α A/(Σkn Δt), §4.1
      s.cycles_since_gain = 0;
    } else {
      ++s.cycles_since_gain;
    }
    const double error = s.stress - s.target_stress;  // > 0: over-stressed, move out
    v_out = std::clamp(boost_.max > 1.0 ? boosted_speed(error) : s.gain * error, -s.max_speed, s.max_speed);
  }
  s.outward_speed = v_out;
  for (std::uint32_t k = 0; k < wall_count(); ++k) {
    const std::uint32_t w = walls_[k];
    sim.set_wall_velocity(w, -v_out * sim.plane(w).normal);  // the normal points inward
  }
}


void PlanarServo::stop(Simulation& sim) const {
  for (std::uint32_t k = 0; k < wall_count(); ++k) sim.set_wall_velocity(walls_[k], Vec3{});
}


void ServoBase::set_target_stress(double target_stress) {
  check_settings(target_stress, state_.relaxation, state_.max_speed, state_.gain_interval);
  state_.target_stress = target_stress;
}

void ServoBase::set_max_speed(double max_speed) {
  check_settings(state_.target_stress, state_.relaxation, max_speed, state_.gain_interval);
  state_.max_speed = max_speed;
}

void ServoBase::restore(const ServoState& state) {
  check_settings(state.target_stress, state.relaxation, state.max_speed, state.gain_interval);
  state_ = state;
}

double mesh_wall_inner_radius(const Simulation& sim, std::uint32_t mesh_wall) {
  const MeshWall& m = sim.mesh_wall(mesh_wall);
  const std::vector<Vec3>& v = sim.mesh_walls().vertices;
  double r2 = INFINITY;
  for (std::uint32_t k = m.first_vertex; k < m.first_vertex + m.vertex_count; ++k) {
    const Vec3 rel = v[k] - m.axis_point;
    r2 = std::min(r2, norm2(rel - dot(rel, m.axis) * m.axis));
  }
  return std::sqrt(r2);
}

RadialServo::RadialServo(const Simulation& sim, std::vector<std::uint32_t> mesh_walls, double target_stress,
                         LengthFunction height, const ServoSettings& settings)
    : walls_(std::move(mesh_walls)), height_(std::move(height)) {
  state_.target_stress = target_stress;
  state_.relaxation = settings.relaxation;
  state_.max_speed = settings.max_speed;
  state_.gain_interval = settings.gain_interval;
  check_settings(target_stress, settings.relaxation, settings.max_speed, settings.gain_interval);
  if (walls_.empty()) throw std::invalid_argument("RadialServo: needs at least one mesh wall");
  if (!height_) throw std::invalid_argument("RadialServo: a height rule is required");
  for (std::size_t k = 0; k < walls_.size(); ++k) {
    if (walls_[k] >= sim.mesh_wall_count())
      throw std::invalid_argument("RadialServo: mesh wall " + std::to_string(walls_[k]) + " does not exist");
    if (std::find(walls_.begin(), walls_.begin() + static_cast<std::ptrdiff_t>(k), walls_[k]) !=
        walls_.begin() + static_cast<std::ptrdiff_t>(k))
      throw std::invalid_argument("RadialServo: mesh wall " + std::to_string(walls_[k]) + " given twice");
  }
}

double RadialServo::radius(const Simulation& sim) const {
  double r = 0.0;
  for (std::uint32_t w : walls_) r += mesh_wall_inner_radius(sim, w);
  return r / static_cast<double>(walls_.size());
}

RadialServo::Sums RadialServo::sum_contacts(const Simulation& sim) const {
  // Serial, in list order (fixed): the contact list of a cylinder or a ring stack is a few thousand entries.
  Sums s;
  const BallMeshContacts& mc = sim.mesh_contacts();
  const WallResultView r = mc.results();
  for (std::uint32_t c = 0; c < mc.size(); ++c) {
    if (r.overlap[c] < 0.0) continue;
    const std::uint32_t w = mc.wall[c];
    if (std::find(walls_.begin(), walls_.end(), w) == walls_.end()) continue;
    const MeshWall& m = sim.mesh_wall(w);
    const Vec3 rel = column3(r.contact_point, c) - m.axis_point;
    const Vec3 radial = rel - dot(rel, m.axis) * m.axis;
    const double rho = norm(radial);
    if (rho > 0.0) s.radial_force += dot(column3(r.force_on_wall, c), radial) / rho;
    s.normal_stiffness += r.kn[c];
    ++s.contacts;
  }
  return s;
}

double RadialServo::stress(const Simulation& sim) const {
  return sum_contacts(sim).radial_force / (2.0 * kPi * radius(sim) * height_(sim));
}

double RadialServo::relative_error(const Simulation& sim) const {
  return std::abs(stress(sim) - state_.target_stress) / state_.target_stress;
}

bool RadialServo::converged(double tolerance) const {
  return state_.measured && std::abs(state_.stress - state_.target_stress) <= tolerance * state_.target_stress;
}

double RadialServo::gain_now(const Simulation& sim) const {
  const Sums s = sum_contacts(sim);
  if (s.contacts == 0 || !(s.normal_stiffness > 0.0)) return 0.0;
  return state_.relaxation * 2.0 * kPi * radius(sim) * height_(sim) / (s.normal_stiffness * sim.timestep());
}

void RadialServo::update(Simulation& sim) {
  const double rc = radius(sim), h = height_(sim);
  if (!(rc > 0.0) || !std::isfinite(rc)) throw std::domain_error("RadialServo: radius must be > 0 m");
  if (!(h > 0.0) || !std::isfinite(h)) throw std::domain_error("RadialServo: height must be > 0 m");
  const double area = 2.0 * kPi * rc * h;
  const Sums sums = sum_contacts(sim);
  ServoState& s = state_;
  s.stress = sums.radial_force / area;
  s.wall_stress[0] = s.stress;
  s.wall_stress[1] = 0.0;
  s.area = area;
  s.normal_stiffness = sums.normal_stiffness;
  s.contacts = sums.contacts;
  s.measured = true;
  ++s.updates;
  double rate;
  if (sums.contacts == 0 || !(sums.normal_stiffness > 0.0)) {
    rate = -s.max_speed;
    s.gain = 0.0;
    s.cycles_since_gain = 0;
  } else {
    if (s.gain <= 0.0 || s.cycles_since_gain + 1 >= s.gain_interval) {
      s.gain = s.relaxation * area / (sums.normal_stiffness * sim.timestep());  // G_r = α 2π Rc H/(Σkn Δt)
      s.cycles_since_gain = 0;
    } else {
      ++s.cycles_since_gain;
    }
    rate = std::clamp(s.gain * (s.stress - s.target_stress), -s.max_speed, s.max_speed);
  }
  s.outward_speed = rate;
  for (std::uint32_t w : walls_) {
    const MeshWall& m = sim.mesh_wall(w);
    sim.set_mesh_wall_radial_rate(w, rate, m.axis_point, m.axis);
  }
}


void RadialServo::stop(Simulation& sim) const {
  for (std::uint32_t w : walls_) {
    const MeshWall& m = sim.mesh_wall(w);
    sim.set_mesh_wall_radial_rate(w, 0.0, m.axis_point, m.axis);
  }
}


PlanarServo::AreaFunction constant_area(double area) {
  if (!(area > 0.0) || !std::isfinite(area)) throw std::invalid_argument("constant_area: area must be > 0 m^2");
  return [area](const Simulation&) { return area; };
}

double box_dimension(const Simulation& sim, const BoxWalls& box, int axis) {
  if (axis < 0 || axis > 2) throw std::invalid_argument("box_dimension: axis must be 0, 1 or 2");
  const PlaneWall& lower = sim.plane(box.wall[axis][0]);
  const PlaneWall& upper = sim.plane(box.wall[axis][1]);
  return dot(upper.point - lower.point, lower.normal);
}

double box_face_area(const Simulation& sim, const BoxWalls& box, int axis) {
  if (axis < 0 || axis > 2) throw std::invalid_argument("box_face_area: axis must be 0, 1 or 2");
  return box_dimension(sim, box, (axis + 1) % 3) * box_dimension(sim, box, (axis + 2) % 3);
}

double box_stress(const Simulation& sim, const BoxWalls& box, int axis) {
  double force = 0.0;
  for (int k = 0; k < 2; ++k) {
    const std::uint32_t w = box.wall[axis][k];
    force += -dot(sim.wall_load(w).force, sim.plane(w).normal);
  }
  return 0.5 * force / box_face_area(sim, box, axis);
}

PlanarServo::AreaFunction box_face_area_rule(const BoxWalls& box, int axis) {
  if (axis < 0 || axis > 2) throw std::invalid_argument("box_face_area_rule: axis must be 0, 1 or 2");
  return [box, axis](const Simulation& sim) { return box_face_area(sim, box, axis); };
}

std::vector<PlanarServo> make_box_servos(const Simulation& sim, const BoxWalls& box, const double (&targets)[3],
                                         const ServoSettings& settings) {
  std::vector<PlanarServo> servos;
  servos.reserve(3);
  for (int a = 0; a < 3; ++a)
    servos.emplace_back(sim, box.wall[a][0], box.wall[a][1], targets[a], box_face_area_rule(box, a), settings);
  return servos;
}

const char* to_string(ServoStageStatus status) {
  switch (status) {
    case ServoStageStatus::converged: return "converged";
    case ServoStageStatus::step_limit: return "step_limit";
  }
  return "unknown";
}

ServoStageReport run_servo_stage(Simulation& sim, std::vector<PlanarServo>& servos, const ServoStageCriteria& criteria,
                                 const ServoProgressFunction& progress) {
  std::vector<RadialServo> none;
  return run_servo_stage(sim, servos, none, criteria, progress);
}

ServoStageRun::ServoStageRun(const ServoStageCriteria& criteria, std::uint64_t steps, const ServoStageProgress& last)
    : criteria_(criteria), steps_(steps), last_(last) {
  if (!(criteria.stress_tolerance > 0.0)) throw std::invalid_argument("run_servo_stage: stress tolerance must be > 0");
  if (!(criteria.ratio_limit > 0.0)) throw std::invalid_argument("run_servo_stage: ratio limit must be > 0");
  if (criteria.check_interval == 0) throw std::invalid_argument("run_servo_stage: check interval must be >= 1 step");
  if (criteria.max_steps == 0) throw std::invalid_argument("run_servo_stage: max steps must be >= 1");
  // A stage continued from its state has ended if its last check (taken at this step) held, or at the limit.
  done_ = steps_ >= criteria_.max_steps ||
          (steps_ > 0 && last_.steps == steps_ && last_.stresses_converged && last_.ratio_converged);
}

bool ServoStageRun::step(Simulation& sim, std::vector<PlanarServo>& servos, std::vector<RadialServo>& radial,
                         const ServoProgressFunction& progress) {
  if (done_) throw std::logic_error("ServoStageRun::step: the stage has ended");
  const std::uint64_t s = ++steps_;
  for (PlanarServo& servo : servos) servo.update(sim);
  for (RadialServo& servo : radial) servo.update(sim);
  const bool check = s % criteria_.check_interval == 0 || s == criteria_.max_steps;
  if (check) sim.request_contact_records();  // the check reads R_avg
  sim.step();
  if (!check) return false;
  ServoStageProgress p;
  p.steps = s;
  for (const PlanarServo& servo : servos) p.max_stress_error = std::max(p.max_stress_error, servo.relative_error(sim));
  for (const RadialServo& servo : radial) p.max_stress_error = std::max(p.max_stress_error, servo.relative_error(sim));
  p.stresses_converged = p.max_stress_error <= criteria_.stress_tolerance;
  p.ratio_average = compute_diagnostics(sim).ratio_average;
  p.ratio_converged = p.ratio_average <= criteria_.ratio_limit;
  last_ = p;
  if (progress) progress(p);
  done_ = (p.stresses_converged && p.ratio_converged) || s == criteria_.max_steps;
  return done_;
}

ServoStageReport ServoStageRun::report() const {
  ServoStageReport report;
  report.last = last_;
  report.status = last_.steps == steps_ && steps_ > 0 && last_.stresses_converged && last_.ratio_converged
                      ? ServoStageStatus::converged
                      : ServoStageStatus::step_limit;
  char line[320];
  const ServoStageProgress& p = report.last;
  if (report.converged()) {
    std::snprintf(line, sizeof line,
                  "servo stage converged after %llu steps: max stress error %.3g %% (tolerance %.3g %%), "
                  "ratio_average %.3g (limit %.3g)",
                  static_cast<unsigned long long>(p.steps), 100.0 * p.max_stress_error,
                  100.0 * criteria_.stress_tolerance, p.ratio_average, criteria_.ratio_limit);
  } else {
    std::snprintf(line, sizeof line,
                  "servo stage failed: not converged within the step limit of %llu steps: max stress error "
                  "%.3g %% (tolerance %.3g %%)%s, ratio_average %.3g (limit %.3g)%s",
                  static_cast<unsigned long long>(criteria_.max_steps), 100.0 * p.max_stress_error,
                  100.0 * criteria_.stress_tolerance, p.stresses_converged ? "" : " not met", p.ratio_average,
                  criteria_.ratio_limit, p.ratio_converged ? "" : " not met");
  }
  report.message = line;
  return report;
}

ServoStageReport run_servo_stage(Simulation& sim, std::vector<PlanarServo>& servos, std::vector<RadialServo>& radial,
                                 const ServoStageCriteria& criteria, const ServoProgressFunction& progress) {
  ServoStageRun stage(criteria);
  while (!stage.step(sim, servos, radial, progress)) {
  }
  return stage.report();
}

}  // namespace grainlab
