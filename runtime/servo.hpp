#pragma once
/// @file servo.hpp
/// @brief Servo control of planar walls to a target normal stress (docs/physics.md §4.1–4.2, §10 Q29), of the
/// radius of mesh walls to a target radial stress (§4.3), and a runner for servo stages with the stop criteria of §4.1/§5.3/§5.5 (stress tolerance on every servo wall
/// and the equilibrium ratio R_avg).
///
/// Use, once per cycle: `for (auto& s : servos) s.update(sim); sim.step();` — the wall velocities of a
/// cycle come from the wall loads of the previous cycle (docs/physics.md §2.1, step 1). `run_servo_stage` does
/// exactly this until the stop criterion holds or a step limit is reached.
///
/// Sign conventions: stresses are compressive positive; a plane's normal points into the sample, so the
/// compressive stress on wall w is σ_w = −(F_w · n_w)/A with F_w = `Simulation::wall_load(w).force`; the
/// servo's outward speed v_out > 0 moves the wall away from the sample, i.e. its velocity is −v_out n_w.
///
/// Radial servo (§4.3): `RadialServo` changes the radius of triangle-mesh walls (a cylinder, or all rings of
/// a stacked-ring cell with one common rate) through `Simulation::set_mesh_wall_radial_rate`; stress and
/// stiffness come from the per-contact results of `Simulation::mesh_contacts()` (the vector sum in
/// `mesh_wall_load` cancels around a cylinder).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "runtime/simulation.hpp"

namespace grainlab {

/// Fixed settings of a servo (they are also copied into its `ServoState`, since a protocol may change
/// them between stages).
struct ServoSettings {
  double relaxation = 0.5;          ///< α of the gain G = α A/(Σkn Δt), 0 < α ≤ 1 (Itasca default 0.5)
  double max_speed = 0.0;           ///< v_max, m/s (> 0; Q29 suggests 0.1 × sample size per second)
  std::uint32_t gain_interval = 1;  ///< cycles between gain updates (1 = every cycle, §4.1 allows ≤ 10)
  /// Adaptive gain of a planar servo (physics-choices.md "Adaptive servo gain"): B_max ≥ 1, the most the gain on
  /// the low-passed error may grow above G while the stress approaches its target slowly from one side;
  /// 1 = the fixed gain G (default).
  /// Not in Fields<ServoSettings> (fingerprints): only genesis sets it, and its spec is fingerprinted instead.
  double gain_boost_max = 1.0;
  std::uint32_t boost_window = 100;  ///< cycles over which the approach is judged (≥ 1)
};

/// Everything of a servo that changes its future behaviour, as a plain struct: a checkpoint stores it and
/// `PlanarServo::restore` puts it back (the walls it acts on and its area rule are structure, fixed at
/// construction). Stresses Pa, speeds m/s, gain m/(s·Pa).
struct ServoState {
  double target_stress = 0.0;        ///< σ_target, Pa (> 0, compression positive)
  double relaxation = 0.5;           ///< α
  double max_speed = 0.0;            ///< v_max, m/s
  std::uint32_t gain_interval = 1;   ///< cycles between gain updates
  double gain = 0.0;                 ///< G of the last gain update (0: none yet, or no contacts then)
  std::uint32_t cycles_since_gain = 0;  ///< updates since the gain was last computed
  std::uint64_t updates = 0;         ///< update() calls so far
  bool measured = false;             ///< the fields below hold a measurement (false before the first update)
  double stress = 0.0;               ///< last σ_meas: mean over the servo's walls, Pa
  double wall_stress[2] = {0.0, 0.0};  ///< last σ of each wall (second unused for a single wall), Pa
  double area = 0.0;                 ///< last area A of one wall, m²
  double normal_stiffness = 0.0;     ///< last Σ kn over all walls of the servo, N/m
  std::uint32_t contacts = 0;        ///< last number of active contacts over all walls of the servo
  double outward_speed = 0.0;        ///< last commanded v_out, m/s (> 0 outward)
};

/// What every servo shares: its state (target, gain, last measurement) and the setters that keep it valid.
class ServoBase {
 public:
  void set_target_stress(double target_stress);
  void set_max_speed(double max_speed);
  double target_stress() const { return state_.target_stress; }
  const ServoState& state() const { return state_; }
  /// Put back a state read from `state()` (e.g. from a checkpoint); validated like the constructor.
  void restore(const ServoState& state);

 protected:
  ServoState state_;
};

/// Servo of one plane wall, or of a symmetric pair of opposite planes that move with the same speed
/// (recommended for the cubical cell, §4.2: keeps the sample centred). For a pair, the two walls act as one
/// servo wall of area 2A: σ_meas is the mean of the two wall stresses, Σkn the sum over both walls'
/// contacts, and G = α (2A)/(Σkn Δt) (= α A/(Σkn Δt) of a single wall when both walls carry the same Σkn).
/// Each update: error = σ_meas − σ_target, v_out = clip(G · error, ±v_max); with no active contact on any
/// of its walls the servo moves inward at v_max. With `gain_boost_max` > 1 (adaptive gain):
/// v_out = clip(G · error + (B − 1) · G · e_f, ±v_max), e_f the error low-passed over about `boost_window`
/// cycles (e_f += (error − e_f)/window). B starts at 1, doubles (up to B_max) after every window in which e_f
/// kept its sign and lost less than half of its size (a slow approach), and drops back to 1 when e_f changes
/// sign or the walls lose every contact. The boost is not part of `ServoState` (no checkpoint holds a
/// boosted servo: only genesis boosts); `restore` resets it.
class PlanarServo : public ServoBase {
 public:
  /// Area of one servo wall (m²) from the current simulation, evaluated at every update.
  using AreaFunction = std::function<double(const Simulation&)>;

  /// Servo of plane `wall`. Throws std::invalid_argument for an unknown wall, a non-positive target,
  /// v_max ≤ 0, α outside (0, 1], gain_interval 0 or an empty area function.
  PlanarServo(const Simulation& sim, std::uint32_t wall, double target_stress, AreaFunction area,
              const ServoSettings& settings);
  /// Symmetric servo of two opposite planes (normals antiparallel within 1e-6); same checks as above.
  PlanarServo(const Simulation& sim, std::uint32_t wall_a, std::uint32_t wall_b, double target_stress,
              AreaFunction area, const ServoSettings& settings);

  /// Measure σ from the wall loads of the last step, update the gain, set the wall velocity(ies).
  /// Call once per cycle, before `sim.step()`. Throws std::domain_error if the area is not > 0.
  void update(Simulation& sim);

  /// Mean compressive stress on the servo's walls from the current wall loads, Pa (no state change).
  double stress(const Simulation& sim) const;
  /// Compressive stress on wall k (0, or 1 for a pair) from the current wall loads, Pa.
  double wall_stress(const Simulation& sim, std::uint32_t k) const;
  /// Largest |σ_w − σ_target|/σ_target over the servo's walls, from the current wall loads.
  double relative_error(const Simulation& sim) const;
  /// Every wall of the servo within tolerance at the last update: |σ_w − σ_t|/σ_t ≤ tolerance.
  bool converged(double tolerance = 0.01) const;
  /// Same, from the current wall loads (what `run_servo_stage` checks after a step).
  bool converged(const Simulation& sim, double tolerance = 0.01) const { return relative_error(sim) <= tolerance; }

  /// Gain G = α A_servo/(Σkn Δt) for the current wall loads and timestep, m/(s·Pa); 0 with no contacts.
  double gain_now(const Simulation& sim) const;
  /// Area of one of its walls now, m².
  double area(const Simulation& sim) const { return area_(sim); }
  /// The gain factor B of the last update (1 with the fixed gain).
  double boost() const { return boost_.factor; }
  /// The low-passed stress error σ_f − σ_target of the last update, Pa (0 with the fixed gain).
  double filtered_error() const { return boost_.filtered; }
  /// As ServoBase::restore; also resets B to 1.
  void restore(const ServoState& state);

  /// Set the velocity of its walls to zero (the servo's last velocity stays in force otherwise).
  void stop(Simulation& sim) const;

  std::uint32_t wall_count() const { return pair_ ? 2u : 1u; }
  std::uint32_t wall(std::uint32_t k) const { return walls_[k]; }

 private:
  /// The one initialisation behind both public constructors.
  PlanarServo(const Simulation& sim, std::uint32_t wall_a, std::uint32_t wall_b, bool pair, double target_stress,
              AreaFunction area, const ServoSettings& settings);
  void check_walls(const Simulation& sim) const;
  /// v_out before clipping with the adaptive gain (B_max > 1 only); advances the filter and the window.
  double boosted_speed(double error);
  /// Back to the fixed gain, the filter restarting at the next update with contacts.
  void reset_boost();

  std::uint32_t walls_[2] = {0, 0};
  bool pair_ = false;
  AreaFunction area_;
  /// Adaptive gain (B_max > 1 only): factor B, low-passed error, its value at the start of the window, cycles
  /// into the window; `started` is false until the first update with contacts (and after losing them).
  struct Boost {
    double max = 1.0;
    std::uint32_t window = 100;
    double factor = 1.0;
    double filtered = 0.0;
    double window_error = 0.0;
    std::uint32_t cycles = 0;
    bool started = false;
  } boost_;
};

/// Servo of the radius of one or more mesh walls (docs/physics.md §4.3) with the grains on the axis side (inner
/// face of an oedometer cylinder or of the shear rings): all walls expand or contract at one common rate Ṙc.
///   σ_r = Σ_c F_c · e_r(x_c) / (2π Rc H)      over the active contacts of all its walls (F_c on the wall)
///   Ṙc  = G_r (σ_r − σ_target),   G_r = α 2π Rc H / (Σ_c kn,c Δt),   |Ṙc| ≤ v_max
/// with no contact Ṙc = −v_max (contract). e_r and the radius are taken about each wall's own axis
/// (`MeshWall::axis_point`/`axis`: its reference point and +z from `add_mesh_wall` unless set with
/// `set_mesh_wall_radial_rate`; the servo keeps it). Rc is the mean over its walls of
/// `mesh_wall_inner_radius`; H (the height of the face in contact with grains, e.g. the distance between
/// the oedometer plates, or the stack height of the rings) comes from a rule evaluated every update.
/// Contacts on a ring's top and bottom annuli count in Σkn but carry no radial force (see `ServoState`:
/// `area` holds 2π Rc H, `outward_speed` holds Ṙc, `wall_stress[0]` holds σ_r).
class RadialServo : public ServoBase {
 public:
  using LengthFunction = std::function<double(const Simulation&)>;

  /// Throws std::invalid_argument for no or unknown or repeated mesh walls and for the settings checks of
  /// PlanarServo.
  RadialServo(const Simulation& sim, std::vector<std::uint32_t> mesh_walls, double target_stress,
              LengthFunction height, const ServoSettings& settings);

  /// Measure σ_r from the last step, update the gain, set the radial rate of its walls. Call before
  /// `sim.step()`. Throws std::domain_error if the height or radius is not > 0.
  void update(Simulation& sim);

  double radius(const Simulation& sim) const;  ///< Rc now, m
  double stress(const Simulation& sim) const;  ///< σ_r now, Pa
  double relative_error(const Simulation& sim) const;  ///< |σ_r − σ_t|/σ_t now
  bool converged(double tolerance = 0.01) const;       ///< at the last update
  bool converged(const Simulation& sim, double tolerance = 0.01) const { return relative_error(sim) <= tolerance; }
  double gain_now(const Simulation& sim) const;        ///< G_r now, m/(s·Pa); 0 with no contacts

  void stop(Simulation& sim) const;  ///< radial rate 0 on its walls
  const std::vector<std::uint32_t>& walls() const { return walls_; }

 private:
  struct Sums {
    double radial_force = 0.0, normal_stiffness = 0.0;
    std::uint32_t contacts = 0;
  };
  Sums sum_contacts(const Simulation& sim) const;

  std::vector<std::uint32_t> walls_;
  LengthFunction height_;
};

/// Smallest distance of a mesh wall's vertices from its axis (its inner radius; for an inscribed polygon
/// the circle radius), m.
double mesh_wall_inner_radius(const Simulation& sim, std::uint32_t mesh_wall);

/// An area rule that returns a fixed value (m²).
PlanarServo::AreaFunction constant_area(double area);

/// The six planes of a box (cubical cell): `wall[a][0]` the lower face of axis a (normal +e_a into the
/// sample), `wall[a][1]` the upper face (normal −e_a). The default is the order of protocols/box_job.cpp.
struct BoxWalls {
  std::uint32_t wall[3][2] = {{0, 1}, {2, 3}, {4, 5}};
};

/// Distance between the two planes of axis a: (p_upper − p_lower) · n_lower, m.
double box_dimension(const Simulation& sim, const BoxWalls& box, int axis);
/// Area of the faces normal to axis a: product of the two other current dimensions (§4.2), m².
double box_face_area(const Simulation& sim, const BoxWalls& box, int axis);
/// Mean compressive normal stress on the two faces of axis a (compression positive), Pa: ½ Σ −F_w·n_w / A_a.
double box_stress(const Simulation& sim, const BoxWalls& box, int axis);
/// Area rule for a servo on the faces of axis a of `box`.
PlanarServo::AreaFunction box_face_area_rule(const BoxWalls& box, int axis);
/// Three symmetric pair servos (x, y, z in that order) driving the box to the principal stresses
/// `targets` (Pa).
std::vector<PlanarServo> make_box_servos(const Simulation& sim, const BoxWalls& box, const double (&targets)[3],
                                         const ServoSettings& settings);

/// Stop criterion of a servo stage (§4.1, §5.3): every servo wall (planar or radial) within `stress_tolerance` of its target
/// AND R_avg (compute_diagnostics().ratio_average) ≤ `ratio_limit`, checked every `check_interval` steps.
struct ServoStageCriteria {
  double stress_tolerance = 0.01;      ///< relative, per wall (paper: 0.01)
  double ratio_limit = 1.0e-5;         ///< R_avg limit (Q30: 1e-5 for packings where affordable, else 1e-4)
  std::uint64_t check_interval = 100;  ///< K, steps between checks (≥ 1)
  std::uint64_t max_steps = 1000000;   ///< give up after this many steps of the stage (≥ 1)
};

enum class ServoStageStatus {
  converged,   ///< the stop criterion held at a check
  step_limit,  ///< max_steps taken without the criterion holding: the stage failed
};
const char* to_string(ServoStageStatus status);

/// What a check saw (passed to the progress callback, and the last one returned in the report).
struct ServoStageProgress {
  std::uint64_t steps = 0;           ///< steps taken in this stage so far
  double max_stress_error = 0.0;     ///< largest relative stress error over all servo walls
  double ratio_average = 0.0;        ///< R_avg
  bool stresses_converged = false;   ///< every servo wall within the tolerance
  bool ratio_converged = false;      ///< R_avg ≤ limit
};
using ServoProgressFunction = std::function<void(const ServoStageProgress&)>;

struct ServoStageReport {
  ServoStageStatus status = ServoStageStatus::step_limit;
  ServoStageProgress last;  ///< the final check
  std::string message;      ///< one line for logs and manifests, e.g. why the stage failed
  bool converged() const { return status == ServoStageStatus::converged; }
};

/// A servo stage one step at a time (what `run_servo_stage` runs to its end), so that a protocol can stop
/// between any two steps, e.g. for a checkpoint: `steps()` and `last()` are its whole state, and the second
/// constructor form continues a stage from them.
class ServoStageRun {
 public:
  /// Throws std::invalid_argument for a non-positive tolerance or limit, or a zero interval or step count.
  explicit ServoStageRun(const ServoStageCriteria& criteria, std::uint64_t steps = 0,
                         const ServoStageProgress& last = {});
  /// One cycle (planar servos, radial servos, the step), then every `check_interval` steps and after the last
  /// allowed step the check, which calls `progress`. Returns true when the stage has ended (the criterion
  /// held at this check, or the step limit is reached); no further step is allowed then.
  bool step(Simulation& sim, std::vector<PlanarServo>& planar, std::vector<RadialServo>& radial,
            const ServoProgressFunction& progress = {});
  bool done() const { return done_; }
  std::uint64_t steps() const { return steps_; }
  const ServoStageProgress& last() const { return last_; }
  /// Status, final check and message (meaningful once done()).
  ServoStageReport report() const;

 private:
  ServoStageCriteria criteria_;
  std::uint64_t steps_ = 0;
  ServoStageProgress last_;
  bool done_ = false;
};

/// Run a servo stage: each step updates every servo, then steps the simulation; every `check_interval`
/// steps (and after the last allowed step) evaluates the stop criterion and calls `progress` if given.
/// Returns at the first check where it holds, or with status step_limit after `max_steps` steps — it never
/// runs longer. The walls keep their last servo velocities on return (call `stop` to freeze them).
/// Throws std::invalid_argument for a non-positive tolerance or limit, or a zero interval or step count.
ServoStageReport run_servo_stage(Simulation& sim, std::vector<PlanarServo>& servos, const ServoStageCriteria& criteria,
                                 const ServoProgressFunction& progress = {});
/// The same with radial servos as well (each cycle: planar servos, then radial servos, then the step).
ServoStageReport run_servo_stage(Simulation& sim, std::vector<PlanarServo>& planar, std::vector<RadialServo>& radial,
                                 const ServoStageCriteria& criteria, const ServoProgressFunction& progress = {});

}  // namespace grainlab
