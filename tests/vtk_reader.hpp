#pragma once
// A minimal VTK XML PolyData reader for the tests, written from the file format (not from our writer): the
// Piece's counts, and each DataArray (ascii, or appended raw with the UInt64 header and zlib blocks of
// vtkZLibDataCompressor) as doubles. Anything it does not understand fails the test.
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

namespace grainlab::testing {

struct VtpArray {
  std::string type;
  int components = 1;
  std::vector<double> values;
};

struct VtpFile {
  std::map<std::string, std::size_t> piece;  ///< NumberOfPoints, NumberOfVerts, … of the one Piece
  std::map<std::string, VtpArray> arrays;     ///< by Name
  bool compressed = false;
};

inline std::string xml_attr(const std::string& tag, const std::string& name) {
  const std::string key = " " + name + "=\"";
  const std::size_t at = tag.find(key);
  if (at == std::string::npos) return "";
  return tag.substr(at + key.size(), tag.find('"', at + key.size()) - at - key.size());
}

template <class T>
void append_as_double(std::vector<double>& out, const std::string& bytes) {
  REQUIRE(bytes.size() % sizeof(T) == 0);
  for (std::size_t i = 0; i < bytes.size(); i += sizeof(T)) {
    T v;
    std::memcpy(&v, bytes.data() + i, sizeof(T));
    out.push_back(static_cast<double>(v));
  }
}

/// The decompressed bytes of an appended array at `offset` (past the '_' marker).
inline std::string appended_bytes(const std::string& data, std::size_t offset, bool compressed) {
  const auto u64 = [&](std::size_t at) {
    REQUIRE(at + 8 <= data.size());
    std::uint64_t v;
    std::memcpy(&v, data.data() + at, 8);
    return v;
  };
  if (!compressed) {
    const std::uint64_t n = u64(offset);
    REQUIRE(offset + 8 + n <= data.size());
    return data.substr(offset + 8, n);
  }
  const std::uint64_t blocks = u64(offset), block = u64(offset + 8), last = u64(offset + 16);
  std::size_t at = offset + 24 + 8 * blocks;
  std::string out;
  for (std::uint64_t b = 0; b < blocks; ++b) {
    const std::uint64_t csize = u64(offset + 24 + 8 * b);
    const std::uint64_t usize = (b + 1 == blocks && last != 0) ? last : block;
    std::string raw(usize, '\0');
    uLongf got = static_cast<uLongf>(usize);
    REQUIRE(at + csize <= data.size());
    REQUIRE(uncompress(reinterpret_cast<Bytef*>(raw.data()), &got, reinterpret_cast<const Bytef*>(data.data() + at),
                       static_cast<uLong>(csize)) == Z_OK);
    REQUIRE(got == usize);
    out += raw;
    at += csize;
  }
  return out;
}

inline VtpFile read_vtp(const std::string& text) {
  VtpFile f;
  const std::size_t vtk = text.find("<VTKFile");
  REQUIRE(vtk != std::string::npos);
  const std::string root = text.substr(vtk, text.find('>', vtk) - vtk);
  REQUIRE(xml_attr(root, "type") == "PolyData");
  REQUIRE(xml_attr(root, "byte_order") == "LittleEndian");
  f.compressed = xml_attr(root, "compressor") == "vtkZLibDataCompressor";
  if (!f.compressed) REQUIRE(xml_attr(root, "compressor").empty());
  const std::size_t appended_tag = text.find("<AppendedData");
  std::string appended;
  if (appended_tag != std::string::npos) {
    REQUIRE(xml_attr(text.substr(appended_tag, text.find('>', appended_tag) - appended_tag), "encoding") == "raw");
    const std::size_t start = text.find('_', appended_tag) + 1;
    appended = text.substr(start, text.rfind("</AppendedData>") - start);
  }
  const std::size_t piece = text.find("<Piece");
  REQUIRE(piece != std::string::npos);
  const std::string ptag = text.substr(piece, text.find('>', piece) - piece);
  for (const char* k : {"NumberOfPoints", "NumberOfVerts", "NumberOfLines", "NumberOfStrips", "NumberOfPolys"})
    f.piece[k] = std::stoul(xml_attr(ptag, k));
  const std::size_t xml_end = appended_tag == std::string::npos ? text.size() : appended_tag;
  for (std::size_t at = text.find("<DataArray"); at < xml_end; at = text.find("<DataArray", at + 1)) {
    const std::string tag = text.substr(at, text.find('>', at) - at);
    VtpArray a;
    a.type = xml_attr(tag, "type");
    const std::string comps = xml_attr(tag, "NumberOfComponents");
    a.components = comps.empty() ? 1 : std::stoi(comps);
    const std::string format = xml_attr(tag, "format");
    if (format == "ascii") {
      const std::size_t begin = text.find('>', at) + 1, end = text.find("</DataArray>", begin);
      std::istringstream in(text.substr(begin, end - begin));
      for (double x; in >> x;) a.values.push_back(x);
    } else {
      REQUIRE(format == "appended");
      const std::string bytes = appended_bytes(appended, std::stoul(xml_attr(tag, "offset")), f.compressed);
      if (a.type == "Float64") append_as_double<double>(a.values, bytes);
      else if (a.type == "Int64") append_as_double<std::int64_t>(a.values, bytes);
      else if (a.type == "UInt32") append_as_double<std::uint32_t>(a.values, bytes);
      else FAIL("DataArray type " << a.type << " not read by the test reader");
    }
    f.arrays[xml_attr(tag, "Name")] = a;
  }
  return f;
}

}  // namespace grainlab::testing
