#pragma once
/// @file run_directory.hpp
/// @brief The run-directory contract: atomically replaced manifest.json, resolved config, and a
/// whitespace-separated series.tsv whose `#` header names columns and SI units (flushed per row).
#include <cstdint>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "runtime/atomic_file.hpp"  // write_file_atomically, the one way every file is replaced

namespace grainlab {

/// Flat JSON object built key by key (numbers, strings, booleans), kept in insertion order.
class JsonObject {
 public:
  JsonObject& set(const std::string& key, const std::string& value);
  JsonObject& set(const std::string& key, const char* value) { return set(key, std::string(value)); }
  JsonObject& set(const std::string& key, double value);
  JsonObject& set(const std::string& key, std::int64_t value);
  JsonObject& set(const std::string& key, std::uint64_t value) { return set(key, static_cast<std::int64_t>(value)); }
  JsonObject& set(const std::string& key, int value) { return set(key, static_cast<std::int64_t>(value)); }
  JsonObject& set(const std::string& key, bool value);
  std::string str() const;

 private:
  JsonObject& raw(const std::string& key, std::string json);
  std::vector<std::pair<std::string, std::string>> fields_;
};

/// One series column: name and SI unit ("-" for dimensionless).
struct SeriesColumn {
  std::string name;
  std::string unit;
};

/// The two header lines of a series file: `# name name ...` and `# units: ...`.
std::string series_header(const std::vector<SeriesColumn>& columns);
/// One row of a series file (10 significant digits, space separated, newline).
std::string series_row(const std::vector<double>& values);
/// A series table written whole (header and rows) by write_file_atomically: for tables rewritten at once.
void write_series_table(const std::string& path, const std::vector<SeriesColumn>& columns,
                        const std::vector<std::vector<double>>& rows);

/// Time series file: `# name name ...` then `# units: ...`, then one row per record.
class SeriesWriter {
 public:
  /// A new file with its two header lines.
  SeriesWriter(const std::string& path, std::vector<SeriesColumn> columns);
  /// Append rows to an existing file of `columns` columns (a resumed run; the header is already there).
  static SeriesWriter append(const std::string& path, std::size_t columns);
  /// Append one row and flush it; a refused write throws (DiskFullError for a full disk) naming the file.
  void write_row(const std::vector<double>& values);

 private:
  SeriesWriter(const std::string& path, std::size_t columns);
  void flush_checked(std::size_t bytes);
  std::string path_;
  std::ofstream out_;
  std::size_t columns_;
};

/// Peak resident set size of this process, bytes.
std::uint64_t peak_resident_bytes();

/// Current UTC time as ISO 8601.
std::string utc_timestamp();

}  // namespace grainlab
