#pragma once
// Contact property tables for tests.
#include "runtime/simulation.hpp"

namespace grainlab::testing {

/// One ball material and one wall material with fixed stiffnesses kn, ks (N/m), friction μ and rolling
/// friction μr; ball–ball and ball–wall contacts get the same pair.
inline MaterialTable fixed_stiffness_materials(double kn, double ks, double friction, double rolling_friction) {
  MaterialPair m;
  m.kn = kn;
  m.ks = ks;
  m.friction = friction;
  m.rolling_friction = rolling_friction;
  MaterialTable t;
  t.ball_ball = {m};
  t.ball_wall = {m};
  return t;
}

}  // namespace grainlab::testing
