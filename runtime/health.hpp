#pragma once
/// @file health.hpp
/// @brief Numerical fault detection (issue 9 item 4). A check, run every `interval` steps and before every
/// checkpoint, that stops the run with a SimulationError (CLI exit code 3) naming the step, the particle id
/// or the contact (particle ids, wall index) and the offending value. The checks, in the order they run:
///
/// 1. **Non-finite state**: Δt, positions, velocities, spins of every particle (by id), then the per-step
///    force and moment results of every ball–ball, ball–plane and ball–mesh contact.
/// 2. **Timestep**: for every ball with active contacts, the PFC bound Δt_b = min(sqrt(m/k_tran),
///    sqrt(I/k_rot)) (docs/physics.md §2.3, inertial masses, i.e. after density scaling) from the stiffnesses of
///    the last force pass; fault when Δt > timestep_margin · min_b Δt_b. The automatic timestep is
///    f_s · min_b Δt_b (f_s ≤ 1), so it passes with the default margin 1; a fixed Δt fails once it is beyond
///    the stability estimate itself.
/// 3. **Overlap**: fault when a ball–ball overlap (of the last force pass) exceeds max_overlap_fraction ×
///    the smaller radius, or a ball–wall overlap exceeds max_overlap_fraction × the ball's radius. Default
///    0.5 R: linear contacts are calibrated for overlaps of a few per cent of R; at half a radius a ball's
///    centre is near the partner's surface and the contact normal is no longer meaningful.
/// 4. **Kinetic-energy blow-up**: with KE_prev the kinetic energy (translational + rotational, true masses)
///    at the previous check, fault when KE > energy_growth_factor · max(KE_prev, E_floor), where
///    E_floor = Σ ½ m_i (energy_floor_fraction · R_i / Δt)², the energy of every ball moving
///    energy_floor_fraction of its radius per step. Work done by walls and gravity is not subtracted: the
///    floor (default: 1 % of R per step, factor 100, i.e. balls at ~10 % of R per step) keeps loading from
///    rest from tripping it, while an unstable integration grows exponentially and passes it within a few
///    checks. The first check only records KE_prev.
///
/// Overlaps and stiffnesses are those of the last force pass (positions at the start of the last step);
/// before the first step there are none and only check 1 applies.
#include <cstdint>
#include <string>

#include "runtime/simulation.hpp"

namespace grainlab {

struct HealthSettings {
  std::uint64_t interval = 100;        ///< steps between checks in after_step (0: only explicit check() calls)
  double max_overlap_fraction = 0.5;   ///< δ / R allowed (R: the smaller radius of a ball–ball contact)
  double timestep_margin = 1.0;        ///< Δt allowed up to margin × min_b sqrt(m_b / k_b)
  double energy_growth_factor = 100.0; ///< KE growth between checks that counts as a blow-up
  double energy_floor_fraction = 0.01; ///< E_floor speed as a fraction of R per step
};

class HealthMonitor {
 public:
  /// `context` (e.g. the job or stage name) starts every message.
  explicit HealthMonitor(HealthSettings settings = {}, std::string context = "");

  /// check() when the step count is a multiple of the interval.
  void after_step(const Simulation& sim) {
    if (settings_.interval > 0 && sim.step_count() % settings_.interval == 0) check(sim);
  }
  /// Run every check now; throws SimulationError on the first fault found. With `record_energy` false the
  /// energy reference stays as it was (a check before a checkpoint then leaves later decisions unchanged).
  void check(const Simulation& sim, bool record_energy = true);

  const HealthSettings& settings() const { return settings_; }
  /// KE at the previous check, J (negative: none yet). Store it with a checkpoint so that a resumed run
  /// takes the same decisions.
  double previous_kinetic_energy() const { return previous_ke_; }
  void set_previous_kinetic_energy(double ke) { previous_ke_ = ke; }

 private:
  HealthSettings settings_;
  std::string context_;
  double previous_ke_ = -1.0;
};

/// The individual checks (each throws SimulationError; `context` starts the message).
void check_finite_state(const Simulation& sim, const std::string& context = "");
void check_timestep(const Simulation& sim, double margin, const std::string& context = "");
void check_overlaps(const Simulation& sim, double max_fraction, const std::string& context = "");

/// Σ ½ m v² + ½ I ω² over all balls (true masses), J.
double kinetic_energy(const Simulation& sim);

}  // namespace grainlab
