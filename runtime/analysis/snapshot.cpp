#include "runtime/analysis/snapshot.hpp"

#include <algorithm>
#include <string>
#include <tuple>

#include "runtime/errors.hpp"
#include "runtime/simulation.hpp"

namespace grainlab {

GrainState grain_state(const Simulation& sim) {
  const ParticleStore& ps = sim.particles();
  const std::uint32_t n = ps.size();
  GrainState g;
  g.position.resize(n);
  g.velocity.resize(n);
  g.radius.resize(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t k = ps.id[i];
    g.position[k] = {ps.x[i], ps.y[i], ps.z[i]};
    g.velocity[k] = {ps.vx[i], ps.vy[i], ps.vz[i]};
    g.radius[k] = ps.radius[i];
  }
  return g;
}

namespace {

void append_wall_contacts(const WallListView& list, const WallResultView& r, std::uint32_t count,
                          const std::uint32_t* id, bool mesh, std::vector<WallContact>& out) {
  for (std::uint32_t c = 0; c < count; ++c) {
    if (r.overlap[c] < 0.0) continue;
    WallContact w;
    w.grain = id[list.ball[c]];
    w.wall = list.wall[c];
    w.mesh = mesh;
    w.point = column3(r.contact_point, c);
    w.force = column3(r.force_on_wall, c);
    w.overlap = r.overlap[c];
    out.push_back(w);
  }
}

}  // namespace

ContactList contact_list(const Simulation& sim) {
  const ParticleStore& ps = sim.particles();
  const BallBallContacts& bc = sim.ball_contacts();
  ContactList out;
  sim.require_contact_records("contact_list");
  if (bc.overlap.size() == bc.size()) {
    for (std::uint32_t c = 0; c < bc.size(); ++c) {
      if (!bc.active(c)) continue;
      const std::uint32_t i = bc.owner[c], j = bc.partner[c];
      const Vec3 xi{ps.x[i], ps.y[i], ps.z[i]}, xj{ps.x[j], ps.y[j], ps.z[j]};
      const Vec3 d = xj - xi;
      const double dist = norm(d);
      BallContact b;
      b.grain1 = ps.id[i];
      b.grain2 = ps.id[j];
      b.normal = dist > 0.0 ? (1.0 / dist) * d : Vec3{0.0, 0.0, 1.0};  // as the force pass
      b.overlap = bc.overlap[c];
      b.point = xi + (ps.radius[i] - 0.5 * b.overlap) * b.normal;
      b.force = bc.force_on_partner(c);
      out.ball_ball.push_back(b);
    }
  }
  const BallWallContacts& wc = sim.wall_contacts();
  if (wc.result.column[9].size() == wc.size())
    append_wall_contacts(wc.view(), wc.results(), wc.size(), ps.id.data(), false, out.ball_wall);
  const BallMeshContacts& mc = sim.mesh_contacts();
  if (mc.result.column[9].size() == mc.size())
    append_wall_contacts(mc.view(), mc.results(), mc.size(), ps.id.data(), true, out.ball_wall);
  std::sort(out.ball_ball.begin(), out.ball_ball.end(), [](const BallContact& a, const BallContact& b) {
    return std::tie(a.grain1, a.grain2) < std::tie(b.grain1, b.grain2);
  });
  std::sort(out.ball_wall.begin(), out.ball_wall.end(), [](const WallContact& a, const WallContact& b) {
    return std::tie(a.grain, a.mesh, a.wall) < std::tie(b.grain, b.mesh, b.wall);
  });
  return out;
}

GrainContactCounts grain_contact_counts(std::uint32_t grain_count, const ContactList& contacts) {
  GrainContactCounts n;
  n.ball.assign(grain_count, 0);
  n.wall.assign(grain_count, 0);
  const auto check = [&](std::uint32_t g) {
    if (g >= grain_count)
      throw InputError("contact list names grain " + std::to_string(g) + ", allowed range [0, " +
                       std::to_string(grain_count) + ")");
  };
  for (const BallContact& c : contacts.ball_ball) {
    check(c.grain1);
    check(c.grain2);
    ++n.ball[c.grain1];
    ++n.ball[c.grain2];
  }
  for (const WallContact& c : contacts.ball_wall) {
    check(c.grain);
    ++n.wall[c.grain];
  }
  return n;
}

}  // namespace grainlab
