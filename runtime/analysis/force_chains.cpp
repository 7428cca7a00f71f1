#include "runtime/analysis/force_chains.hpp"

#include <string>

#include "runtime/errors.hpp"

namespace grainlab {

ForceChains force_chains(const GrainState& grains, const ContactList& contacts, ChainSelection selection) {
  ForceChains out;
  double sum = 0.0;
  for (const BallContact& c : contacts.ball_ball) {
    if (c.grain1 >= grains.size() || c.grain2 >= grains.size())
      throw InputError("force_chains: a contact names a grain outside [0, " + std::to_string(grains.size()) + ")");
    sum += c.normal_force();
    ++out.contacts;
  }
  if (out.contacts == 0) return out;
  out.mean_normal_force = sum / static_cast<double>(out.contacts);
  for (const BallContact& c : contacts.ball_ball) {
    const double fn = c.normal_force();
    if (selection == ChainSelection::above_mean && !(fn > out.mean_normal_force)) continue;
    ForceChainSegment s;
    s.grain1 = c.grain1;
    s.grain2 = c.grain2;
    s.x1 = grains.position[c.grain1];
    s.x2 = grains.position[c.grain2];
    s.point = c.point;
    s.normal = c.normal;
    s.normal_force = fn;
    s.shear_force = norm(c.shear_force());
    out.segments.push_back(s);
  }
  return out;
}

}  // namespace grainlab
