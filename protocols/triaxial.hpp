#pragma once
/// @file triaxial.hpp
/// @brief (True) triaxial test in a cubical cell of six frictionless planes (docs/physics.md §6.1): the axial (z)
/// walls move towards each other at a constant speed (strain control), the lateral walls servo to σ3 (x) and
/// σ2 (y; fixed, or from a b-value), stresses and strains from the walls. Plus the curve analysis
/// (peak, critical state, dilatancy, E50) and the misfit against measured curves.
///
/// Sign convention: compression positive for stresses and strains. ε_a = (L_z0 − L_z)/L_z0,
/// ε_v = (V_0 − V)/V_0 (ε_v < 0: dilation). σ_ii = mean over the two walls of axis i of the compressive normal
/// force over the current face area. q = σ_zz − ½(σ_xx + σ_yy), p = tr σ / 3, φ_mob = asin((σ1 − σ3)/(σ1 + σ3))
/// with σ1 = σ_zz and σ3 = min(σ_xx, σ_yy).
#include <cstdint>
#include <string>
#include <vector>

#include "protocols/record_column.hpp"
#include "runtime/servo.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

struct TriaxialSpec {
  double confining_stress = 300e3;      ///< σ3 on the x walls, Pa
  double intermediate_stress = 0.0;     ///< σ2 on the y walls, Pa (0: σ2 = σ3 + b (σ1 − σ3) from b_value)
  double b_value = 0.0;                 ///< b of a true-triaxial path (used when intermediate_stress is 0)
  double axial_strain_rate = 0.0;       ///< ε̇_a, 1/s (> 0): each axial wall moves at ε̇_a L_z0 / 2
  double max_axial_strain = 0.20;       ///< stop at this ε_a
  double record_strain_increment = 1e-3;  ///< one record per this much ε_a
  ServoSettings lateral_servo;          ///< α, v_max (> 0) and gain interval of the lateral servos
};

/// One point of the test (all SI, compression positive).
struct TriaxialRecord {
  double step = 0, time = 0;
  double eps_a = 0, eps_x = 0, eps_y = 0, eps_v = 0;  ///< engineering strains
  double eps_a_log = 0, eps_v_log = 0;                ///< natural strains ln(L0/L), ln(V0/V)
  double sigma_xx = 0, sigma_yy = 0, sigma_zz = 0;    ///< wall stresses, Pa
  double p = 0, q = 0;                                ///< Pa
  double void_ratio = 0;
  double phi_mob_deg = 0;       ///< mobilised friction angle
  double b_value = 0;           ///< (σ2 − σ3)/(σ1 − σ3) (0 while σ1 = σ3)
  double Z = 0, Z_mechanical = 0, Z_walls = 0;  ///< coordination numbers (docs/physics.md §7.4)
  double ratio_average = 0;     ///< R_avg
  double inertial_number = 0;   ///< I = γ̇ d50 / sqrt(p/ρ) with γ̇ = ε̇_1 − ε̇_3 over the last interval
  double kinetic_energy = 0;    ///< J
  double lateral_stress_error = 0;  ///< max |σ − σ_target|/σ_target of the two lateral wall pairs (what the symmetric servos control)
  double secant_modulus = 0;   ///< (q − q_0)/ε_a, Pa (NaN at the first record)
  double tangent_modulus = 0;  ///< Δq/Δε_a since the previous record, Pa (NaN at the first record)
  double dilatancy_angle_deg = 0;  ///< ψ from the increments since the previous record, sin ψ = −Δε_v/(2Δε_a − Δε_v)
  // The interior, without the loose layer along the six walls: a measurement sphere at the cell's centre whose
  // surface stays 2 d50 inside the nearest wall (docs/physics.md §7.1; the measure for a critical state line).
  double void_ratio_sphere = 0;  ///< n/(1 − n) of the sphere
  double p_sphere = 0, q_sphere = 0;  ///< contact-form stress of the sphere: trace/3 and σ_zz − ½(σ_xx + σ_yy), Pa
};

/// The record columns, every member of TriaxialRecord in its order (series columns, HDF5 attributes, and the
/// records of a checkpoint).
const std::vector<RecordColumn<TriaxialRecord>>& triaxial_record_fields();

/// What changes the future of a test besides the Simulation (checkpointed with it).
struct TriaxialState {
  double initial_edge[3] = {0, 0, 0};  ///< L_x0, L_y0, L_z0 at the start of shearing, m
  double solid_volume = 0;             ///< m³
  double next_record_strain = 0;       ///< ε_a of the next record
  double last_record_eps_a = 0, last_record_eps_x = 0, last_record_time = 0;  ///< for the strain rate of I
  double initial_q = 0, last_record_q = 0, last_record_eps_v = 0;  ///< for the moduli and ψ along the test
  bool has_record = false;                                         ///< a record has been taken
  ServoState servo_x, servo_y;
};

class TriaxialTest {
 public:
  /// Start shearing the specimen in `sim` (six planes as BoxWalls). `d50` (m) and `density` (kg/m³) enter the
  /// inertial number. Throws InputError for a spec out of range.
  TriaxialTest(Simulation& sim, const TriaxialSpec& spec, double d50, double density);
  /// Continue a test from a checkpointed state.
  TriaxialTest(Simulation& sim, const TriaxialSpec& spec, double d50, double density, const TriaxialState& state);

  /// One cycle: servo updates (σ2 target from b if so), then the simulation step.
  void step();
  double axial_strain() const;
  /// Due once the strain is reached and the last step wrote the contact records (step() asks for them near
  /// the strain of the next record and at the end, so at most one step late).
  bool record_due() const { return sim_.contact_records_current() && axial_strain() >= state_.next_record_strain; }
  bool finished() const { return sim_.contact_records_current() && axial_strain() >= spec_.max_axial_strain; }
  /// Measure a record now and schedule the next one.
  TriaxialRecord record();
  /// Measure without scheduling (no state change).
  TriaxialRecord measure() const;

  const TriaxialState& state() const;
  const TriaxialSpec& spec() const { return spec_; }
  double axial_wall_speed() const { return axial_speed_; }

 private:
  void start_walls();
  double edge(int axis) const;
  Simulation& sim_;
  TriaxialSpec spec_;
  double d50_, density_, axial_speed_ = 0;
  mutable TriaxialState state_;
  std::vector<PlanarServo> servos_;  ///< x pair (σ3), y pair (σ2)
};

/// Axial strain rate for a target inertial number: ε̇_a = I sqrt(p/ρ) / (1.5 d) (docs/physics.md §6.4, γ̇ ≈ 1.5 ε̇_a).
double strain_rate_for_inertial_number(double inertial_number, double mean_stress, double density, double d50);

/// Curve analysis of a test.
struct TriaxialSummary {
  double e0 = 0;                      ///< void ratio at the start of shearing
  double peak_q = 0, peak_axial_strain = 0;  ///< Pa, -
  double phi_peak_deg = 0;            ///< max φ_mob
  double phi_cs_deg = 0;              ///< mean φ_mob over ε_a ≥ critical_from (critical state estimate)
  double dilatancy_angle_deg = 0;     ///< max ψ, sin ψ = −dε_v/(2 dε_a − dε_v), slopes over ±half a window
  double e50 = 0;                     ///< secant modulus at half the peak deviator, (q_peak − q_0)/2 / ε_50, Pa
  double initial_poisson_ratio = 0;   ///< −ε_3/ε_1 at the first record with ε_a ≥ 0.05 %
  double eps_v_at_10 = 0;             ///< ε_v at ε_a = 10 % (interpolated; NaN if not reached)
  double max_contraction = 0;         ///< max ε_v (compression positive)
  double contraction_to_dilation_strain = 0;  ///< ε_a where ε_v peaks (phase transformation), -
  double final_void_ratio = 0;
  double mean_inertial_number = 0, max_inertial_number = 0;
  double max_lateral_stress_error = 0;  ///< over all records after the first
  double critical_state_dilatancy_deg = 0;  ///< mean ψ over ε_a ≥ critical_from (≈ 0 at critical state)
  /// Means over ε_a ≥ critical_from of e and p, from the walls and from the measurement sphere: the critical
  /// state point of the test (the last records, where ψ ≈ 0).
  double e_cs = 0, p_cs = 0, e_cs_sphere = 0, p_cs_sphere = 0;
};
TriaxialSummary summarize_triaxial(const std::vector<TriaxialRecord>& records, double critical_from = 0.15,
                                   double dilatancy_window = 0.01);

/// A measured curve: ε_a, q (Pa), ε_v (compression positive, fractions).
struct MeasuredCurve {
  std::string name;  ///< file stem
  std::vector<double> eps_a, q, eps_v;
};
/// Read a whitespace-separated file of three columns ε_a q ε_v (`#` comments). Throws InputError naming the file
/// and line for a malformed row, and for strains that look like percent (|ε| > 1) or a non-increasing ε_a.
MeasuredCurve read_measured_curve(const std::string& path);

/// Normalisation of the misfit of a measured curve: q by max |q_measured| (1 Pa if all zero), ε_v by max(range of
/// measured ε_v, 1e-3) (a floor so a nearly constant ε_v does not dominate).
struct MisfitScales {
  double q = 1.0, eps_v = 1e-3;
};
MisfitScales misfit_scales(const MeasuredCurve& measured);

/// Misfit of simulated against measured: each measured point inside the simulated ε_a range is compared with the
/// simulated curve interpolated linearly at its ε_a. q: RMS error / MisfitScales::q; ε_v: RMS error /
/// MisfitScales::eps_v. `points` counts the points used.
struct CurveMisfit {
  double q_nrmse = 0, eps_v_nrmse = 0;
  std::size_t points = 0;
};
CurveMisfit curve_misfit(const std::vector<double>& sim_eps_a, const std::vector<double>& sim_q,
                         const std::vector<double>& sim_eps_v, const MeasuredCurve& measured);

}  // namespace grainlab
