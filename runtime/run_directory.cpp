#include "runtime/run_directory.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "runtime/errors.hpp"

namespace grainlab {

namespace {
std::string json_escape(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\t': o += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          o += buf;
        } else {
          o += c;
        }
    }
  }
  return o + "\"";
}
}  // namespace

JsonObject& JsonObject::raw(const std::string& key, std::string json) {
  for (auto& f : fields_)
    if (f.first == key) { f.second = std::move(json); return *this; }
  fields_.emplace_back(key, std::move(json));
  return *this;
}

JsonObject& JsonObject::set(const std::string& key, const std::string& value) { return raw(key, json_escape(value)); }
JsonObject& JsonObject::set(const std::string& key, double value) {
  if (!std::isfinite(value)) return raw(key, "null");
  std::ostringstream s;
  s.precision(17);
  s << value;
  return raw(key, s.str());
}
JsonObject& JsonObject::set(const std::string& key, std::int64_t value) { return raw(key, std::to_string(value)); }
JsonObject& JsonObject::set(const std::string& key, bool value) { return raw(key, value ? "true" : "false"); }

std::string JsonObject::str() const {
  std::string o = "{\n";
  for (std::size_t i = 0; i < fields_.size(); ++i)
    o += "  " + json_escape(fields_[i].first) + ": " + fields_[i].second + (i + 1 < fields_.size() ? ",\n" : "\n");
  return o + "}\n";
}

std::string series_header(const std::vector<SeriesColumn>& columns) {
  std::string s = "#";
  for (const auto& c : columns) s += ' ' + c.name;
  s += "\n# units:";
  for (const auto& c : columns) s += ' ' + c.unit;
  return s + "\n";
}

std::string series_row(const std::vector<double>& values) {
  std::ostringstream row;
  row.precision(10);
  for (std::size_t i = 0; i < values.size(); ++i) row << (i ? " " : "") << values[i];
  row << "\n";
  return row.str();
}

void write_series_table(const std::string& path, const std::vector<SeriesColumn>& columns,
                        const std::vector<std::vector<double>>& rows) {
  std::string text = series_header(columns);
  for (const auto& r : rows) {
    if (r.size() != columns.size()) throw std::logic_error("write_series_table: a row has the wrong number of columns");
    text += series_row(r);
  }
  write_file_atomically(path, text);
}

SeriesWriter::SeriesWriter(const std::string& path, std::vector<SeriesColumn> columns)
    : path_(path), out_(path, std::ios::trunc), columns_(columns.size()) {
  if (!out_) throw std::runtime_error(path + ": cannot write");
  const std::string header = series_header(columns);
  out_ << header;
  flush_checked(header.size());
}

SeriesWriter::SeriesWriter(const std::string& path, std::size_t columns)
    : path_(path), out_(path, std::ios::app), columns_(columns) {
  if (!out_) throw std::runtime_error(path + ": cannot append");
}

SeriesWriter SeriesWriter::append(const std::string& path, std::size_t columns) { return SeriesWriter(path, columns); }

void SeriesWriter::write_row(const std::vector<double>& values) {
  if (values.size() != columns_) throw std::logic_error("SeriesWriter: row has the wrong number of columns");
  const std::string row = series_row(values);
  out_ << row;
  flush_checked(row.size());  // a killed run keeps every completed row
}

void SeriesWriter::flush_checked(std::size_t bytes) {
  errno = 0;
  out_.flush();
  // A refused row leaves at most a partial last line: a resumed run cuts the file back to its checkpoint cursor.
  if (!out_) throw_write_error(path_, "cannot append a row", errno != 0 ? errno : EIO, bytes);
}

std::uint64_t peak_resident_bytes() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<std::uint64_t>(u.ru_maxrss) * 1024u;
}

std::string utc_timestamp() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace grainlab
