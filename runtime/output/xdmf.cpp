#include "runtime/output/xdmf.hpp"

#include <sstream>
#include <stdexcept>

#include "runtime/run_directory.hpp"

namespace grainlab::xdmf {

namespace {
std::string data_item(const std::string& h5, const std::string& group, const std::string& name, std::size_t n, int c) {
  std::ostringstream s;
  s << "<DataItem Dimensions=\"" << n;
  if (c > 1) s << " " << c;
  s << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5 << ":" << group << "/" << name << "</DataItem>";
  return s.str();
}
}  // namespace

void write_particles_xdmf(const std::string& path, const std::string& h5_file, const std::vector<Frame>& frames) {
  std::ostringstream s;
  s.precision(17);
  s << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n  <Domain>\n"
    << "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const Frame& f : frames) {
    s << "      <Grid Name=\"" << f.group << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << f.time << "\"/>\n"
      << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << f.particles << "\" NodesPerElement=\"1\"/>\n"
      << "        <Geometry GeometryType=\"XYZ\">\n          " << data_item(h5_file, f.group, "position", f.particles, 3)
      << "\n        </Geometry>\n";
    for (const Attribute& a : f.attributes) {
      if (a.components != 1 && a.components != 3)
        throw std::invalid_argument("write_particles_xdmf: " + path + ": attribute '" + a.name + "' has " +
                                    std::to_string(a.components) + " components (1 or 3)");
      s << "        <Attribute Name=\"" << a.name << "\" AttributeType=\"" << (a.components == 1 ? "Scalar" : "Vector")
        << "\" Center=\"Node\">\n          " << data_item(h5_file, f.group, a.dataset, f.particles, a.components)
        << "\n        </Attribute>\n";
    }
    s << "      </Grid>\n";
  }
  s << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  write_file_atomically(path, s.str());
}

}  // namespace grainlab::xdmf
