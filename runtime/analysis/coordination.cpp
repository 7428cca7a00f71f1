#include "runtime/analysis/coordination.hpp"

#include <string>

#include "runtime/errors.hpp"

namespace grainlab {

CoordinationNumbers coordination_from_counts(std::uint64_t grains, std::uint64_t ball_contact_ends,
                                             std::uint64_t wall_contacts, std::uint64_t without_contact,
                                             std::uint64_t with_one_contact) {
  CoordinationNumbers c;
  c.grains = grains;
  c.ball_contact_ends = ball_contact_ends;
  c.wall_contacts = wall_contacts;
  c.without_contact = without_contact;
  c.with_one_contact = with_one_contact;
  if (grains == 0) return c;
  const double n = static_cast<double>(grains);
  const double ends = static_cast<double>(ball_contact_ends);
  c.coordination = ends / n;
  c.coordination_with_walls = (ends + static_cast<double>(wall_contacts)) / n;
  c.contacts_per_grain = 0.5 * ends / n;
  const double mechanical = n - static_cast<double>(without_contact + with_one_contact);
  c.mechanical_coordination = mechanical > 0.0 ? (ends - static_cast<double>(with_one_contact)) / mechanical : 0.0;
  return c;
}

CoordinationNumbers coordination_numbers(std::uint32_t grain_count, const ContactList& contacts,
                                         const std::vector<char>& selected) {
  if (!selected.empty() && selected.size() != grain_count)
    throw InputError("coordination_numbers: selection has " + std::to_string(selected.size()) +
                     " entries, expected the grain count " + std::to_string(grain_count));
  const GrainContactCounts counts = grain_contact_counts(grain_count, contacts);
  std::uint64_t n = 0, ends = 0, walls = 0, n0 = 0, n1 = 0;
  for (std::uint32_t k = 0; k < grain_count; ++k) {
    if (!selected.empty() && !selected[k]) continue;
    ++n;
    ends += counts.ball[k];
    walls += counts.wall[k];
    if (counts.ball[k] == 0) ++n0;
    if (counts.ball[k] == 1) ++n1;
  }
  return coordination_from_counts(n, ends, walls, n0, n1);
}

}  // namespace grainlab
