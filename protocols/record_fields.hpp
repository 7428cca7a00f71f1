#pragma once
/// @file record_fields.hpp
/// @brief A protocol's record columns (a list of fields with `name`, `unit` and `value(record)`) turned into
/// the series header and rows that series.tsv, curves.csv and results.h5 share, so every output of one run
/// carries the same columns in the same order.
#include <string>
#include <vector>

#include "protocols/record_column.hpp"
#include "runtime/output/hdf5.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

/// The columns (name, SI unit) of a field list.
template <class Field>
std::vector<SeriesColumn> field_columns(const std::vector<Field>& fields) {
  std::vector<SeriesColumn> columns;
  columns.reserve(fields.size());
  for (const Field& f : fields) columns.push_back({f.name, f.unit});
  return columns;
}

/// One record as a row, in field order.
template <class Field, class Record>
std::vector<double> field_row(const Record& record, const std::vector<Field>& fields) {
  std::vector<double> row;
  row.reserve(fields.size());
  for (const Field& f : fields) row.push_back(f.value(record));
  return row;
}

/// All records as one row-major block (rows = records, cols = fields), as HDF5 tables take them.
template <class Field, class Record>
std::vector<double> field_block(const std::vector<Record>& records, const std::vector<Field>& fields) {
  std::vector<double> block;
  block.reserve(records.size() * fields.size());
  for (const Record& r : records)
    for (const Field& f : fields) block.push_back(f.value(r));
  return block;
}

/// A protocol run's results.h5, pending until the caller's commit() (a kill while writing leaves no partial
/// file): the provenance attributes, the run's manifest and the record series (`/series`, one row per record).
template <class Field, class Record>
hdf5::File create_results_file(const std::string& dir, const std::string& protocol, const std::string& manifest_json,
                               const std::vector<Field>& fields, const std::vector<Record>& records,
                               const std::string& units = "SI",
                               const std::string& sign_convention = hdf5::kCompressionPositive) {
  hdf5::File f = hdf5::File::create_pending(dir + "/results.h5");
  hdf5::set_provenance(f, protocol, units, sign_convention);
  f.set_attribute("manifest", manifest_json);
  hdf5::create_series_table(f, "series", field_columns(fields)).append_rows(field_block(records, fields));
  return f;
}

}  // namespace grainlab
