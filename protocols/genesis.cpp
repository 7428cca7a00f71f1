#include "protocols/genesis.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/servo.hpp"

namespace grainlab {

namespace {

/// Stage B: frictionless relaxation with fixed walls until the overlap criterion holds.
GenesisStage relax_overlaps(Simulation& sim, const CubeGenesisSpec& spec, const GenesisProgress& progress,
                            double& max_ratio) {
  GenesisStage stage{"rearrangement", 0, false, ""};
  const std::uint64_t check = 100;
  while (stage.steps < spec.max_steps_per_stage) {
    sim.run(check);
    stage.steps += check;
    const Diagnostics d = compute_diagnostics(sim);
    max_ratio = d.max_overlap_ratio;
    if (progress) progress(stage.name, stage.steps, d.max_overlap_ratio, d.ratio_average);
    if (d.max_overlap_ratio <= spec.overlap_ratio_limit) {
      stage.converged = true;
      stage.message = "max overlap ratio " + std::to_string(d.max_overlap_ratio) + " <= " +
                      std::to_string(spec.overlap_ratio_limit);
      return stage;
    }
  }
  stage.message = "overlap ratio still " + std::to_string(max_ratio) + " after " + std::to_string(stage.steps) +
                  " steps (limit " + std::to_string(spec.overlap_ratio_limit) + ")";
  return stage;
}

GenesisStage servo_stage(Simulation& sim, const std::string& name, const CubeGenesisSpec& spec, double v_max,
                         const GenesisProgress& progress) {
  ServoSettings servo;
  servo.max_speed = v_max;
  const double p0 = spec.confining_stress;
  std::vector<PlanarServo> servos = make_box_servos(sim, BoxWalls{}, {p0, p0, p0}, servo);
  ServoStageCriteria criteria;
  criteria.stress_tolerance = spec.stress_tolerance;
  criteria.ratio_limit = spec.ratio_limit;
  criteria.max_steps = spec.max_steps_per_stage;
  const ServoStageReport r = run_servo_stage(sim, servos, criteria, [&](const ServoStageProgress& p) {
    if (progress) progress(name, p.steps, p.max_stress_error, p.ratio_average);
  });
  for (const PlanarServo& s : servos) s.stop(sim);
  return GenesisStage{name, r.last.steps, r.converged(), r.message};
}

}  // namespace

GenesisResult build_cube_specimen(const CubeGenesisSpec& spec, const GenesisProgress& progress) {
  if (spec.diameters.empty()) throw InputError("genesis: no grains to place");
  if (!(spec.cloud_porosity > 0.0 && spec.cloud_porosity < 1.0))
    throw InputError("genesis: cloud porosity must be in (0, 1), got " + std::to_string(spec.cloud_porosity));
  if (!(spec.confining_stress > 0.0)) throw InputError("genesis: confining stress must be > 0 Pa");

  // ---- stage A: overlapping cloud at the chosen porosity, centres uniform in the box shrunk by R
  double solid = 0.0, r_min = INFINITY, r_max = 0.0, r_mean = 0.0;
  for (double d : spec.diameters) {
    const double r = 0.5 * d;
    solid += 4.0 / 3.0 * kPi * r * r * r;
    r_min = std::min(r_min, r);
    r_max = std::max(r_max, r);
    r_mean += r;
  }
  r_mean /= static_cast<double>(spec.diameters.size());
  const double edge = std::cbrt(solid / (1.0 - spec.cloud_porosity));
  if (edge <= 2.0 * r_max) throw InputError("genesis: the largest grain does not fit the cloud box");
  ParticleStore store;
  for (std::size_t k = 0; k < spec.diameters.size(); ++k) {
    const double r = 0.5 * spec.diameters[k];
    Vec3 x;
    double* c[3] = {&x.x, &x.y, &x.z};
    for (int a = 0; a < 3; ++a) *c[a] = r + (edge - 2.0 * r) * counter_uniform(spec.seed, kPurposePosition, k, a);
    store.add(x, r, spec.density);
  }
  MaterialTable frictionless;
  MaterialPair bb = spec.ball_ball;
  bb.friction = 0.0;
  bb.rolling_friction = 0.0;
  frictionless.ball_ball = {bb};
  frictionless.ball_wall = {spec.ball_wall};
  SimulationSettings settings;
  settings.auto_timestep = true;
  settings.local_damping = spec.local_damping;
  settings.skin = spec.skin_ratio * r_mean;
  settings.max_step_displacement = 0.1 * r_min;  // explosion guard while the cloud relaxes (§5.2)
  GenesisResult result;
  result.simulation = std::make_unique<Simulation>(std::move(store), frictionless, settings);
  Simulation& sim = *result.simulation;
  const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const Vec3& a : axes) {
    sim.add_plane(Vec3{}, a);
    sim.add_plane(edge * a, -a);
  }

  // ---- stage B
  result.stages.push_back(relax_overlaps(sim, spec, progress, result.max_overlap_ratio));
  sim.set_max_step_displacement(0.0);

  // Servo speed: the quasi-static bound of Q29 via the inertial number. A wall speed v strains the cell at
  // v/L; I = (v/L) d sqrt(ρ/p) ≤ 1e-3 gives v ≤ 1e-3 L sqrt(p/ρ)/d (d = mean diameter).
  const double v_max = spec.max_wall_speed > 0.0
                           ? spec.max_wall_speed
                           : 1e-3 * edge * std::sqrt(spec.confining_stress / spec.density) / (2.0 * r_mean);

  // ---- stage C: packing friction, contraction to p0
  if (result.stages.back().converged) {
    MaterialTable packing = frictionless;
    packing.ball_ball[0].friction = spec.packing_friction;
    packing.ball_ball[0].rolling_friction = spec.packing_rolling_friction;
    sim.set_materials(packing);
    result.stages.push_back(servo_stage(sim, "contraction", spec, v_max, progress));
  }
  // ---- stage D: the test's properties, re-equilibrated at p0
  if (result.stages.back().converged) {
    MaterialTable test = frictionless;
    test.ball_ball[0] = spec.ball_ball;
    sim.set_materials(test);
    result.stages.push_back(servo_stage(sim, "equilibration", spec, v_max, progress));
  }

  result.ok = std::all_of(result.stages.begin(), result.stages.end(), [](const GenesisStage& s) { return s.converged; });
  const BoxWalls box;
  double volume = 1.0;
  for (int a = 0; a < 3; ++a) {
    result.edge[a] = box_dimension(sim, box, a);
    volume *= result.edge[a];
  }
  double mean = 0.0;
  for (int a = 0; a < 3; ++a) {
    const double area = box_face_area(sim, box, a);
    double s = 0.0;
    for (int k = 0; k < 2; ++k) {
      const std::uint32_t w = box.wall[a][k];
      s += -dot(sim.wall_load(w).force, sim.plane(w).normal);
    }
    result.wall_stress[a] = 0.5 * s / area;
    mean += result.wall_stress[a] / 3.0;
  }
  result.mean_stress = mean;
  result.void_ratio = void_ratio(volume, solid);
  return result;
}

VoidRatioSearch build_cube_specimen_at_void_ratio(CubeGenesisSpec spec, const VoidRatioTarget& target,
                                                  const GenesisProgress& progress) {
  if (!(target.tolerance > 0.0) || !(target.friction_low < target.friction_high) || target.max_builds < 1)
    throw InputError("genesis: target void ratio search needs tolerance > 0, friction_low < friction_high and ≥ 1 build");
  VoidRatioSearch out;
  double best_miss = INFINITY;
  // bracket: lo has e < target, hi has e > target (once found)
  bool have_lo = false, have_hi = false;
  double mu_lo = target.friction_low, e_lo = 0.0, mu_hi = target.friction_high, e_hi = 0.0;
  int stuck_side = 0;  // Illinois: halve the weight of an end that stays twice in a row
  double mu = std::clamp(spec.packing_friction, target.friction_low, target.friction_high);
  for (int b = 0; b < target.max_builds; ++b) {
    spec.packing_friction = mu;
    GenesisResult r = build_cube_specimen(spec, progress);
    const double e = r.void_ratio, miss = e - target.target;
    out.tried.emplace_back(mu, e);
    const bool good = r.ok && std::fabs(miss) <= target.tolerance;
    if (std::fabs(miss) < best_miss || good) {
      best_miss = std::fabs(miss);
      out.specimen = std::move(r);
    }
    if (good) {
      out.hit = true;
      break;
    }
    if (miss < 0.0) {
      stuck_side = have_lo ? -1 : 0;
      have_lo = true, mu_lo = mu, e_lo = e;
    } else {
      stuck_side = have_hi ? 1 : 0;
      have_hi = true, mu_hi = mu, e_hi = e;
    }
    if (have_lo && have_hi) {  // false position inside the bracket, Illinois-weighted
      double fl = e_lo - target.target, fh = e_hi - target.target;
      if (stuck_side < 0) fh *= 0.5;
      if (stuck_side > 0) fl *= 0.5;
      mu = mu_lo - fl * (mu_hi - mu_lo) / (fh - fl);
    } else {  // one side only: secant step with the Table 2 slope, kept inside the interval
      mu = std::clamp(mu - miss / target.initial_slope, target.friction_low, target.friction_high);
      if (mu == spec.packing_friction) break;  // the interval end cannot reach the target
    }
  }
  return out;
}

}  // namespace grainlab
