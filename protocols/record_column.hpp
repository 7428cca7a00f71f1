#pragma once
/// @file record_column.hpp
/// @brief The one record-column type of every protocol: a column of its records (series.tsv, curves.csv and
/// results.h5 share the list, protocols/record_fields.hpp) with its name, SI unit and value.
#include <functional>

namespace grainlab {

/// A column of `Record`: a member of it (then the list also carries records through checkpoints, member by
/// member), or a value derived from it.
template <class Record>
struct RecordColumn {
  RecordColumn(const char* name, const char* unit, double Record::*member) : name(name), unit(unit), member(member) {}
  RecordColumn(const char* name, const char* unit, std::function<double(const Record&)> derived)
      : name(name), unit(unit), derived(std::move(derived)) {}
  const char* name;
  const char* unit;
  double Record::*member = nullptr;
  std::function<double(const Record&)> derived;
  double value(const Record& r) const { return member ? r.*member : derived(r); }
};

}  // namespace grainlab
