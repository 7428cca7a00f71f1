#include "protocols/results_file.hpp"

#include <filesystem>

#include "grainlab/build_info.hpp"
#include "runtime/atomic_file.hpp"
#include "runtime/output/flat_arrays.hpp"
#include "runtime/output/xdmf.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

hdf5::File create_results_file(const std::string& dir, const std::string& job, const ResultsSettings& settings) {
  hdf5::File f = hdf5::File::create_pending(dir + "/results.h5");
  hdf5::set_provenance(f, settings.protocol, "SI", kResultsSignConvention);
  f.set_attribute("schema_version", kResultsSchemaVersion);
  f.set_attribute("job", job);
  if (!settings.conventions.empty()) f.set_attribute("conventions", settings.conventions);
  f.set_attribute("created", utc_timestamp());
  if (settings.seed) f.set_attribute("seed", *settings.seed);
  const std::string config = dir + "/config.resolved.toml";  // written by the driver before any work
  f.set_attribute("config", read_whole_file(config, "the resolved configuration for results.h5", FileOrigin::own));
  return f;
}

void write_results_series(hdf5::Group& root, const std::string& series_tsv) {
  const NumericTable t = read_numeric_table(series_tsv);
  std::vector<SeriesColumn> columns;
  for (std::size_t k = 0; k < t.names.size(); ++k)
    columns.push_back({t.names[k], k < t.units.size() ? t.units[k] : ""});
  const std::size_t rows = t.names.empty() ? 0 : t.columns.at(t.names.front()).size();
  std::vector<double> block;
  block.reserve(rows * t.names.size());
  for (std::size_t r = 0; r < rows; ++r)
    for (const std::string& name : t.names) block.push_back(t.columns.at(name)[r]);
  hdf5::create_series_table(root, "series", columns).append_rows(block);
}

void publish_results_file(hdf5::File& file, const std::string& manifest_json) {
  file.set_attribute("manifest", manifest_json);
  file.commit();
}

void write_particle_set(hdf5::Group& group, const Simulation& sim) {
  const ParticleStore& p = sim.particles();
  const std::size_t n = p.size();
  group.set_attribute("step", static_cast<std::int64_t>(sim.step_count()));
  group.set_attribute("time", sim.time());
  const std::vector<std::int64_t> id(p.id.begin(), p.id.end());
  group.write("id", id).set_attribute("unit", "-");
  group.write("position", interleave(p.x, p.y, p.z), n, 3).set_attribute("unit", "m");
  group.write("velocity", interleave(p.vx, p.vy, p.vz), n, 3).set_attribute("unit", "m/s");
  group.write("radius", p.radius).set_attribute("unit", "m");
  group.write("mass", p.mass).set_attribute("unit", "kg");
}

void write_contact_set(hdf5::Group& group, const ContactList& contacts) {
  const std::size_t c = contacts.ball_ball.size();
  std::vector<std::int64_t> ids(2 * c);
  std::vector<Vec3> point(c), normal(c), force(c);
  std::vector<double> overlap(c);
  for (std::size_t k = 0; k < c; ++k) {
    const BallContact& b = contacts.ball_ball[k];
    ids[2 * k] = b.grain1, ids[2 * k + 1] = b.grain2;
    point[k] = b.point, normal[k] = b.normal, force[k] = b.force, overlap[k] = b.overlap;
  }
  group.write("ids", ids, c, 2).set_attribute("unit", "- (stable particle ids)");
  group.write("point", flatten(point), c, 3).set_attribute("unit", "m");
  group.write("normal", flatten(normal), c, 3).set_attribute("unit", "- (unit, from grain 1 to grain 2)");
  group.write("force", flatten(force), c, 3).set_attribute("unit", "N (on grain 2)");
  group.write("overlap", overlap).set_attribute("unit", "m");
}

void write_final_state(hdf5::Group& root, const std::string& dir, const Simulation& sim) {
  {
    hdf5::Group p = root.group("final/particles");
    write_particle_set(p, sim);
    hdf5::Group c = root.group("final/contacts");
    write_contact_set(c, contact_list(sim));
  }
  xdmf::write_particles_xdmf(dir + "/results.xmf", "results.h5",
                             {{sim.time(),
                               "/final/particles",
                               sim.particles().size(),
                               {{"radius", "radius", 1}, {"velocity", "velocity", 3}, {"mass", "mass", 1}}}});
}

std::vector<vtk::PvdEntry> vtk_frame_entries(const std::string& stem, double time) {
  return {{time, "vtk/particles_" + stem + ".vtp", 0}, {time, "vtk/contacts_" + stem + ".vtp", 1}};
}

std::vector<vtk::PvdEntry> write_vtk_frame(const std::string& dir, const std::string& stem, const Simulation& sim) {
  std::filesystem::create_directories(dir + "/vtk");
  const std::vector<vtk::PvdEntry> entries = vtk_frame_entries(stem, sim.time());
  vtk::write_particles_vtp(dir + "/" + entries[0].file, sim.particles());
  vtk::write_contacts_vtp(dir + "/" + entries[1].file, vtk::ball_contact_segments(grain_state(sim), contact_list(sim)));
  return entries;
}

}  // namespace grainlab
