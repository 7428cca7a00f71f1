#pragma once
/// @file simulation.hpp
/// @brief The stepping engine: owns particles, walls, contact lists and the order of operations of one
/// cycle (docs/physics.md §2.1). Protocols drive it through this public API only.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <array>

#include "kernels/timestep.hpp"
#include "runtime/contact_store.hpp"
#include "runtime/mesh_walls.hpp"
#include "runtime/neighbor_search.hpp"
#include "runtime/particle_store.hpp"

namespace grainlab {

/// Engine settings (SI units).
struct SimulationSettings {
  double timestep = 0.0;            ///< s; used as is unless auto_timestep
  bool auto_timestep = false;       ///< PFC stiffness-based estimate (docs/physics.md §2.3)
  double safety_factor = 0.8;       ///< f_s of the automatic timestep and of density scaling
  std::uint32_t timestep_interval = 100;  ///< steps between automatic timestep / density-scaling updates
  bool density_scaling = false;     ///< per-body inertial mass scaling to `timestep` (docs/physics.md §2.4)
  double local_damping = 0.7;       ///< α (docs/physics.md §2.2, Q3)
  /// Velocity whose sign local damping opposes: false, the half-step velocity v(t−Δt/2) (PFC; docs/physics.md §2.2
  /// recommends it); true, the predictor v(t−Δt/2) + ½Δt F/m (YADE), per degree of freedom and for spins.
  bool damping_predictor = false;
  Vec3 gravity;                     ///< m/s² (off by default, Q19)
  double skin = 0.0;                ///< neighbour skin, m (> 0)
  std::uint32_t reorder_interval = 8;  ///< permute particles into cell order every this many rebuilds (0: never)
  double max_step_displacement = 0.0;  ///< cap on |v| Δt per step, m (0: off; genesis stage B, docs/physics.md §5.2)
};

/// Contact properties by material pair, resolved at setup.
struct MaterialTable {
  std::uint32_t ball_materials = 1;
  std::uint32_t wall_materials = 1;
  std::vector<MaterialPair> ball_ball;  ///< ball_materials²
  std::vector<MaterialPair> ball_wall;  ///< ball_materials × wall_materials

  MaterialTableView view() const { return {ball_ball.data(), ball_wall.data(), ball_materials, wall_materials}; }
};

/// What a protocol (e.g. a servo) reads of one wall after each step.
struct WallLoad {
  Vec3 force;              ///< Σ F_c on the wall, N
  Vec3 moment;             ///< Σ (x_c − wall point) × F_c, N·m
  std::uint32_t contacts = 0;   ///< active contacts
  double normal_stiffness = 0.0;  ///< Σ kn of active contacts, N/m
  double radial_force = 0.0;      ///< mesh walls: Σ F_c · e_r(x_c) about the group's axis (outward +), N
};

class Simulation {
 public:
  Simulation(ParticleStore particles, MaterialTable materials, SimulationSettings settings);

  /// Add an infinite plane through `point` with unit `normal` pointing into the sample; returns its index.
  std::uint32_t add_plane(const Vec3& point, const Vec3& normal, const Vec3& velocity = {}, std::uint32_t material = 0);
  void set_wall_velocity(std::uint32_t wall, const Vec3& velocity);
  const PlaneWall& plane(std::uint32_t wall) const { return planes_[wall]; }
  std::uint32_t wall_count() const { return static_cast<std::uint32_t>(planes_.size()); }
  const WallLoad& wall_load(std::uint32_t wall) const { return wall_loads_[wall]; }

  /// Add a triangle-mesh wall group (kinematic rigid body): vertices in m, triangles as vertex indices.
  /// Moments are taken about `reference_point`, which moves with the group. Returns the group index.
  std::uint32_t add_mesh_wall(const std::vector<Vec3>& vertices,
                              const std::vector<std::array<std::uint32_t, 3>>& triangles, const Vec3& reference_point,
                              const Vec3& velocity = {}, std::uint32_t material = 0);
  /// Prescribe the translational velocity of a mesh wall group (may change at any step), m/s. Components
  /// along fixed axes are held at zero.
  void set_mesh_wall_velocity(std::uint32_t wall, const Vec3& velocity);
  /// Block translation of a mesh wall group along the chosen axes (shear rings: fixed in z).
  void set_mesh_wall_fixed_axes(std::uint32_t wall, bool x, bool y, bool z);
  /// Prescribe a radial expansion rate Ṙ (m/s) about an axis: every vertex moves along its radial direction.
  void set_mesh_wall_radial_rate(std::uint32_t wall, double rate, const Vec3& axis_point, const Vec3& axis);
  const MeshWall& mesh_wall(std::uint32_t wall) const { return meshes_.walls.at(wall); }
  std::uint32_t mesh_wall_count() const { return meshes_.wall_count(); }
  /// Force, moment about the reference point, active contacts and Σ kn of a mesh wall group.
  const WallLoad& mesh_wall_load(std::uint32_t wall) const { return mesh_loads_.at(wall); }
  const MeshWalls& mesh_walls() const { return meshes_; }
  const BallMeshContacts& mesh_contacts() const { return mesh_pairs_; }

  /// One cycle: rebuild if needed, contact forces, wall loads, gather + integrate, walls advance.
  void step();
  /// `steps` cycles; the last one writes the ball–ball contact records (request_contact_records).
  void run(std::uint64_t steps) {
    for (std::uint64_t s = 0; s < steps; ++s) {
      if (s + 1 == steps) request_contact_records();
      step();
    }
  }
  /// The next step() also writes one record per ball–ball contact (force and moment on the partner,
  /// BallBallContacts::partner_load), which diagnostics, contact lists and the health checks read. Steps
  /// skip them otherwise: the integration needs only per-ball sums, and the records are a measurable part of
  /// the ball–ball force pass (bench/README.md, "Measured notes"). Call it before the step after which
  /// records are read.
  void request_contact_records() { records_requested_ = true; }
  /// Whether the ball–ball contact records describe the last step (true before the first step: all zero).
  bool contact_records_current() const { return records_step_ == steps_; }
  /// Throws std::logic_error naming `reader` unless contact_records_current().
  void require_contact_records(const char* reader) const;

  const ParticleStore& particles() const { return particles_; }
  /// Mutable access for set-up (velocities, positions); call invalidate_neighbors() after moving balls.
  ParticleStore& particles_for_setup() { return particles_; }
  void invalidate_neighbors() { need_rebuild_ = true; }

  const BallBallContacts& ball_contacts() const { return pairs_; }
  const BallWallContacts& wall_contacts() const { return wall_pairs_; }
  const MaterialTable& materials() const { return materials_; }
  /// Install new contact properties (same material counts), e.g. the packing friction, then the test's set.
  /// Stored shear forces and rolling moments are kept; the next step caps them at the new limits.
  void set_materials(const MaterialTable& materials);
  /// Change the local damping α or the displacement cap between stages.
  void set_local_damping(double alpha);
  void set_max_step_displacement(double cap_m);
  const SimulationSettings& settings() const { return settings_; }

  double time() const { return time_; }
  std::uint64_t step_count() const { return steps_; }
  double timestep() const { return dt_; }
  std::uint64_t rebuild_count() const { return rebuilds_; }

  /// Stiffness bound of the stable timestep, f_s · min_b Δt_b (docs/physics.md §2.3) over the current contacts;
  /// a ball without contacts counts as one contact with an equal ball (the bound is updated only every
  /// `timestep_interval` steps, and a free grain may collide before the next update), s.
  double critical_timestep_estimate() const;
  /// The same bound with every ball in one contact with an equal ball (the automatic timestep before any
  /// contact exists), s.
  double single_contact_timestep() const;
  /// Kinematic constraint of docs/physics.md §2.3: skin / (4 max |v|) over the balls' current velocities; +inf
  /// when nothing moves, s.
  double kinematic_timestep() const;

  /// FNV-1a hash of the full dynamic state: particles in id order (positions, velocities, spins), then the
  /// contact lists in list order (keys and history). Equal for any thread count; the list order depends
  /// on the skin and the reorder schedule, so compare across those with tolerances, not hashes.
  std::uint64_t state_hash() const;

 private:
  /// Checkpoint serialisation (runtime/checkpoint.cpp) reads and restores every member below.
  friend struct SimulationCheckpointAccess;

  void rebuild_neighbors();
  void compute_contact_forces();
  void update_timestep_and_scaling();
  void sum_wall_loads();
  BodyStiffness body_stiffness(std::uint32_t i) const;
  /// f_s · min_b Δt_b with each ball's contacts (`from_contacts`) or one equal contact for every ball.
  double stiffness_timestep(bool from_contacts) const;
  /// The automatic timestep: min(critical_timestep_estimate(), kinematic_timestep()), s.
  double automatic_timestep() const;

  ParticleStore particles_;
  MaterialTable materials_;
  SimulationSettings settings_;
  std::vector<PlaneWall> planes_;
  std::vector<std::uint32_t> plane_material_;
  MeshWalls meshes_;
  BallMeshContacts mesh_pairs_;
  std::vector<WallLoad> mesh_loads_;
  double mesh_displacement_ = 0.0;  ///< upper bound of the largest vertex displacement since the last build, m
  std::vector<Vec3> wall_ref_points_;
  std::vector<WallLoad> wall_loads_;
  CellGrid grid_;
  BallBallContacts pairs_;
  BallWallContacts wall_pairs_;
  double dt_ = 0.0;
  double time_ = 0.0;
  std::uint64_t steps_ = 0;
  std::uint64_t rebuilds_ = 0;
  bool need_rebuild_ = true;
  bool forces_current_ = false;
  bool has_dashpots_ = false;
  bool records_requested_ = false;   ///< the next step writes the ball–ball contact records
  std::uint64_t records_step_ = 0;   ///< step count after the step that last wrote them
};

/// For protocols that measure when a growing quantity (a strain) reaches its next threshold: ask for the
/// contact records of the next step if the quantity, now `value` and growing by about `per_step` a step, may
/// reach `threshold` during it (twice the increment, as Δt may change at that step). Pair it with a due test
/// that also needs contact_records_current(): a step that crosses unforeseen then just defers the
/// measurement by one step.
inline void request_contact_records_near(Simulation& sim, double value, double per_step, double threshold) {
  if (value + 2.0 * std::fabs(per_step) >= threshold) sim.request_contact_records();
}

}  // namespace grainlab
