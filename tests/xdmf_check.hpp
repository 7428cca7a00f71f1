#pragma once
// An XDMF file against the HDF5 file it names: every DataItem "results.h5:/path" must exist with the dimensions
// the DataItem states (N, or N C). Returns the number of DataItems checked.
#include <string>

#include <catch2/catch.hpp>

#include "runtime/output/hdf5.hpp"
#include "tests/test_files.hpp"

namespace grainlab::testing {

inline std::size_t check_xdmf_against_h5(const std::string& xmf_path, const hdf5::File& h5, const std::string& h5_name) {
  const std::string xmf = read_text(xmf_path);
  const std::string prefix = h5_name + ":/";
  std::size_t items = 0;
  for (std::size_t at = xmf.find("<DataItem"); at != std::string::npos; at = xmf.find("<DataItem", at + 1), ++items) {
    const std::size_t open = xmf.find('>', at) + 1, close = xmf.find("</DataItem>", open);
    const std::string ref = xmf.substr(open, close - open), tag = xmf.substr(at, open - at);
    REQUIRE(ref.rfind(prefix, 0) == 0);
    const std::size_t d = tag.find("Dimensions=\"") + 12;
    const std::string dims = tag.substr(d, tag.find('"', d) - d);
    const auto data = h5.read<double>(ref.substr(prefix.size()));
    INFO(xmf_path << ": " << ref << " Dimensions " << dims);
    CHECK(dims == (data.cols() > 1 ? std::to_string(data.rows()) + " " + std::to_string(data.cols())
                                   : std::to_string(data.values.size())));
  }
  return items;
}

}  // namespace grainlab::testing
