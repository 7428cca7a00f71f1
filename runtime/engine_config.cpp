#include "runtime/engine_config.hpp"

namespace grainlab {

MaterialPair read_material_pair(ConfigReader& cfg, const std::string& prefix, const std::string& default_model) {
  // Deformability method (docs/physics.md §1.3); the generic defaults are the paper's calibrated stiffness (Table 3, Q11).
  MaterialPair generic;
  generic.emod = 700e6;
  generic.kratio = 5.0;
  return read_material_pair(cfg, prefix, default_model, generic);
}

MaterialPair read_material_pair(ConfigReader& cfg, const std::string& prefix, const std::string& default_model,
                                const MaterialPair& base) {
  MaterialPair m = base;
  const std::string model =
      cfg.string(prefix + ".model", base.rolling_friction > 0.0 ? "rrlinear" : default_model, {"linear", "rrlinear"});
  const bool direct = cfg.has(prefix + ".kn") || cfg.has(prefix + ".ks");
  const bool deformability = cfg.has(prefix + ".emod") || cfg.has(prefix + ".kratio");
  if (direct && deformability)
    throw InputError(cfg.source() + ": [" + prefix + "]: give either kn and ks (N/m) or emod (Pa) and kratio, not both");
  const bool base_deformability = base.emod > 0.0;
  // A stiffness form the base does not have needs both of its values; the base's form keeps its values as defaults.
  const bool fixed = direct || (!deformability && !base_deformability);
  if (fixed) {
    m.emod = 0.0;
    m.kn = base_deformability ? cfg.required_number(prefix + ".kn", Range::positive(), "N/m")
                              : cfg.number(prefix + ".kn", base.kn, Range::positive(), "N/m");
    m.ks = base_deformability ? cfg.required_number(prefix + ".ks", Range::non_negative(), "N/m")
                              : cfg.number(prefix + ".ks", base.ks, Range::non_negative(), "N/m");
  } else {
    m.kn = m.ks = 0.0;
    m.emod = base_deformability ? cfg.number(prefix + ".emod", base.emod, Range::positive(), "Pa")
                                : cfg.required_number(prefix + ".emod", Range::positive(), "Pa");
    m.kratio = base_deformability ? cfg.number(prefix + ".kratio", base.kratio, Range::positive(), "-")
                                  : cfg.required_number(prefix + ".kratio", Range::positive(), "-");
  }
  m.friction = cfg.number(prefix + ".friction", base.friction, Range::non_negative(), "-");
  m.rolling_friction =
      model == "rrlinear" ? cfg.number(prefix + ".rolling_friction", base.rolling_friction, Range::non_negative(), "-") : 0.0;
  m.normal_damping_ratio = cfg.number(prefix + ".normal_damping_ratio", base.normal_damping_ratio, Range::non_negative(), "-");
  m.shear_damping_ratio = cfg.number(prefix + ".shear_damping_ratio", base.shear_damping_ratio, Range::non_negative(), "-");
  m.dashpot_mode = static_cast<int>(cfg.integer(prefix + ".dashpot_mode", base.dashpot_mode, 0, 3));
  return m;
}

SimulationSettings read_simulation_settings(ConfigReader& cfg, double typical_radius) {
  SimulationSettings s;
  const std::string mode = cfg.string("timestep.mode", "auto", {"auto", "fixed"});
  s.auto_timestep = mode == "auto";
  if (s.auto_timestep) {
    s.safety_factor = cfg.number("timestep.safety_factor", 0.8, Range{0.0, 1.0, false, true}, "-");
    s.timestep = 0.0;
  } else {
    s.timestep = cfg.required_number("timestep.value", Range::positive(), "s");
    s.safety_factor = cfg.number("timestep.safety_factor", 0.8, Range{0.0, 1.0, false, true}, "-");
  }
  s.timestep_interval = static_cast<std::uint32_t>(cfg.integer("timestep.update_interval", 100, 1, 1000000));
  s.density_scaling = cfg.boolean("timestep.density_scaling", false);
  if (s.density_scaling && s.auto_timestep)
    throw InputError(cfg.source() + ": key 'timestep.density_scaling': needs timestep.mode = \"fixed\" (the scaled masses follow the given timestep)");
  s.local_damping = cfg.number("damping.local", 0.7, Range::half_open(0.0, 1.0), "-");
  s.damping_predictor = cfg.string("damping.velocity", "half_step", {"half_step", "predictor"}) == "predictor";
  const auto g = cfg.vector3("simulation.gravity", {0.0, 0.0, 0.0}, "m/s^2");
  s.gravity = {g[0], g[1], g[2]};
  s.skin = cfg.number("neighbor.skin", 0.1 * typical_radius, Range::positive(), "m");
  s.reorder_interval = static_cast<std::uint32_t>(cfg.integer("neighbor.reorder_interval", 8, 0, 1000000));
  return s;
}

}  // namespace grainlab
