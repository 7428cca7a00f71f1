#pragma once
/// @file simple_shear.hpp
/// @brief Stacked-ring (laminar) simple shear (docs/physics.md §6.3, §4.3, §4.4, §7; Q11–Q24, Q28): the ring cell
/// (n closed CGAL ring meshes stacked without gaps, a bottom plate and a top cap as planes), the specimen
/// preparation inside it (cloud → frictionless rearrangement → isotropic consolidation with the cap servo and
/// one common radial servo of all rings → the test's properties and the vertical stress on the cap, ring
/// radius frozen), and the shear stage (laminar ring velocities; the cap servo-held at σ_v in z, or held at its
/// consolidated height: the constant-volume test) with its records.
///
/// Geometry and signs: the cell axis is the z axis through the origin, the bottom plate is the plane z = 0
/// (normal +z), the top cap the plane z = H (normal −z). Rings are numbered from the top as in the paper:
/// ring 1 (index 0) is the top ring. Shear along +x: top cap and ring 1 at v_x = 0, ring k at (k−1)/(n−1)·V,
/// ring n and the bottom plate at V. γ = u_x(bottom)/H (H current cap–plate gap). Compression positive:
/// σ_v = −F_cap·n_cap/A, τ = σ_xz = −F_x(bottom plate)/A with A = π R² (R the frozen inner ring radius), so
/// that τ > 0 for the bottom plate moving +x (the compression-positive σ_xz of §7.3).
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kernels/contact_stiffness.hpp"
#include "protocols/record_column.hpp"
#include "runtime/analysis/measurement_sphere.hpp"
#include "runtime/analysis/snapshot.hpp"
#include "runtime/servo.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

/// The ring cell (docs/physics.md §6.3, Q20).
struct ShearCellSpec {
  double radius = 0.035;       ///< R_in of every ring = specimen radius, m
  double height = 0.0286;      ///< H of the ring stack (and initial cap height), m
  std::uint32_t rings = 10;    ///< n ≥ 2, each of height H/n
  double ring_width = 0.005;   ///< w, m (Q20)
  /// Ring 1 (top) reaches this fraction of H above the initial cap, so that a dilating specimen (the cap rises)
  /// stays inside the rings: the cap works as a piston inside ring 1, as in the laboratory cell.
  double headroom = 0.25;
  std::uint32_t facets_around = 128;  ///< facets per turn of each ring face
};

/// Wall indices of a ring cell in a Simulation.
struct ShearCell {
  std::vector<std::uint32_t> rings;  ///< mesh walls, ring 1 (top) first
  std::uint32_t bottom = 0, top = 1; ///< planes: bottom plate (normal +z), top cap (normal −z)
  double radius = 0.0;               ///< nominal R_in, m
  double stack_height = 0.0;         ///< H of the specimen part of the stack (without the headroom), m
  double ring_height = 0.0;          ///< H/n, m
  double headroom = 0.0;             ///< extra height of ring 1 above z = H, m
};

/// Add the cell: planes bottom (z = 0, +z) and top (z = H, −z) with material `cap_material`, then the rings
/// (top first) with `ring_material`; every ring fixed in z. Throws InputError for a bad spec.
ShearCell add_shear_cell(Simulation& sim, const ShearCellSpec& spec, std::uint32_t ring_material,
                         std::uint32_t cap_material);

/// Prescribe the laminar shear kinematics of docs/physics.md §6.3 step 3 at bottom speed `v` (m/s): ring k (index
/// k−1) at ((k−1)/(n−1) v, 0, 0), bottom plate at (v, 0, 0), the cap's x and y velocity 0 (its z velocity is
/// kept: the cap servo sets it).
void set_laminar_shear(Simulation& sim, const ShearCell& cell, double v);

/// Grains whose centre lies outside the cell: above ring 1, below the plate, or farther from the axis of the ring
/// at its height than the ring radius `radius` (escaped between rings or over the top). 0 in a sound test.
std::uint32_t grains_outside_cell(const Simulation& sim, const ShearCell& cell, double radius);

/// Current cap–plate gap H, m.
double shear_cell_height(const Simulation& sim, const ShearCell& cell);
/// Inner radius of the ring stack now (the common radius of the rings), m.
double shear_cell_radius(const Simulation& sim, const ShearCell& cell);

/// Specimen preparation in the ring cell. The grains are placed uniformly in the cell (stage A, at the
/// porosity their number gives), relaxed frictionless with fixed walls until max δ/min(R) ≤ the overlap
/// limit (B), consolidated isotropically to p0 by the cap servo and the common radial servo of all rings with
/// the packing friction (C), then the test's contact set is installed, the ring radius frozen and the cap
/// servo-held at σ_v (D). Stages C and D end on the stress tolerance and R_avg (run_servo_stage).
struct RingGenesisSpec {
  ShearCellSpec cell;
  std::vector<double> diameters;      ///< m
  double density = 2650.0;            ///< kg/m³
  double overlap_ratio_limit = 0.02;  ///< stage B criterion: the cloud sits in the final cell, so relax nearly fully
  double packing_friction = 0.1;      ///< μ_pack (stage C)
  double packing_rolling_friction = 0.5;  ///< μr while packing (Q8)
  double isotropic_stress = 200e3;    ///< p0 of stage C, Pa (Q10)
  double vertical_stress = 200e3;     ///< σ_v of stage D and of shearing, Pa
  MaterialPair ball_ball;             ///< the test's set
  MaterialPair ball_ring;             ///< linear, μ_w 0.1, E* 1.5 GPa (Q11)
  MaterialPair ball_cap;              ///< linear, μ 0.42, E* 1.5 GPa (Q11)
  double stress_tolerance = 0.01;
  double ratio_limit = 1e-4;          ///< R_avg at the end of C and D (Q30)
  double max_wall_speed = 0.0;        ///< servo v_max, m/s (0: I = 1e-3 bound as in genesis)
  double local_damping = 0.7;
  double skin_ratio = 0.1;            ///< skin / mean radius
  std::uint64_t seed = 1;
  std::uint64_t max_steps_per_stage = 2000000;
};

struct RingStage {
  std::string name;
  std::uint64_t steps = 0;
  bool converged = false;
  std::string message;
};

struct RingSpecimen {
  std::unique_ptr<Simulation> simulation;
  ShearCell cell;
  std::vector<RingStage> stages;
  bool ok = false;
  double void_ratio = 0.0;       ///< e_tot = (π R² H − V_s)/V_s at the end
  double height = 0.0, radius = 0.0;  ///< m
  double vertical_stress = 0.0, radial_stress = 0.0;  ///< at the end, Pa
};

using RingProgress = std::function<void(const std::string& stage, std::uint64_t steps, double stress_error,
                                        double ratio_average)>;

/// Throws InputError for no grains, grains that do not fit, or non-positive stresses.
RingSpecimen build_ring_specimen(const RingGenesisSpec& spec, const RingProgress& progress = {});

/// Number of grains-worth of solid for a ring cell at void ratio e: V_s = π R² H / (1 + e), m³.
double ring_cell_solid_volume(const ShearCellSpec& cell, double void_ratio);

// ---- shearing -------------------------------------------------------------------------------------------

/// What the cap does during shear (docs/physics.md §6.3 step 3 reads both ways: "the top wall … fixed").
enum class VerticalControl {
  stress,  ///< free in z, σ_v held by the servo (constant-load simple shear; H changes)
  height,  ///< fixed in x, y and z at the consolidated height (constant-volume simple shear, NGI-type DSS /
           ///< ASTM D6528; σ_v changes, Δu = σ_v0 − σ_v is the equivalent pore pressure of an undrained test)
};

struct SimpleShearSpec {
  VerticalControl vertical_control = VerticalControl::stress;
  double vertical_stress = 200e3;     ///< σ_v held on the cap (stress control), Pa
  double shear_velocity = 0.0;        ///< V of the bottom plate, m/s (> 0)
  double max_shear_strain = 0.40;     ///< stop at this γ
  double record_strain_increment = 0.0025;  ///< one record per this Δγ (also the displacement-fit window, Q28)
  std::vector<double> full_records = {0.0, 0.05, 0.10, 0.15, 0.20, 0.40};  ///< γ of the full records
  double sphere_radius = 0.010;       ///< measurement sphere radius, m (Q15)
  double column_radius = 0.0;         ///< tag radius of the particle columns, m (0: d50)
  ServoSettings cap_servo;            ///< α, v_max (> 0)
};

/// One record of the shear stage (SI, compression positive; angles in degrees).
struct ShearRecord {
  double step = 0, time = 0;
  double gamma = 0;             ///< u_x(bottom)/H
  double displacement = 0;      ///< u_x of the bottom plate, m
  double height = 0;            ///< H, m
  double tau = 0;               ///< −F_x(bottom)/A, Pa
  double tau_cap = 0;           ///< F_x(cap)/A, Pa
  double sigma_v = 0;           ///< cap stress, Pa
  double sigma_v_bottom = 0;    ///< bottom plate stress, Pa
  double sigma_v_change = 0;    ///< σ_v0 − σ_v (σ_v0 when shearing started): Δu of a constant-height test, Pa
  double stress_ratio = 0;      ///< τ/σ_v
  double void_ratio = 0;        ///< e_tot over π R² H
  double void_ratio_interior = 0;  ///< e of the middle zones 2–5 of 6 (without the end layers at plate and cap)
  double void_ratio_sphere = 0;    ///< e = n/(1 − n) of the measurement sphere (no wall layer at all)
  double Z = 0, Z_walls = 0, Z_mechanical = 0, contacts_per_grain = 0;  ///< §7.4 (whole specimen)
  double sphere_porosity = 0, sphere_Z = 0;  ///< measurement sphere (Z_w of the grains inside, PFC C_n)
  double sphere_sigma_xx = 0, sphere_sigma_zz = 0, sphere_sigma_xz = 0;  ///< contact form, Pa
  double theta_sigma_sphere = 0;        ///< major principal stress angle from z towards x, sphere contact form
  double theta_sigma_sphere_particle = 0;  ///< same, particle form with porosity correction
  double theta_sigma_specimen = 0;      ///< same, whole-specimen contact form
  double theta_strain_velocity = 0;     ///< strain rate by best-fit velocity gradient in the sphere
  double theta_strain_increment = 0;    ///< strain increment by displacement fit over the last window (NaN at γ=0)
  double non_coaxiality = 0;            ///< θ_σ(sphere) − θ_ε(increment) (Q28 default)
  double non_coaxiality_velocity = 0;   ///< θ_σ(sphere) − θ_ε(velocity)
  double fabric_angle = 0;              ///< major direction of the fabric tensor in x–z
  double fabric_anisotropy = 0;         ///< deviatoric invariant a
  double zone_e[6] = {0, 0, 0, 0, 0, 0};  ///< e_zone/e_tot, bottom zone first
  double ratio_average = 0;
  double kinetic_energy = 0;
  double inertial_number = 0;           ///< γ̇ d50 / sqrt(σ_v/ρ) over the last interval
  double ring_force_x = 0;              ///< Σ F_x on the rings, N
  double grains_outside = 0;            ///< grains_outside_cell (leak check)
};

/// The record columns (series.tsv and results.h5 share them).
const std::vector<RecordColumn<ShearRecord>>& shear_record_fields();

/// State of a full record (γ = 0, 5, 10, …): what the outputs draw.
struct ShearSnapshot {
  double gamma = 0, time = 0;
  GrainState grains;
  ContactList contacts;
};

/// Everything of a shear stage between two steps that changes its future or its records (a checkpoint
/// stores it): the frozen radius and the bottom plate's start, the record schedule, the displacement window's
/// start state, the state when shearing started (particle columns) and the cap servo.
struct SimpleShearState {
  double radius = 0.0;           ///< frozen inner ring radius R, m
  double x0_bottom = 0.0;        ///< bottom plate x when shearing started, m
  double next_record = 0.0;      ///< γ of the next record
  std::uint64_t next_full = 0;   ///< index into spec.full_records of the next full record
  double last_gamma = 0.0, last_time = 0.0;  ///< γ and time (s) of the last record
  bool have_previous = false;    ///< `previous` holds the last record's grains
  GrainState previous, initial;
  ServoState cap;                ///< the cap servo (stress control)
  double sigma_v0 = 0.0;         ///< cap stress when shearing started, Pa
};

class SimpleShearTest {
 public:
  /// Start shearing the consolidated specimen: freezes the ring radius, sets the laminar kinematics and the
  /// cap servo, tags the particle columns. Throws InputError for a spec out of range.
  SimpleShearTest(Simulation& sim, const ShearCell& cell, const SimpleShearSpec& spec, double d50, double density);
  /// Continue from a state taken with `state()` (the simulation, with its walls' kinematics, restored from the
  /// same checkpoint).
  SimpleShearTest(Simulation& sim, const ShearCell& cell, const SimpleShearSpec& spec, double d50, double density,
                  const SimpleShearState& state);
  const SimpleShearState& state() const;

  void step();  ///< cap servo update (stress control), then one simulation step
  double shear_strain() const;
  /// The due tests also need the last step's contact records (step() asks for them near the next γ of each
  /// kind and at the end, so a measurement is at most one step late).
  bool record_due() const { return sim_.contact_records_current() && shear_strain() >= state_.next_record; }
  bool full_record_due() const {
    return sim_.contact_records_current() && state_.next_full < spec_.full_records.size() &&
           shear_strain() >= spec_.full_records[state_.next_full];
  }
  bool finished() const { return sim_.contact_records_current() && shear_strain() >= spec_.max_shear_strain; }
  /// Measure now (schedules the next record; the displacement window starts here).
  ShearRecord record();
  /// Snapshot for a full record (schedules the next full record).
  ShearSnapshot full_record();

  const SimpleShearSpec& spec() const { return spec_; }
  const ShearCell& cell() const { return cell_; }
  double radius() const { return state_.radius; }
  double area() const;
  const GrainState& initial_state() const { return state_.initial; }
  /// Measurement sphere now: centre on the axis at mid-height, moved by the affine displacement u_x/2.
  MeasurementSphere sphere() const;

 private:
  void check_spec() const;

  Simulation& sim_;
  ShearCell cell_;
  SimpleShearSpec spec_;
  double d50_, density_;
  mutable SimpleShearState state_;
  std::vector<PlanarServo> cap_;  ///< one servo under stress control, none under height control
};

/// "stress" / "height" and back; InputError naming the allowed values for any other name.
VerticalControl vertical_control_from_name(const std::string& name, const std::string& where);
const char* vertical_control_name(VerticalControl c);

/// Bottom speed for a target inertial number: V = I sqrt(σ/ρ) H / d50 (γ̇ = V/H, docs/physics.md §6.4).
double shear_velocity_for_inertial_number(double inertial_number, double stress, double density, double d50,
                                          double height);

}  // namespace grainlab
