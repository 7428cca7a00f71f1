#include "runtime/output/csv.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace grainlab {

namespace {
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}
}  // namespace

void write_csv(const std::string& path, const std::vector<SeriesColumn>& columns,
               const std::vector<std::vector<double>>& rows) {
  std::string out;
  for (std::size_t c = 0; c < columns.size(); ++c)
    out += (c ? "," : "") + csv_field(columns[c].name + (columns[c].unit.empty() ? "" : " [" + columns[c].unit + "]"));
  out += '\n';
  char buf[32];
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (rows[r].size() != columns.size())
      throw std::invalid_argument("write_csv: " + path + ": row " + std::to_string(r) + " has " +
                                  std::to_string(rows[r].size()) + " values for " + std::to_string(columns.size()) +
                                  " columns");
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      if (c) out += ',';
      if (std::isnan(rows[r][c])) continue;
      std::snprintf(buf, sizeof buf, "%.17g", rows[r][c]);
      out += buf;
    }
    out += '\n';
  }
  write_file_atomically(path, out);
}

}  // namespace grainlab
