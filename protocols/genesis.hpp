#pragma once
/// @file genesis.hpp
/// @brief Specimen genesis by boundary contraction in a cubical vessel (physics.md §5, Itasca MMSP style):
/// stage A an overlapping grain cloud at a chosen porosity, stage B frictionless rearrangement until the
/// overlap ratio is ≤ 0.25, stage C servo of all six walls to the isotropic target with the packing friction,
/// stage D the test's contact properties installed and the specimen re-equilibrated. Each stage ends on its
/// criterion (or fails with a message at its step limit), never on a fixed step count alone.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kernels/contact_stiffness.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

struct CubeGenesisSpec {
  std::vector<double> diameters;        ///< grain diameters, m (e.g. from sample_diameters)
  double density = 2650.0;              ///< kg/m³
  double cloud_porosity = 0.6;          ///< porosity of the cloud ignoring overlaps (stage A)
  double overlap_ratio_limit = 0.25;    ///< stage B ends when max δ/min(R1,R2) ≤ this (Q7)
  double packing_friction = 0.0;        ///< μ_pack (stage C)
  double packing_rolling_friction = 0.5;  ///< μr while packing (Q8)
  double confining_stress = 300e3;      ///< isotropic target p0, Pa
  MaterialPair ball_ball;               ///< the test's ball–ball set (stiffness also used while packing)
  MaterialPair ball_wall;               ///< ball–wall set (frictionless walls in the cubical cell)
  double stress_tolerance = 0.01;       ///< per wall, relative (paper)
  double ratio_limit = 1e-4;            ///< R_avg at the end of stages C and D (Q30)
  double max_wall_speed = 0.0;          ///< v_max of the servos, m/s (0: from the inertial number, see .cpp)
  double local_damping = 0.7;           ///< α in every stage (Q3)
  double skin_ratio = 0.1;              ///< skin as a fraction of the mean radius
  std::uint64_t seed = 1;               ///< placement stream (the diameters carry their own)
  std::uint64_t max_steps_per_stage = 2000000;
};

struct GenesisStage {
  std::string name;
  std::uint64_t steps = 0;
  bool converged = false;
  std::string message;
};

struct GenesisResult {
  std::unique_ptr<Simulation> simulation;  ///< the specimen: six planes 0–5 as in the box job
  std::vector<GenesisStage> stages;
  bool ok = false;                 ///< every stage met its criterion
  double void_ratio = 0.0;         ///< e = (V_cell − V_s)/V_s at the end
  double mean_stress = 0.0;        ///< mean of the three wall-pair stresses, Pa
  double wall_stress[3] = {0, 0, 0};  ///< σ_xx, σ_yy, σ_zz from the walls, Pa
  double edge[3] = {0, 0, 0};      ///< final cell dimensions, m
  double max_overlap_ratio = 0.0;  ///< at the end of stage B
};

using GenesisProgress = std::function<void(const std::string& stage, std::uint64_t steps, double stress_error,
                                           double ratio_average)>;

/// Target-void-ratio mode: find the packing friction μ_pack that gives e within `tolerance` of `target`
/// (the paper tuned μ_pack by hand). e(μ_pack) grows with μ_pack, so a secant search kept inside a bracket
/// (Illinois false position once the target is bracketed) over repeated contractions converges in a few
/// builds; every build uses the same grains and cloud (same seeds), so e(μ_pack) is a deterministic function.
struct VoidRatioTarget {
  double target = 0.55;
  double tolerance = 0.01;
  double friction_low = 0.0, friction_high = 0.5;  ///< search interval of μ_pack
  int max_builds = 8;
  double initial_slope = 0.62;  ///< de/dμ_pack for the first secant step (Table 2: (0.79 − 0.48)/0.5)
};

struct VoidRatioSearch {
  GenesisResult specimen;  ///< the build closest to the target
  std::vector<std::pair<double, double>> tried;  ///< (μ_pack, e) of every build, in order
  bool hit = false;        ///< |e − target| ≤ tolerance with every stage converged
};

/// Repeat build_cube_specimen with varying packing friction (spec.packing_friction is the first guess).
VoidRatioSearch build_cube_specimen_at_void_ratio(CubeGenesisSpec spec, const VoidRatioTarget& target,
                                                  const GenesisProgress& progress = {});

/// Build a specimen in a cube. Throws InputError for an inconsistent spec (no grains, porosity out of
/// (0, 1), non-positive stress); a stage that does not converge leaves ok = false with the stage's message.
GenesisResult build_cube_specimen(const CubeGenesisSpec& spec, const GenesisProgress& progress = {});

}  // namespace grainlab
