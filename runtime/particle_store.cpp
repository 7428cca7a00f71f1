#include "runtime/particle_store.hpp"

#include "kernels/contact_stiffness.hpp"
#include "runtime/parallel.hpp"

namespace grainlab {

std::uint32_t ParticleStore::add(const Vec3& p, double r, double density, std::uint32_t mat) {
  const auto new_id = static_cast<std::uint32_t>(id.size());
  x.push_back(p.x); y.push_back(p.y); z.push_back(p.z);
  ref_x.push_back(p.x); ref_y.push_back(p.y); ref_z.push_back(p.z);
  for (auto* v : {&vx, &vy, &vz, &wx, &wy, &wz}) v->push_back(0.0);
  const double m = density * 4.0 / 3.0 * kPi * r * r * r;
  radius.push_back(r);
  mass.push_back(m);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(1.0 / (0.4 * m * r * r));
  id.push_back(new_id);
  material.push_back(mat);
  index_of_id.push_back(new_id);
  return new_id;
}

ParticleView ParticleStore::view() {
  ParticleView v;
  v.count = size();
  v.x = x.data(); v.y = y.data(); v.z = z.data();
  v.vx = vx.data(); v.vy = vy.data(); v.vz = vz.data();
  v.wx = wx.data(); v.wy = wy.data(); v.wz = wz.data();
  v.radius = radius.data(); v.mass = mass.data(); v.inv_mass = inv_mass.data(); v.inv_inertia = inv_inertia.data();
  v.id = id.data(); v.material = material.data();
  v.ref_x = ref_x.data(); v.ref_y = ref_y.data(); v.ref_z = ref_z.data();
  return v;
}

template <class T>
static void permute_array(std::vector<T>& a, const std::vector<std::uint32_t>& new_to_old, std::vector<T>& scratch) {
  scratch.resize(a.size());
  parallel_for_blocks(a.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t k = b; k < e; ++k) scratch[k] = a[new_to_old[k]];
  });
  a.swap(scratch);
}

void ParticleStore::permute(const std::vector<std::uint32_t>& new_to_old) {
  std::vector<double> scratch;
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &radius, &mass, &inv_mass, &inv_inertia, &ref_x, &ref_y, &ref_z})
    permute_array(*a, new_to_old, scratch);
  std::vector<std::uint32_t> scratch_u;
  permute_array(id, new_to_old, scratch_u);
  permute_array(material, new_to_old, scratch_u);
  for (std::uint32_t k = 0; k < size(); ++k) index_of_id[id[k]] = k;
}

void ParticleStore::set_inertial_mass(std::uint32_t i, double inertial_mass) {
  inv_mass[i] = 1.0 / inertial_mass;
  inv_inertia[i] = 1.0 / (0.4 * inertial_mass * radius[i] * radius[i]);
}

}  // namespace grainlab
