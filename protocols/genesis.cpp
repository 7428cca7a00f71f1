#include "protocols/genesis.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/analysis/measurement_sphere.hpp"
#include "runtime/analysis/snapshot.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/geometry/wall_mesh.hpp"
#include "runtime/errors.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/servo.hpp"

namespace grainlab {

namespace {

/// Stage B: frictionless relaxation with fixed walls until the overlap criterion holds.
GenesisStage relax_overlaps(Simulation& sim, const GenesisSpec& spec, const GenesisProgress& progress,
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

/// The servos of stages C and D of one vessel, made afresh for each stage.
using ServoFactory = std::function<std::vector<PlanarServo>(const Simulation&, const ServoSettings&)>;

GenesisStage servo_stage(Simulation& sim, const std::string& name, const GenesisSpec& spec, double v_max,
                         const ServoFactory& make_servos, const GenesisProgress& progress) {
  ServoSettings servo;
  servo.max_speed = v_max;
  servo.relaxation = spec.servo_relaxation;
  ServoStageCriteria criteria;
  servo.gain_boost_max = spec.servo_gain_boost_max;
  servo.boost_window = static_cast<std::uint32_t>(criteria.check_interval);  // e_f and the approach judged over one check
  std::vector<PlanarServo> servos = make_servos(sim, servo);
  criteria.stress_tolerance = spec.stress_tolerance;
  criteria.ratio_limit = spec.ratio_limit;
  criteria.max_steps = spec.max_steps_per_stage;
  const ServoStageReport r = run_servo_stage(sim, servos, criteria, [&](const ServoStageProgress& p) {
    if (progress) progress(name, p.steps, p.max_stress_error, p.ratio_average);
  });
  for (const PlanarServo& s : servos) s.stop(sim);
  return GenesisStage{name, r.last.steps, r.converged(), r.message};
}

struct GrainStats {
  double solid = 0.0, r_min = INFINITY, r_max = 0.0, r_mean = 0.0;
};

GrainStats check_spec_and_grains(const GenesisSpec& spec) {
  if (spec.diameters.empty()) throw InputError("genesis: no grains to place");
  if (!(spec.cloud_porosity > 0.0 && spec.cloud_porosity < 1.0))
    throw InputError("genesis: cloud porosity must be in (0, 1), got " + std::to_string(spec.cloud_porosity));
  GrainStats g;
  for (double d : spec.diameters) {
    const double r = 0.5 * d;
    g.solid += 4.0 / 3.0 * kPi * r * r * r;
    g.r_min = std::min(g.r_min, r);
    g.r_max = std::max(g.r_max, r);
    g.r_mean += r;
  }
  g.r_mean /= static_cast<double>(spec.diameters.size());
  return g;
}

/// Stage A's engine: the cloud with frictionless contacts and the explosion guard of §5.2.
std::unique_ptr<Simulation> make_cloud_simulation(ParticleStore store, const GenesisSpec& spec, const GrainStats& g) {
  MaterialTable frictionless;
  MaterialPair bb = spec.ball_ball;
  bb.friction = 0.0;
  bb.rolling_friction = 0.0;
  frictionless.ball_ball = {bb};
  frictionless.ball_wall = {spec.ball_wall};
  SimulationSettings settings;
  settings.auto_timestep = true;
  settings.local_damping = spec.local_damping;
  settings.skin = spec.skin_ratio * g.r_mean;
  settings.max_step_displacement = 0.1 * g.r_min;  // explosion guard while the cloud relaxes (§5.2)
  return std::make_unique<Simulation>(std::move(store), frictionless, settings);
}

/// Servo speed: the quasi-static bound of Q29 via the inertial number. A wall speed v strains the cell at
/// v/L; I = (v/L) d sqrt(ρ/p) ≤ 1e-3 gives v ≤ 1e-3 L sqrt(p/ρ)/d (d = mean diameter).
double servo_speed(const GenesisSpec& spec, const GrainStats& g, double length, double stress) {
  return quasi_static_servo_speed(spec, g.r_mean, length, stress);
}

/// Stages B, C and D on a cloud already in its vessel (shared by every vessel). `thin_walls`: the vessel has
/// mesh walls, which a ball thrown out of the relaxing cloud could cross in one step (a plane acts on its
/// whole back half-space, a facet does not): the displacement cap of stage B then stays on through stage C.
/// It never binds in a quasi-static contraction (the plate moves ≪ 0.1 R_min per step).
void run_packing_stages(GenesisResult& result, const GenesisSpec& spec, double v_max, const ServoFactory& make_servos,
                        bool thin_walls, const GenesisProgress& progress) {
  Simulation& sim = *result.simulation;
  const MaterialTable frictionless = sim.materials();
  // ---- stage B
  result.stages.push_back(relax_overlaps(sim, spec, progress, result.max_overlap_ratio));
  if (!thin_walls) sim.set_max_step_displacement(0.0);
  // ---- stage C: packing friction, contraction to the target
  if (result.stages.back().converged) {
    MaterialTable packing = frictionless;
    packing.ball_ball[0].friction = spec.packing_friction;
    packing.ball_ball[0].rolling_friction = spec.packing_rolling_friction;
    sim.set_materials(packing);
    result.stages.push_back(servo_stage(sim, "contraction", spec, v_max, make_servos, progress));
  }
  sim.set_max_step_displacement(0.0);
  // ---- stage D: the test's properties, re-equilibrated at the target
  if (result.stages.back().converged) {
    MaterialTable test = frictionless;
    test.ball_ball[0] = spec.ball_ball;
    sim.set_materials(test);
    result.stages.push_back(servo_stage(sim, "equilibration", spec, v_max, make_servos, progress));
  }
  result.ok = std::all_of(result.stages.begin(), result.stages.end(), [](const GenesisStage& s) { return s.converged; });
}

}  // namespace

ParticleStore cylinder_cloud(const std::vector<double>& diameters, double density, double radius, double height,
                             std::uint64_t seed) {
  ParticleStore store;
  for (std::size_t k = 0; k < diameters.size(); ++k) {
    const double r = 0.5 * diameters[k];
    const double rho = (radius - r) * std::sqrt(counter_uniform(seed, kPurposePosition, k, 0));
    const double theta = 2.0 * kPi * counter_uniform(seed, kPurposePosition, k, 1);
    const double z = r + (height - 2.0 * r) * counter_uniform(seed, kPurposePosition, k, 2);
    store.add({rho * std::cos(theta), rho * std::sin(theta), z}, r, density);
  }
  return store;
}

double quasi_static_servo_speed(const GenesisSpec& spec, double mean_radius, double length, double stress) {
  return spec.max_wall_speed > 0.0 ? spec.max_wall_speed
                                   : 1e-3 * length * std::sqrt(stress / spec.density) / (2.0 * mean_radius);
}

double CylinderCell::area() const {
  const double n = static_cast<double>(facets_around);
  return 0.5 * n * radius * radius * std::sin(2.0 * kPi / n);
}

double CylinderCell::height(const Simulation& sim) const {
  return dot(sim.plane(top).point - sim.plane(bottom).point, sim.plane(bottom).normal);
}

double CylinderCell::plate_stress(const Simulation& sim, std::uint32_t plane) const {
  return -dot(sim.wall_load(plane).force, sim.plane(plane).normal) / area();
}

double CylinderCell::radial_stress(const Simulation& sim) const {
  return sim.mesh_wall_load(side).radial_force / (2.0 * kPi * radius * height(sim));
}

GenesisResult build_cube_specimen(const CubeGenesisSpec& spec, const GenesisProgress& progress) {
  const GrainStats g = check_spec_and_grains(spec);
  if (!(spec.confining_stress > 0.0)) throw InputError("genesis: confining stress must be > 0 Pa");

  // ---- stage A: overlapping cloud at the chosen porosity, centres uniform in the box shrunk by R
  const double edge = std::cbrt(g.solid / (1.0 - spec.cloud_porosity));
  if (edge <= 2.0 * g.r_max) throw InputError("genesis: the largest grain does not fit the cloud box");
  ParticleStore store;
  for (std::size_t k = 0; k < spec.diameters.size(); ++k) {
    const double r = 0.5 * spec.diameters[k];
    Vec3 x;
    double* c[3] = {&x.x, &x.y, &x.z};
    for (int a = 0; a < 3; ++a) *c[a] = r + (edge - 2.0 * r) * counter_uniform(spec.seed, kPurposePosition, k, a);
    store.add(x, r, spec.density);
  }
  GenesisResult result;
  result.simulation = make_cloud_simulation(std::move(store), spec, g);
  Simulation& sim = *result.simulation;
  const Vec3 axes[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (const Vec3& a : axes) {
    sim.add_plane(Vec3{}, a);
    sim.add_plane(edge * a, -a);
  }
  const double p0 = spec.confining_stress;
  run_packing_stages(result, spec, servo_speed(spec, g, edge, p0),
                     [p0](const Simulation& s, const ServoSettings& servo) {
                       return make_box_servos(s, BoxWalls{}, {p0, p0, p0}, servo);
                     },
                     false, progress);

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
  result.solid_volume = g.solid;
  result.void_ratio = void_ratio(volume, g.solid);
  return result;
}

GenesisResult build_cylinder_specimen(const CylinderGenesisSpec& spec, const GenesisProgress& progress) {
  const GrainStats g = check_spec_and_grains(spec);
  if (!(spec.radius > 0.0)) throw InputError("genesis: cylinder radius must be > 0 m");
  if (!(spec.seating_stress > 0.0)) throw InputError("genesis: seating stress must be > 0 Pa");
  if (spec.facets_around != 0 && spec.facets_around < 16)
    throw InputError("genesis: the ring needs at least 16 facets around, got " + std::to_string(spec.facets_around));

  CylinderCell cell;
  cell.radius = spec.radius;
  cell.facets_around =
      spec.facets_around != 0
          ? spec.facets_around
          : static_cast<std::uint32_t>(std::clamp(std::ceil(kPi * spec.radius / g.r_mean), 64.0, 1024.0));
  // ---- stage A: cloud filling the ring up to the height that gives the cloud porosity; centres uniform
  // in the inscribed polygon's incircle shrunk by R (no centre behind a facet) and in z ∈ [R, H − R].
  const double apothem = spec.radius * std::cos(kPi / cell.facets_around);
  const double cloud_height = g.solid / ((1.0 - spec.cloud_porosity) * cell.area());
  if (apothem <= 2.0 * g.r_max || cloud_height <= 2.0 * g.r_max)
    throw InputError("genesis: the largest grain does not fit the ring (radius " + std::to_string(spec.radius) +
                     " m, cloud height " + std::to_string(cloud_height) + " m)");
  ParticleStore store = cylinder_cloud(spec.diameters, spec.density, apothem, cloud_height, spec.seed);
  GenesisResult result;
  result.simulation = make_cloud_simulation(std::move(store), spec, g);
  Simulation& sim = *result.simulation;
  // The ring reaches 2 R_max below the bottom plate and above the cloud; facets about square.
  const double margin = 2.0 * g.r_max, ring_height = cloud_height + 2.0 * margin;
  const double chord = 2.0 * spec.radius * std::sin(kPi / cell.facets_around);
  const auto high = static_cast<std::uint32_t>(std::max(1.0, std::ceil(ring_height / chord)));
  const TriangleMesh ring =
      make_cylinder_mesh({0.0, 0.0, -margin}, spec.radius, ring_height, GrainSide::inside, cell.facets_around, high);
  cell.side = sim.add_mesh_wall(ring.vertices, ring.triangles, Vec3{});
  cell.bottom = sim.add_plane(Vec3{}, {0.0, 0.0, 1.0});
  cell.top = sim.add_plane({0.0, 0.0, cloud_height}, {0.0, 0.0, -1.0});
  result.cylinder = cell;

  const double p0 = spec.seating_stress, area = cell.area();
  const std::uint32_t top = cell.top;
  run_packing_stages(result, spec, servo_speed(spec, g, cloud_height, p0),
                     [p0, area, top](const Simulation& s, const ServoSettings& servo) {
                       return std::vector<PlanarServo>{PlanarServo(s, top, p0, constant_area(area), servo)};
                     },
                     true, progress);

  const double h = cell.height(sim), sr = cell.radial_stress(sim);
  const double sa = 0.5 * (cell.plate_stress(sim, cell.top) + cell.plate_stress(sim, cell.bottom));
  result.edge[0] = result.edge[1] = 2.0 * spec.radius;
  result.edge[2] = h;
  result.wall_stress[0] = result.wall_stress[1] = sr;
  result.wall_stress[2] = sa;
  result.mean_stress = (2.0 * sr + sa) / 3.0;
  result.solid_volume = g.solid;
  result.void_ratio = void_ratio(area * h, g.solid);
  return result;
}

CylinderHeightSearch build_cylinder_specimen_at_height(CylinderGenesisSpec spec, double target_height,
                                                       double void_ratio_guess, double height_tolerance,
                                                       const GrainSampler& sample, const GenesisProgress& progress) {
  if (!(target_height > 0.0)) throw InputError("genesis: target height must be > 0 m");
  if (!(void_ratio_guess > 0.0)) throw InputError("genesis: void ratio guess must be > 0");
  if (!(height_tolerance > 0.0)) throw InputError("genesis: height tolerance must be > 0");
  if (!sample) throw InputError("genesis: a grain sampler is required");
  CylinderCell probe;
  probe.radius = spec.radius;
  CylinderHeightSearch out;
  double solid = 0.0;
  for (int build = 0; build < 2; ++build) {
    if (build == 0) {
      // the ring's polygon is not known before the grains are; the n-gon area differs from πR² by < 0.2 %
      solid = solid_volume_at_void_ratio(kPi * spec.radius * spec.radius * target_height, void_ratio_guess);
    } else {
      const double h = out.heights.back();
      if (!out.specimen.ok || std::fabs(h - target_height) <= height_tolerance * target_height) break;
      solid *= std::clamp(target_height / h, 1.0 / 1.3, 1.3);
    }
    spec.diameters = sample(solid);
    out.specimen = build_cylinder_specimen(spec, progress);
    out.heights.push_back(out.specimen.edge[2]);
    out.grains.push_back(spec.diameters.size());
  }
  return out;
}

InteriorVoidRatio interior_void_ratio(const GenesisResult& r) {
  InteriorVoidRatio out;
  if (!r.simulation || r.simulation->particles().size() == 0) return out;
  const GrainState grains = grain_state(*r.simulation);
  std::vector<double> d;
  Vec3 centre{0.0, 0.0, 0.0};
  for (std::size_t k = 0; k < grains.size(); ++k) d.push_back(2.0 * grains.radius[k]), centre = centre + grains.position[k];
  centre = (1.0 / static_cast<double>(grains.size())) * centre;  // a full cell's centroid lies at its centre
  const double half = 0.5 * std::min({r.edge[0], r.edge[1], r.edge[2]});
  out.radius = half - kInteriorWallClearance * sample_gradation(d).d50;
  if (!(out.radius > 0.0)) return out;  // a cell under 4 d50 across has no interior
  const SphereMeasurement m = measure_sphere(grains, contact_list(*r.simulation), MeasurementSphere{centre, out.radius});
  out.void_ratio = m.porosity / (1.0 - m.porosity);
  out.grains = m.grains;
  out.coordination = m.coordination.coordination_with_walls;
  return out;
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
    const double e = target.interior ? interior_void_ratio(r).void_ratio : r.void_ratio, miss = e - target.target;
    out.tried.emplace_back(mu, e);
    const bool good = r.ok && std::fabs(miss) <= target.tolerance;
    if (std::fabs(miss) < best_miss || good) {
      best_miss = std::fabs(miss);
      out.specimen = std::move(r);
      out.packing_friction = mu;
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
