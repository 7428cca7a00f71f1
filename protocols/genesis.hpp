#pragma once
/// @file genesis.hpp
/// @brief Specimen genesis by boundary contraction in a cubical or cylindrical vessel (docs/physics.md §5, Itasca
/// MMSP style): stage A an overlapping grain cloud at a chosen porosity, stage B frictionless rearrangement
/// until the overlap ratio is ≤ 0.25, stage C servo contraction to the target with the packing friction,
/// stage D the test's contact properties installed and the specimen re-equilibrated. Each stage ends on its
/// criterion (or fails with a message at its step limit), never on a fixed step count alone. Stages B–D are
/// one code path for both vessels; only the cloud, the walls and the servos differ:
/// * cube: six planes, three symmetric pair servos to the isotropic target;
/// * cylinder (oedometer ring, docs/physics.md §5.3, §6.2): a rigid side wall of fixed radius (CGAL-meshed
///   cylinder, mesh wall 0), a fixed bottom plane (plane 0) and the top plane (plane 1), which alone servos
///   to the axial seating stress.
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kernels/contact_stiffness.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

/// What every vessel's genesis needs.
struct GenesisSpec {
  std::vector<double> diameters;        ///< grain diameters, m (e.g. from sample_diameters)
  double density = 2650.0;              ///< kg/m³
  double cloud_porosity = 0.6;          ///< porosity of the cloud ignoring overlaps (stage A)
  double overlap_ratio_limit = 0.25;    ///< stage B ends when max δ/min(R1,R2) ≤ this (Q7)
  double packing_friction = 0.0;        ///< μ_pack (stage C)
  double packing_rolling_friction = 0.5;  ///< μr while packing (Q8)
  MaterialPair ball_ball;               ///< the test's ball–ball set (stiffness also used while packing)
  MaterialPair ball_wall;               ///< ball–wall set (frictionless walls in the cubical cell)
  double stress_tolerance = 0.01;       ///< per wall, relative (paper)
  double ratio_limit = 1e-4;            ///< R_avg at the end of stages C and D (Q30)
  double max_wall_speed = 0.0;          ///< v_max of the servos, m/s (0: from the inertial number, see .cpp)
  double servo_relaxation = 0.5;        ///< α of the servo gain (stages C and D), (0, 1]
  double servo_gain_boost_max = 1.0;    ///< B_max of the adaptive servo gain (stages C and D); 1 = fixed gain
  double local_damping = 0.7;           ///< α in every stage (Q3)
  double skin_ratio = 0.1;              ///< skin as a fraction of the mean radius
  std::uint64_t seed = 1;               ///< placement stream (the diameters carry their own)
  std::uint64_t max_steps_per_stage = 2000000;
};

/// v_max of the genesis servos (Q29): spec.max_wall_speed if set, else the wall speed that strains a cell of size
/// `length` (m) at an inertial number of 1e-3 under `stress` (Pa): v = 1e-3 L sqrt(p/ρ)/d with d the mean diameter.
double quasi_static_servo_speed(const GenesisSpec& spec, double mean_radius, double length, double stress);

/// Stage A in a cylinder: grain centres uniform in the cylinder of `radius` (shrunk by each grain's radius) between
/// z = r and `height` − r, from the counter-based stream of `seed` (the same cloud for any thread count), m.
ParticleStore cylinder_cloud(const std::vector<double>& diameters, double density, double radius, double height,
                             std::uint64_t seed);

struct CubeGenesisSpec : GenesisSpec {
  double confining_stress = 300e3;  ///< isotropic target p0, Pa
};

/// A rigid cylindrical ring of fixed radius on a fixed bottom plate; the top plate contracts the cloud
/// axially to the seating stress (the paper keeps bottom and side fixed, docs/physics.md §5.3; Q10: 10 kPa).
struct CylinderGenesisSpec : GenesisSpec {
  double radius = 0.05;              ///< inner radius of the ring, m (the circumscribed circle of the facets)
  double seating_stress = 10e3;      ///< axial target of stages C and D on the top plate, Pa
  std::uint32_t facets_around = 0;   ///< facets of the ring around (0: about one per mean grain diameter, ≥ 64)
};

/// The walls of a cylindrical cell (as build_cylinder_specimen makes them) and its measures.
struct CylinderCell {
  std::uint32_t bottom = 0;          ///< plane, normal +z
  std::uint32_t top = 1;             ///< plane, normal −z
  std::uint32_t side = 0;            ///< mesh wall: the ring's inner face, axis z through the origin
  double radius = 0.05;              ///< circumscribed radius of the facets, m
  std::uint32_t facets_around = 64;

  /// Cross-section the grains fill: the inscribed n-gon, ½ n R² sin(2π/n), m².
  double area() const;
  /// Distance between the plates, m.
  double height(const Simulation& sim) const;
  /// Compressive stress on a plate (F · (−n)/A), Pa.
  double plate_stress(const Simulation& sim, std::uint32_t plane) const;
  /// Radial stress on the side wall: Σ F·e_r / (2π R H) (docs/physics.md §4.3; mesh_wall_load radial force), Pa.
  double radial_stress(const Simulation& sim) const;
};

struct GenesisStage {
  std::string name;
  std::uint64_t steps = 0;
  bool converged = false;
  std::string message;
};

struct GenesisResult {
  std::unique_ptr<Simulation> simulation;  ///< the specimen: cube: six planes 0–5 as in the box job;
                                           ///< cylinder: the walls of `cylinder`
  std::vector<GenesisStage> stages;
  bool ok = false;                 ///< every stage met its criterion
  double void_ratio = 0.0;         ///< e = (V_cell − V_s)/V_s at the end
  double mean_stress = 0.0;        ///< mean of the three wall stresses, Pa
  double wall_stress[3] = {0, 0, 0};  ///< σ_xx, σ_yy, σ_zz from the walls (cylinder: σ_r, σ_r, mean of the plates), Pa
  double edge[3] = {0, 0, 0};      ///< final cell dimensions (cylinder: 2R, 2R, H), m
  double max_overlap_ratio = 0.0;  ///< at the end of stage B
  double solid_volume = 0.0;       ///< Σ 4/3 π R³ (no lens correction), m³
  CylinderCell cylinder;           ///< cylinder vessels only
};

/// The void ratio of a specimen's interior: a measurement sphere at the cell's centre whose surface stays
/// 2 d50 inside the nearest wall, so that the loose layer along flat walls (about one grain thick) is left
/// out. Comparable with the void ratio of a periodic or a much larger specimen; the wall-based e
/// (GenesisResult::void_ratio) is the one a laboratory measures on the whole sample.
struct InteriorVoidRatio {
  double void_ratio = NAN;   ///< n/(1 − n) of the sphere (NaN when the cell is under 4 d50 across)
  double radius = 0.0;       ///< m
  std::uint32_t grains = 0;  ///< grains whose centre lies inside
  double coordination = NAN; ///< C_n of those grains (walls included)
};
InteriorVoidRatio interior_void_ratio(const GenesisResult& specimen);

using GenesisProgress = std::function<void(const std::string& stage, std::uint64_t steps, double stress_error,
                                           double ratio_average)>;

/// Target-void-ratio mode: find the packing friction μ_pack that gives e within `tolerance` of `target`
/// (the paper tuned μ_pack by hand). e(μ_pack) grows with μ_pack, so a secant search kept inside a bracket
/// (Illinois false position once the target is bracketed) over repeated contractions converges in a few
/// builds; every build uses the same grains and cloud (same seeds), so e(μ_pack) is a deterministic function.
struct VoidRatioTarget {
  double target = 0.55;
  bool interior = false;  ///< aim the measurement sphere's e (interior_void_ratio) instead of the whole cell's
  double tolerance = 0.01;
  double friction_low = 0.0, friction_high = 0.5;  ///< search interval of μ_pack
  int max_builds = 8;
  double initial_slope = 0.62;  ///< de/dμ_pack for the first secant step (Table 2: (0.79 − 0.48)/0.5)
};

struct VoidRatioSearch {
  GenesisResult specimen;  ///< the build closest to the target
  double packing_friction = 0.0;  ///< μ_pack of that build
  std::vector<std::pair<double, double>> tried;  ///< (μ_pack, e) of every build, in order
  bool hit = false;        ///< |e − target| ≤ tolerance with every stage converged
};

/// Repeat build_cube_specimen with varying packing friction (spec.packing_friction is the first guess).
VoidRatioSearch build_cube_specimen_at_void_ratio(CubeGenesisSpec spec, const VoidRatioTarget& target,
                                                  const GenesisProgress& progress = {});

/// Build a specimen in a cylinder (walls as in CylinderCell). Throws InputError like build_cube_specimen and
/// for a non-positive radius, a seating stress ≤ 0, or a grain that does not fit the ring.
GenesisResult build_cylinder_specimen(const CylinderGenesisSpec& spec, const GenesisProgress& progress = {});

/// Target-height mode of the cylinder (docs/physics.md §6.2: H after seating ≈ H0): the grains fill
/// V_s = A H0/(1 + e_guess), drawn by `sample(V_s)`; if the seated height misses H0 by more than
/// `height_tolerance` (relative), V_s is corrected once by H0/H (the factor kept within [1/1.3, 1.3]) and the
/// specimen rebuilt with newly drawn grains. `heights` lists the seated height of each build.
struct CylinderHeightSearch {
  GenesisResult specimen;            ///< the last build
  std::vector<double> heights;       ///< seated height per build, m
  std::vector<std::size_t> grains;   ///< grain count per build
};
using GrainSampler = std::function<std::vector<double>(double solid_volume_m3)>;
CylinderHeightSearch build_cylinder_specimen_at_height(CylinderGenesisSpec spec, double target_height,
                                                       double void_ratio_guess, double height_tolerance,
                                                       const GrainSampler& sample,
                                                       const GenesisProgress& progress = {});

/// Build a specimen in a cube. Throws InputError for an inconsistent spec (no grains, porosity out of
/// (0, 1), non-positive stress); a stage that does not converge leaves ok = false with the stage's message.
GenesisResult build_cube_specimen(const CubeGenesisSpec& spec, const GenesisProgress& progress = {});

}  // namespace grainlab
