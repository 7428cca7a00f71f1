#include "runtime/health.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "kernels/timestep.hpp"
#include "runtime/errors.hpp"

namespace grainlab {

namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

[[noreturn]] void fault(const Simulation& sim, const std::string& context, const std::string& what) {
  throw SimulationError((context.empty() ? "" : context + ", ") + "step " + std::to_string(sim.step_count()) +
                        ": " + what);
}

std::string ball(const Simulation& sim, std::uint32_t index) {
  return "particle id " + std::to_string(sim.particles().id[index]);
}

/// First non-finite entry of the columns of one contact list, or false.
template <class Columns>
bool first_non_finite(const Columns& columns, std::size_t contacts, std::size_t& contact, std::size_t& column,
                      double& value) {
  for (std::size_t k = 0; k < columns.size(); ++k) {
    if (columns[k].size() < contacts) continue;
    for (std::size_t c = 0; c < contacts; ++c)
      if (!std::isfinite(columns[k][c])) {
        contact = c;
        column = k;
        value = columns[k][c];
        return true;
      }
  }
  return false;
}

/// First non-finite entry of a table of load records (kLoadRecord doubles each), or false.
bool first_non_finite_record(const std::vector<double>& records, std::size_t& record, std::size_t& field,
                             double& value) {
  for (std::size_t e = 0; e < records.size(); ++e)
    if (!std::isfinite(records[e])) {
      record = e / kLoadRecord;
      field = e % kLoadRecord;
      value = records[e];
      return true;
    }
  return false;
}

}  // namespace

void check_finite_state(const Simulation& sim, const std::string& context) {
  if (!std::isfinite(sim.timestep()) || !(sim.timestep() > 0.0))
    fault(sim, context, "timestep is " + num(sim.timestep()) + " s");
  const ParticleStore& p = sim.particles();
  struct Field {
    const std::vector<double>* a;
    const char* quantity;
    const char* name;
  };
  const Field fields[] = {{&p.x, "position", "x"},  {&p.y, "position", "y"},  {&p.z, "position", "z"},
                          {&p.vx, "velocity", "vx"}, {&p.vy, "velocity", "vy"}, {&p.vz, "velocity", "vz"},
                          {&p.wx, "spin", "wx"},     {&p.wy, "spin", "wy"},     {&p.wz, "spin", "wz"}};
  // By id, so the message names the lowest id at fault, whatever the index order.
  for (const Field& f : fields)
    for (std::uint32_t id = 0; id < p.size(); ++id) {
      const double v = (*f.a)[p.index_of_id[id]];
      if (!std::isfinite(v))
        fault(sim, context, std::string("non-finite ") + f.quantity + " " + f.name + " = " + num(v) + " of particle id " +
                                std::to_string(id));
    }
  std::size_t c = 0, k = 0;
  double v = 0.0;
  const BallBallContacts& bb = sim.ball_contacts();
  // Per-contact records exist only for steps that asked for them; the load sums always (a non-finite
  // contact load reaches them too).
  if (sim.contact_records_current() && first_non_finite_record(bb.partner_load, c, k, v)) {
    static const char* names[kLoadRecord] = {"force x", "force y", "force z",
                                              "moment on partner x", "moment on partner y", "moment on partner z"};
    fault(sim, context, std::string("non-finite ball-ball contact ") + names[k] + " = " + num(v) +
                            " between particle id " + std::to_string(p.id[bb.owner[c]]) + " and particle id " +
                            std::to_string(p.id[bb.partner[c]]));
  }
  if (first_non_finite_record(bb.ball_load, c, k, v)) {
    static const char* names[kLoadRecord] = {"force x", "force y", "force z", "moment x", "moment y", "moment z"};
    const std::size_t n = std::max<std::size_t>(bb.balls(), 1);
    fault(sim, context, std::string("non-finite sum of the ball-ball contact loads (") + names[k] + " = " + num(v) +
                            ") on particle id " + std::to_string(p.id[c % n]));
  }
  static const char* wall_names[11] = {"force x", "force y", "force z", "moment x", "moment y", "moment z",
                                       "contact point x", "contact point y", "contact point z", "overlap", "kn"};
  const BallWallContacts& bw = sim.wall_contacts();
  if (first_non_finite(bw.result.column, bw.size(), c, k, v))
    fault(sim, context, std::string("non-finite ball-plane contact ") + wall_names[k] + " = " + num(v) + " between " +
                            ball(sim, bw.ball[c]) + " and plane wall " + std::to_string(bw.wall[c]));
  const BallMeshContacts& bm = sim.mesh_contacts();
  if (first_non_finite(bm.result.column, bm.size(), c, k, v))
    fault(sim, context, std::string("non-finite ball-mesh contact ") + wall_names[k] + " = " + num(v) + " between " +
                            ball(sim, bm.ball[c]) + " and mesh wall " + std::to_string(bm.wall[c]));
}

void check_timestep(const Simulation& sim, double margin, const std::string& context) {
  const ParticleStore& ps = sim.particles();
  const std::uint32_t n = ps.size();
  const BallBallContacts& bb = sim.ball_contacts();
  const BallWallContacts& bw = sim.wall_contacts();
  const BallMeshContacts& bm = sim.mesh_contacts();
  // Lists not built yet (before the first step) or results not sized: nothing to estimate from.
  if (bb.row_begin.size() != n + 1u || bb.partner_row_begin.size() != n + 1u || bb.overlap.size() != bb.size() ||
      bw.row_begin.size() != n + 1u || bw.result.column[9].size() != bw.size() || bm.row_begin.size() != n + 1u ||
      bm.result.column[9].size() != bm.size())
    return;
  const ParticleView pv = ps.view();
  const MaterialTableView mat = sim.materials().view();
  std::vector<std::uint32_t> plane_material(sim.wall_count());
  for (std::uint32_t w = 0; w < sim.wall_count(); ++w) plane_material[w] = sim.plane(w).material;
  double limit = INFINITY;
  std::uint32_t worst = 0;
  BodyStiffness worst_s;
  for (std::uint32_t i = 0; i < n; ++i) {
    BodyStiffness s = gather_body_stiffness(pv, i, bb.pairs(), bb.partners(), bb.overlap.data(), mat);
    add_wall_stiffness(s, pv, i, bw.view(), bw.results().overlap, plane_material.data(), mat);
    add_wall_stiffness(s, pv, i, bm.view(), bm.results().overlap, sim.mesh_walls().wall_material.data(), mat);
    if (s.contacts == 0 || !(ps.inv_mass[i] > 0.0) || !(ps.inv_inertia[i] > 0.0)) continue;
    const double dt = body_critical_timestep(1.0 / ps.inv_mass[i], 1.0 / ps.inv_inertia[i], s);
    if (dt < limit) {
      limit = dt;
      worst = i;
      worst_s = s;
    }
  }
  if (std::isfinite(limit) && sim.timestep() > margin * limit)
    fault(sim, context, "timestep " + num(sim.timestep()) + " s exceeds the stability limit " + num(limit) +
                            " s = min(sqrt(m/k), sqrt(I/k_rot)) of " + ball(sim, worst) + " (" +
                            std::to_string(worst_s.contacts) + " contacts, k = " + num(worst_s.translational) +
                            " N/m) times the margin " + num(margin) +
                            "; lower timestep.value or use timestep.mode = \"auto\"");
}

void check_overlaps(const Simulation& sim, double max_fraction, const std::string& context) {
  const ParticleStore& p = sim.particles();
  const BallBallContacts& bb = sim.ball_contacts();
  if (bb.overlap.size() == bb.size())
    for (std::uint32_t c = 0; c < bb.size(); ++c) {
      const double d = bb.overlap[c];
      if (!(d > 0.0)) continue;
      const std::uint32_t a = bb.owner[c], b = bb.partner[c];
      const double r = std::min(p.radius[a], p.radius[b]);
      if (d > max_fraction * r)
        fault(sim, context, "ball-ball overlap " + num(d) + " m = " + num(d / r) +
                                " of the smaller radius between particle id " + std::to_string(p.id[a]) +
                                " and particle id " + std::to_string(p.id[b]) + " exceeds the limit " +
                                num(max_fraction) + " R");
    }
  auto walls = [&](const auto& list, const char* kind) {
    const std::vector<double>& overlap = list.result.column[9];
    if (overlap.size() != list.size()) return;
    for (std::uint32_t c = 0; c < list.size(); ++c) {
      const double d = overlap[c];
      if (!(d > 0.0)) continue;
      const double r = p.radius[list.ball[c]];
      if (d > max_fraction * r)
        fault(sim, context, std::string("ball-wall overlap ") + num(d) + " m = " + num(d / r) + " of the radius between " +
                                ball(sim, list.ball[c]) + " and " + kind + " wall " + std::to_string(list.wall[c]) +
                                " exceeds the limit " + num(max_fraction) + " R");
    }
  };
  walls(sim.wall_contacts(), "plane");
  walls(sim.mesh_contacts(), "mesh");
}

double kinetic_energy(const Simulation& sim) {
  const ParticleStore& p = sim.particles();
  double ke = 0.0;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    ke += 0.5 * p.mass[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]) +
          0.5 * p.moment_of_inertia(i) * (p.wx[i] * p.wx[i] + p.wy[i] * p.wy[i] + p.wz[i] * p.wz[i]);
  return ke;
}

HealthMonitor::HealthMonitor(HealthSettings settings, std::string context)
    : settings_(settings), context_(std::move(context)) {}

void HealthMonitor::check(const Simulation& sim, bool record_energy) {
  check_finite_state(sim, context_);
  check_timestep(sim, settings_.timestep_margin, context_);
  check_overlaps(sim, settings_.max_overlap_fraction, context_);

  const ParticleStore& p = sim.particles();
  const double ke = kinetic_energy(sim);
  const double f = settings_.energy_floor_fraction / sim.timestep();
  double floor = 0.0;
  for (std::uint32_t i = 0; i < p.size(); ++i) floor += 0.5 * p.mass[i] * (f * p.radius[i]) * (f * p.radius[i]);
  if (previous_ke_ >= 0.0 && ke > settings_.energy_growth_factor * std::max(previous_ke_, floor)) {
    std::uint32_t fastest = 0;
    double v2max = -1.0;
    for (std::uint32_t i = 0; i < p.size(); ++i) {
      const double v2 = p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i];
      if (v2 > v2max) { v2max = v2; fastest = i; }
    }
    fault(sim, context_, "kinetic energy blow-up: " + num(ke) + " J > " + num(settings_.energy_growth_factor) +
                             " x max(" + num(previous_ke_) + " J at the previous check, floor " + num(floor) +
                             " J); fastest " + ball(sim, fastest) + " at " + num(std::sqrt(v2max)) + " m/s");
  }
  if (record_energy) previous_ke_ = ke;
}

}  // namespace grainlab
