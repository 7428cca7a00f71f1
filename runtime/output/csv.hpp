#pragma once
/// @file csv.hpp
/// @brief Comma-separated copy of a curve for spreadsheets (series.tsv stays the whitespace-separated
/// original that GrainLearning and numpy read).
#include <string>
#include <vector>

#include "runtime/run_directory.hpp"

namespace grainlab {

/// Header `name [unit]` per column (quoted where needed), then one line per row with doubles to 17 significant
/// digits; NaN is an empty field. Written atomically. Throws std::invalid_argument for a row of the wrong length.
void write_csv(const std::string& path, const std::vector<SeriesColumn>& columns,
               const std::vector<std::vector<double>>& rows);

}  // namespace grainlab
