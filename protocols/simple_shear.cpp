#include "protocols/simple_shear.hpp"
#include "protocols/genesis.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "runtime/analysis/fabric.hpp"
#include "runtime/analysis/principal.hpp"
#include "runtime/analysis/zones.hpp"
#include "runtime/diagnostics.hpp"
#include "runtime/errors.hpp"
#include "runtime/geometry/wall_mesh.hpp"
#include "runtime/grain_size.hpp"

namespace grainlab {

namespace {

constexpr double kDeg = 180.0 / kPi;

void check_cell(const ShearCellSpec& c) {
  if (!(c.radius > 0.0)) throw InputError("simple shear: cell radius must be > 0 m, got " + std::to_string(c.radius));
  if (!(c.height > 0.0)) throw InputError("simple shear: cell height must be > 0 m, got " + std::to_string(c.height));
  if (c.rings < 2) throw InputError("simple shear: at least 2 rings are needed, got " + std::to_string(c.rings));
  if (!(c.ring_width > 0.0)) throw InputError("simple shear: ring width must be > 0 m");
  if (c.facets_around < 8) throw InputError("simple shear: ring facets around must be ≥ 8");
  if (!(c.headroom >= 0.0)) throw InputError("simple shear: ring headroom must be ≥ 0");
}

double plate_gap(const Simulation& sim, const ShearCell& cell) {
  return sim.plane(cell.top).point.z - sim.plane(cell.bottom).point.z;
}

/// Stage B (minimal local equivalent of the cube genesis' rearrangement): frictionless, fixed walls, until
/// max δ/min(R1, R2) ≤ limit.
RingStage relax_overlaps(Simulation& sim, const RingGenesisSpec& spec, const RingProgress& progress) {
  RingStage stage{"rearrangement", 0, false, ""};
  double ratio = 0.0;
  while (stage.steps < spec.max_steps_per_stage) {
    sim.run(100);
    stage.steps += 100;
    const Diagnostics d = compute_diagnostics(sim);
    ratio = d.max_overlap_ratio;
    if (progress) progress(stage.name, stage.steps, ratio, d.ratio_average);
    if (ratio <= spec.overlap_ratio_limit) {
      stage.converged = true;
      stage.message = "max overlap ratio " + std::to_string(ratio) + " <= " + std::to_string(spec.overlap_ratio_limit);
      return stage;
    }
  }
  stage.message = "overlap ratio still " + std::to_string(ratio) + " after " + std::to_string(stage.steps) + " steps";
  return stage;
}

RingStage servo_stage(Simulation& sim, const std::string& name, std::vector<PlanarServo>& planar,
                      std::vector<RadialServo>& radial, const RingGenesisSpec& spec, const RingProgress& progress) {
  ServoStageCriteria criteria;
  criteria.stress_tolerance = spec.stress_tolerance;
  criteria.ratio_limit = spec.ratio_limit;
  criteria.max_steps = spec.max_steps_per_stage;
  const ServoStageReport r = run_servo_stage(sim, planar, radial, criteria, [&](const ServoStageProgress& p) {
    if (progress) progress(name, p.steps, p.max_stress_error, p.ratio_average);
  });
  for (const PlanarServo& s : planar) s.stop(sim);
  for (const RadialServo& s : radial) s.stop(sim);
  return RingStage{name, r.last.steps, r.converged(), r.message};
}

double cell_area(const Simulation& sim, const ShearCell& cell) {
  const double r = shear_cell_radius(sim, cell);
  return kPi * r * r;
}

}  // namespace

ShearCell add_shear_cell(Simulation& sim, const ShearCellSpec& spec, std::uint32_t ring_material,
                         std::uint32_t cap_material) {
  check_cell(spec);
  ShearCell cell;
  cell.radius = spec.radius;
  cell.stack_height = spec.height;
  cell.ring_height = spec.height / spec.rings;
  cell.headroom = spec.headroom * spec.height;
  cell.bottom = sim.add_plane({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, {}, cap_material);
  cell.top = sim.add_plane({0.0, 0.0, spec.height}, {0.0, 0.0, -1.0}, {}, cap_material);
  const double h = spec.height / spec.rings;
  for (std::uint32_t k = 0; k < spec.rings; ++k) {
    ShearRingSpec ring;
    ring.base = {0.0, 0.0, spec.height - (k + 1) * h};
    ring.inner_radius = spec.radius;
    ring.width = spec.ring_width;
    ring.height = k == 0 ? h + cell.headroom : h;
    ring.facets_around = spec.facets_around;
    const TriangleMesh mesh = make_shear_ring_mesh(ring);
    const std::uint32_t w = sim.add_mesh_wall(mesh.vertices, mesh.triangles, ring.base, {}, ring_material);
    sim.set_mesh_wall_fixed_axes(w, false, false, true);
    cell.rings.push_back(w);
  }
  return cell;
}

void set_laminar_shear(Simulation& sim, const ShearCell& cell, double v) {
  const std::size_t n = cell.rings.size();
  for (std::size_t k = 0; k < n; ++k)
    sim.set_mesh_wall_velocity(cell.rings[k], {v * static_cast<double>(k) / static_cast<double>(n - 1), 0.0, 0.0});
  sim.set_wall_velocity(cell.bottom, {v, 0.0, 0.0});
  sim.set_wall_velocity(cell.top, {0.0, 0.0, sim.plane(cell.top).velocity.z});
}

std::uint32_t grains_outside_cell(const Simulation& sim, const ShearCell& cell, double radius) {
  const ParticleStore& p = sim.particles();
  const double z0 = sim.plane(cell.bottom).point.z, top = cell.stack_height + cell.headroom;
  std::uint32_t out = 0;
  for (std::uint32_t i = 0; i < p.size(); ++i) {
    const double z = p.z[i];
    if (z < z0 || z > top) {
      ++out;
      continue;
    }
    const auto k = static_cast<std::size_t>(
        std::clamp((cell.stack_height - z) / cell.ring_height, 0.0, static_cast<double>(cell.rings.size() - 1)));
    const Vec3& axis = sim.mesh_wall(cell.rings[k]).reference_point;
    if (std::hypot(p.x[i] - axis.x, p.y[i] - axis.y) > radius) ++out;
  }
  return out;
}

double shear_cell_height(const Simulation& sim, const ShearCell& cell) { return plate_gap(sim, cell); }

double shear_cell_radius(const Simulation& sim, const ShearCell& cell) {
  double r = 0.0;
  for (std::uint32_t w : cell.rings) r += mesh_wall_inner_radius(sim, w);
  return r / static_cast<double>(cell.rings.size());
}

double ring_cell_solid_volume(const ShearCellSpec& cell, double void_ratio) {
  return solid_volume_at_void_ratio(kPi * cell.radius * cell.radius * cell.height, void_ratio);
}

RingSpecimen build_ring_specimen(const RingGenesisSpec& spec, const RingProgress& progress) {
  check_cell(spec.cell);
  if (spec.diameters.empty()) throw InputError("simple shear genesis: no grains to place");
  if (!(spec.isotropic_stress > 0.0) || !(spec.vertical_stress > 0.0))
    throw InputError("simple shear genesis: isotropic and vertical stresses must be > 0 Pa");
  const double R = spec.cell.radius, H = spec.cell.height;
  double solid = 0.0, r_min = INFINITY, r_max = 0.0, r_mean = 0.0;
  for (double d : spec.diameters) {
    const double r = 0.5 * d;
    solid += sphere_volume(r);
    r_min = std::min(r_min, r);
    r_max = std::max(r_max, r);
    r_mean += r;
  }
  r_mean /= static_cast<double>(spec.diameters.size());
  if (2.0 * r_max >= std::min(R, H))
    throw InputError("simple shear genesis: the largest grain (d = " + std::to_string(2.0 * r_max) +
                     " m) does not fit the cell");
  if (!(solid < 0.7 * kPi * R * R * H))
    throw InputError("simple shear genesis: the grains fill more than 70 % of the cell; lower the grain count");

  // ---- stage A: centres uniform in the cylinder shrunk by each grain's radius
  ParticleStore store = cylinder_cloud(spec.diameters, spec.density, R, H, spec.seed);
  MaterialTable mat;
  mat.wall_materials = 2;  // 0: rings, 1: caps
  MaterialPair bb = spec.ball_ball;
  bb.friction = 0.0;
  bb.rolling_friction = 0.0;
  MaterialPair ring0 = spec.ball_ring, cap0 = spec.ball_cap;
  ring0.friction = 0.0;
  cap0.friction = 0.0;
  mat.ball_ball = {bb};
  mat.ball_wall = {ring0, cap0};
  SimulationSettings settings;
  settings.auto_timestep = true;
  settings.local_damping = spec.local_damping;
  settings.skin = spec.skin_ratio * r_mean;
  settings.max_step_displacement = 0.1 * r_min;
  RingSpecimen out;
  out.simulation = std::make_unique<Simulation>(std::move(store), mat, settings);
  Simulation& sim = *out.simulation;
  out.cell = add_shear_cell(sim, spec.cell, 0, 1);
  const ShearCell cell = out.cell;

  // ---- stage B
  out.stages.push_back(relax_overlaps(sim, spec, progress));
  sim.set_max_step_displacement(0.0);

  const double v_max = spec.max_wall_speed > 0.0
                           ? spec.max_wall_speed
                           : 1e-3 * H * std::sqrt(spec.isotropic_stress / spec.density) / (2.0 * r_mean);
  ServoSettings servo;
  servo.max_speed = v_max;
  auto area = [cell](const Simulation& s) { return cell_area(s, cell); };
  auto height = [cell](const Simulation& s) { return plate_gap(s, cell); };

  // ---- stage C: packing friction, cap servo + common radial servo of all rings to p0
  if (out.stages.back().converged) {
    MaterialTable packing = mat;
    packing.ball_ball[0].friction = spec.packing_friction;
    packing.ball_ball[0].rolling_friction = spec.packing_rolling_friction;
    packing.ball_wall = {spec.ball_ring, spec.ball_cap};
    sim.set_materials(packing);
    std::vector<PlanarServo> planar;
    planar.emplace_back(sim, cell.top, spec.isotropic_stress, area, servo);
    std::vector<RadialServo> radial;
    radial.emplace_back(sim, cell.rings, spec.isotropic_stress, height, servo);
    out.stages.push_back(servo_stage(sim, "isotropic consolidation", planar, radial, spec, progress));
  }
  // ---- stage D: the test's set, rings frozen, σ_v on the cap
  if (out.stages.back().converged) {
    MaterialTable test = mat;
    test.ball_ball = {spec.ball_ball};
    test.ball_wall = {spec.ball_ring, spec.ball_cap};
    sim.set_materials(test);
    std::vector<PlanarServo> planar;
    planar.emplace_back(sim, cell.top, spec.vertical_stress, area, servo);
    std::vector<RadialServo> none;
    out.stages.push_back(servo_stage(sim, "vertical stress", planar, none, spec, progress));
  }
  out.ok = std::all_of(out.stages.begin(), out.stages.end(), [](const RingStage& s) { return s.converged; });
  out.height = plate_gap(sim, cell);
  out.radius = shear_cell_radius(sim, cell);
  out.void_ratio = void_ratio(kPi * out.radius * out.radius * out.height, solid);
  out.vertical_stress = -dot(sim.wall_load(cell.top).force, sim.plane(cell.top).normal) / cell_area(sim, cell);
  RadialServo probe(sim, cell.rings, spec.vertical_stress, height, servo);
  out.radial_stress = probe.stress(sim);
  return out;
}

// ---- shearing --------------------------------------------------------------------------------------------

double shear_velocity_for_inertial_number(double inertial_number, double stress, double density, double d50,
                                          double height) {
  if (!(inertial_number > 0.0) || !(stress > 0.0) || !(density > 0.0) || !(d50 > 0.0) || !(height > 0.0))
    throw InputError("simple shear: inertial number, stress, density, d50 and height must be > 0");
  return inertial_number * std::sqrt(stress / density) * height / d50;
}

SimpleShearTest::SimpleShearTest(Simulation& sim, const ShearCell& cell, const SimpleShearSpec& spec, double d50,
                                 double density)
    : sim_(sim), cell_(cell), spec_(spec), d50_(d50), density_(density) {
  check_spec();
  const double H = plate_gap(sim, cell);
  state_.radius = shear_cell_radius(sim, cell);
  if (!(spec.sphere_radius > 0.0 && spec.sphere_radius <= 0.5 * std::min(H, 2.0 * state_.radius)))
    throw InputError("simple shear: measurement sphere radius " + std::to_string(spec.sphere_radius) +
                     " m must be in (0, H/2 = " + std::to_string(0.5 * H) + " m]");
  for (std::uint32_t w : cell.rings) {  // freeze the ring radius (Q24)
    const MeshWall& m = sim.mesh_wall(w);
    sim.set_mesh_wall_radial_rate(w, 0.0, m.axis_point, m.axis);
    sim.set_mesh_wall_fixed_axes(w, false, false, true);
  }
  set_laminar_shear(sim, cell, spec.shear_velocity);
  if (spec.vertical_control == VerticalControl::stress)
    cap_.emplace_back(sim, cell.top, spec.vertical_stress, constant_area(area()), spec.cap_servo);
  else
    sim.set_wall_velocity(cell.top, {0.0, 0.0, 0.0});  // held where the consolidation left it
  state_.sigma_v0 = -dot(sim.wall_load(cell.top).force, sim.plane(cell.top).normal) / area();
  state_.x0_bottom = sim.plane(cell.bottom).point.x;
  state_.initial = grain_state(sim);
  state_.last_time = sim.time();
}

SimpleShearTest::SimpleShearTest(Simulation& sim, const ShearCell& cell, const SimpleShearSpec& spec, double d50,
                                 double density, const SimpleShearState& state)
    : sim_(sim), cell_(cell), spec_(spec), d50_(d50), density_(density), state_(state) {
  check_spec();  // the walls' kinematics come with the simulation; only the cap servo is rebuilt
  if (spec.vertical_control == VerticalControl::stress) {
    cap_.emplace_back(sim, cell.top, spec.vertical_stress, constant_area(area()), spec.cap_servo);
    cap_[0].restore(state.cap);
  }
}

VerticalControl vertical_control_from_name(const std::string& name, const std::string& where) {
  if (name == "stress") return VerticalControl::stress;
  if (name == "height") return VerticalControl::height;
  throw InputError(where + ": value \"" + name + "\" is not allowed: allowed \"stress\" (σ_v held by the cap servo) "
                   "or \"height\" (cap fixed at the consolidated height: constant-volume simple shear)");
}

const char* vertical_control_name(VerticalControl c) { return c == VerticalControl::stress ? "stress" : "height"; }

void SimpleShearTest::check_spec() const {
  const SimpleShearSpec& spec = spec_;
  if (!(spec.vertical_stress > 0.0)) throw InputError("simple shear: vertical stress must be > 0 Pa");
  if (!(spec.shear_velocity > 0.0)) throw InputError("simple shear: shear velocity must be > 0 m/s");
  if (!(spec.max_shear_strain > 0.0)) throw InputError("simple shear: maximum shear strain must be > 0");
  if (!(spec.record_strain_increment > 0.0 && spec.record_strain_increment < spec.max_shear_strain))
    throw InputError("simple shear: record strain increment must be in (0, max shear strain)");
  if (!std::is_sorted(spec.full_records.begin(), spec.full_records.end()))
    throw InputError("simple shear: full record strains must be ascending");
}

const SimpleShearState& SimpleShearTest::state() const {
  if (!cap_.empty()) state_.cap = cap_[0].state();
  return state_;
}

double SimpleShearTest::area() const { return kPi * state_.radius * state_.radius; }

void SimpleShearTest::step() {
  for (PlanarServo& s : cap_) s.update(sim_);
  double next = std::min(state_.next_record, spec_.max_shear_strain);
  if (state_.next_full < spec_.full_records.size()) next = std::min(next, spec_.full_records[state_.next_full]);
  request_contact_records_near(sim_, shear_strain(),
                               sim_.plane(cell_.bottom).velocity.x * sim_.timestep() / plate_gap(sim_, cell_), next);
  sim_.step();
}

double SimpleShearTest::shear_strain() const {
  return (sim_.plane(cell_.bottom).point.x - state_.x0_bottom) / plate_gap(sim_, cell_);
}

MeasurementSphere SimpleShearTest::sphere() const {
  const double H = plate_gap(sim_, cell_);
  const double u = sim_.plane(cell_.bottom).point.x - state_.x0_bottom;
  return MeasurementSphere{{0.5 * u, 0.0, sim_.plane(cell_.bottom).point.z + 0.5 * H}, spec_.sphere_radius};
}

ShearRecord SimpleShearTest::record() {
  ShearRecord r;
  const double H = plate_gap(sim_, cell_), A = area();
  r.step = static_cast<double>(sim_.step_count());
  r.time = sim_.time();
  r.height = H;
  r.displacement = sim_.plane(cell_.bottom).point.x - state_.x0_bottom;
  r.gamma = r.displacement / H;
  r.tau = -sim_.wall_load(cell_.bottom).force.x / A;
  r.tau_cap = sim_.wall_load(cell_.top).force.x / A;
  r.sigma_v = -dot(sim_.wall_load(cell_.top).force, sim_.plane(cell_.top).normal) / A;
  r.sigma_v_bottom = -dot(sim_.wall_load(cell_.bottom).force, sim_.plane(cell_.bottom).normal) / A;
  r.sigma_v_change = state_.sigma_v0 - r.sigma_v;
  r.stress_ratio = r.sigma_v > 0.0 ? r.tau / r.sigma_v : NAN;
  for (std::uint32_t w : cell_.rings) r.ring_force_x += sim_.mesh_wall_load(w).force.x;
  r.grains_outside = grains_outside_cell(sim_, cell_, state_.radius);

  const Diagnostics d = compute_diagnostics(sim_);
  r.Z = d.coordination;
  r.Z_walls = d.coordination_with_walls;
  r.Z_mechanical = d.mechanical_coordination;
  r.contacts_per_grain = d.contacts_per_particle;
  r.ratio_average = d.ratio_average;
  r.kinetic_energy = d.kinetic_energy;
  r.void_ratio = void_ratio(A * H, d.solid_volume);

  const GrainState grains = grain_state(sim_);
  const ContactList contacts = contact_list(sim_);
  const MeasurementSphere s = sphere();
  const SphereMeasurement m = measure_sphere(grains, contacts, s);
  r.sphere_porosity = m.porosity;
  r.void_ratio_sphere = m.porosity < 1.0 ? m.porosity / (1.0 - m.porosity) : NAN;
  r.sphere_Z = m.coordination.coordination_with_walls;
  r.sphere_sigma_xx = m.stress.contact(0, 0);
  r.sphere_sigma_zz = m.stress.contact(2, 2);
  r.sphere_sigma_xz = m.stress.contact(0, 2);
  r.theta_sigma_sphere = kDeg * major_principal_angle_xz(m.stress.contact);
  r.theta_sigma_sphere_particle = kDeg * major_principal_angle_xz(m.stress.particle);
  r.theta_sigma_specimen = kDeg * major_principal_angle_xz(specimen_stress(grains, contacts, A * H).contact);
  const GradientFit vel = velocity_gradient(grains, s);
  r.theta_strain_velocity = vel.valid ? kDeg * major_principal_angle_xz(vel.strain_compression()) : NAN;
  r.non_coaxiality_velocity =
      vel.valid ? kDeg * non_coaxiality_xz(m.stress.contact, vel.strain_compression()) : NAN;
  r.theta_strain_increment = NAN;
  r.non_coaxiality = NAN;
  if (state_.have_previous) {
    const GradientFit inc = displacement_gradient(state_.previous, grains, s);
    if (inc.valid) {
      r.theta_strain_increment = kDeg * major_principal_angle_xz(inc.strain_compression());
      r.non_coaxiality = kDeg * non_coaxiality_xz(m.stress.contact, inc.strain_compression());
    }
  }
  const Fabric f = fabric_tensor(contacts);
  r.fabric_angle = kDeg * major_principal_angle_xz(f.tensor);
  r.fabric_anisotropy = f.deviatoric_invariant;
  const double z0 = sim_.plane(cell_.bottom).point.z;
  const ZoneProfile zones = zone_void_ratios(grains, z0, z0 + H, 6, state_.radius);
  double interior_volume = 0.0, interior_solid = 0.0;
  for (int k = 0; k < 6; ++k) {
    r.zone_e[k] = zones.zones[k].normalised_void_ratio;
    if (k > 0 && k < 5) interior_volume += zones.zones[k].zone_volume, interior_solid += zones.zones[k].solid_volume;
  }
  r.void_ratio_interior = interior_solid > 0.0 ? void_ratio(interior_volume, interior_solid) : NAN;
  const double dt = r.time - state_.last_time;
  r.inertial_number =
      dt > 0.0 ? (r.gamma - state_.last_gamma) / dt * d50_ / std::sqrt(std::max(r.sigma_v, 1.0) / density_) : 0.0;

  state_.last_gamma = r.gamma;
  state_.last_time = r.time;
  state_.previous = grains;
  state_.have_previous = true;
  while (state_.next_record <= r.gamma) state_.next_record += spec_.record_strain_increment;
  return r;
}

ShearSnapshot SimpleShearTest::full_record() {
  ShearSnapshot s;
  s.gamma = shear_strain();
  s.time = sim_.time();
  s.grains = grain_state(sim_);
  s.contacts = contact_list(sim_);
  while (state_.next_full < spec_.full_records.size() && spec_.full_records[state_.next_full] <= s.gamma)
    ++state_.next_full;
  return s;
}

const std::vector<RecordColumn<ShearRecord>>& shear_record_fields() {
  static const std::vector<RecordColumn<ShearRecord>> fields = [] {
    std::vector<RecordColumn<ShearRecord>> f = {
        {"step", "-", [](const ShearRecord& r) { return r.step; }},
        {"time", "s", [](const ShearRecord& r) { return r.time; }},
        {"gamma", "-", [](const ShearRecord& r) { return r.gamma; }},
        {"displacement", "m", [](const ShearRecord& r) { return r.displacement; }},
        {"height", "m", [](const ShearRecord& r) { return r.height; }},
        {"tau", "Pa", [](const ShearRecord& r) { return r.tau; }},
        {"tau_cap", "Pa", [](const ShearRecord& r) { return r.tau_cap; }},
        {"sigma_v", "Pa", [](const ShearRecord& r) { return r.sigma_v; }},
        {"sigma_v_bottom", "Pa", [](const ShearRecord& r) { return r.sigma_v_bottom; }},
        {"sigma_v_change", "Pa", [](const ShearRecord& r) { return r.sigma_v_change; }},
        {"stress_ratio", "-", [](const ShearRecord& r) { return r.stress_ratio; }},
        {"void_ratio", "-", [](const ShearRecord& r) { return r.void_ratio; }},
        {"void_ratio_interior", "-", [](const ShearRecord& r) { return r.void_ratio_interior; }},
        {"void_ratio_sphere", "-", [](const ShearRecord& r) { return r.void_ratio_sphere; }},
        {"Z", "-", [](const ShearRecord& r) { return r.Z; }},
        {"Z_walls", "-", [](const ShearRecord& r) { return r.Z_walls; }},
        {"Z_mechanical", "-", [](const ShearRecord& r) { return r.Z_mechanical; }},
        {"contacts_per_grain", "-", [](const ShearRecord& r) { return r.contacts_per_grain; }},
        {"sphere_porosity", "-", [](const ShearRecord& r) { return r.sphere_porosity; }},
        {"sphere_Z", "-", [](const ShearRecord& r) { return r.sphere_Z; }},
        {"sphere_sigma_xx", "Pa", [](const ShearRecord& r) { return r.sphere_sigma_xx; }},
        {"sphere_sigma_zz", "Pa", [](const ShearRecord& r) { return r.sphere_sigma_zz; }},
        {"sphere_sigma_xz", "Pa", [](const ShearRecord& r) { return r.sphere_sigma_xz; }},
        {"theta_sigma", "deg", [](const ShearRecord& r) { return r.theta_sigma_sphere; }},
        {"theta_sigma_particle", "deg", [](const ShearRecord& r) { return r.theta_sigma_sphere_particle; }},
        {"theta_sigma_specimen", "deg", [](const ShearRecord& r) { return r.theta_sigma_specimen; }},
        {"theta_strain_velocity", "deg", [](const ShearRecord& r) { return r.theta_strain_velocity; }},
        {"theta_strain_increment", "deg", [](const ShearRecord& r) { return r.theta_strain_increment; }},
        {"non_coaxiality", "deg", [](const ShearRecord& r) { return r.non_coaxiality; }},
        {"non_coaxiality_velocity", "deg", [](const ShearRecord& r) { return r.non_coaxiality_velocity; }},
        {"fabric_angle", "deg", [](const ShearRecord& r) { return r.fabric_angle; }},
        {"fabric_anisotropy", "-", [](const ShearRecord& r) { return r.fabric_anisotropy; }},
    };
    for (int k = 0; k < 6; ++k)
      f.push_back({k == 0 ? "zone1_e_norm" : k == 1 ? "zone2_e_norm" : k == 2 ? "zone3_e_norm"
                   : k == 3 ? "zone4_e_norm" : k == 4 ? "zone5_e_norm" : "zone6_e_norm",
                   "-", [k](const ShearRecord& r) { return r.zone_e[k]; }});
    f.push_back({"ratio_average", "-", [](const ShearRecord& r) { return r.ratio_average; }});
    f.push_back({"kinetic_energy", "J", [](const ShearRecord& r) { return r.kinetic_energy; }});
    f.push_back({"inertial_number", "-", [](const ShearRecord& r) { return r.inertial_number; }});
    f.push_back({"ring_force_x", "N", [](const ShearRecord& r) { return r.ring_force_x; }});
    f.push_back({"grains_outside", "-", [](const ShearRecord& r) { return r.grains_outside; }});
    return f;
  }();
  return fields;
}

}  // namespace grainlab
