#pragma once
/// @file engine_config.hpp
/// @brief Config → engine structs: contact properties of a material pair and the engine settings.
#include <string>

#include "kernels/contact_stiffness.hpp"
#include "runtime/config.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

/// Read `[prefix]`: model ("linear" | "rrlinear"), stiffness as (kn, ks) or (emod, kratio), friction,
/// rolling_friction (rrlinear only), dashpot ratios and mode. Exactly one stiffness form must be given.
MaterialPair read_material_pair(ConfigReader& cfg, const std::string& prefix, const std::string& default_model);

/// Read [timestep], [damping], [neighbor] and `simulation.gravity`. `typical_radius` sets the default skin.
SimulationSettings read_simulation_settings(ConfigReader& cfg, double typical_radius);

}  // namespace grainlab
