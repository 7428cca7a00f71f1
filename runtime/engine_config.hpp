#pragma once
/// @file engine_config.hpp
/// @brief Config → engine structs: contact properties of a material pair and the engine settings.
#include <string>

#include "kernels/contact_stiffness.hpp"
#include "runtime/config.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

/// Read `[prefix]`: model ("linear" | "rrlinear"), stiffness as (kn, ks) or (emod, kratio), friction,
/// rolling_friction (rrlinear only), dashpot ratios and mode; not both stiffness forms. Without a base, keys not
/// given take the generic defaults (E* 700 MPa, kn/ks 5, μ 0, μr 0, no dashpots).
MaterialPair read_material_pair(ConfigReader& cfg, const std::string& prefix, const std::string& default_model);
/// The same over `base` (e.g. the sand's calibrated set): every key given replaces the base's value, every key not
/// given keeps it — a run that sets only `contact.ball_ball.friction` keeps the sand's E*, kn/ks and μr instead of
/// silently dropping to the generic defaults. kn and ks replace a deformability base only together; the model
/// defaults to rrlinear when the base has rolling friction; "linear" sets μr to 0.
MaterialPair read_material_pair(ConfigReader& cfg, const std::string& prefix, const std::string& default_model,
                                const MaterialPair& base);

/// Read [timestep], [damping], [neighbor] and `simulation.gravity`. `typical_radius` sets the default skin.
SimulationSettings read_simulation_settings(ConfigReader& cfg, double typical_radius);

}  // namespace grainlab
