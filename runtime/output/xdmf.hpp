#pragma once
/// @file xdmf.hpp
/// @brief XDMF 3 descriptions of the particle sets stored in results.h5, so ParaView and VisIt open the HDF5
/// file itself (File → Open the .xmf, "Xdmf3 Reader"): a temporal collection of Polyvertex grids whose geometry
/// and attributes are HDF5 datasets referenced by path. Nothing is copied; the .xmf is a few kB.
#include <cstddef>
#include <string>
#include <vector>

namespace grainlab::xdmf {

/// One dataset of a frame shown as a point attribute: `components` 1 (scalar) or 3 (vector).
struct Attribute {
  std::string name;     ///< name shown in ParaView
  std::string dataset;  ///< dataset name inside the frame's group
  int components = 1;
};

/// One time of the collection: a group of the HDF5 file holding `position` (N × 3, m) and the attributes (N or N × 3).
struct Frame {
  double time = 0.0;  ///< s
  std::string group;  ///< e.g. "/final/particles"
  std::size_t particles = 0;
  std::vector<Attribute> attributes;
};

/// Write `path` referencing `h5_file` (relative to the .xmf's folder). Atomic like every replaced file.
/// Throws std::invalid_argument for an attribute with components other than 1 or 3.
void write_particles_xdmf(const std::string& path, const std::string& h5_file, const std::vector<Frame>& frames);

}  // namespace grainlab::xdmf
