#pragma once
/// @file collect.hpp
/// @brief `grainlab collect DIR`: one row per run of a sweep (parameters, status, every numeric top-level
/// manifest key) as a typed table, written as TSV; GrainLearning `<description>_sim.txt` / `_param.txt`.
#include <map>
#include <string>
#include <vector>

namespace grainlab::batch {

/// The top-level scalars of a JSON object (nested objects and arrays are skipped); booleans become 0/1.
struct FlatJson {
  std::map<std::string, double> numbers;
  std::map<std::string, std::string> strings;
  std::vector<std::string> number_order;  ///< number keys in file order
};
FlatJson parse_flat_json(const std::string& text, const std::string& name);
FlatJson read_flat_json_file(const std::string& path);

/// A column-typed table: text columns (description, status, …) and numeric ones (NaN where missing).
struct CollectTable {
  struct Column {
    std::string name;
    bool numeric = true;
    std::vector<double> numbers;     ///< numeric columns
    std::vector<std::string> texts;  ///< text columns
  };
  std::vector<Column> columns;
  std::size_t rows = 0;
  std::size_t pending = 0;  ///< rows of runs not started, running or interrupted (their metrics are NaN)
  const Column* find(const std::string& name) const;
};

/// True for a run status that is not final: "not_started", "running", "interrupted" (a rerun resumes it).
bool run_pending(const std::string& status);

/// Gather a sweep directory (runs.tsv + runs/<description>/manifest.json): one row per line of runs.tsv, in
/// its order; columns description, key, status ("not_started" without a manifest), the parameters, then
/// every numeric manifest key in order of first appearance. Only runs that have ended (finished, failed,
/// incomplete) give numbers: a pending run (run_pending; e.g. collect during a sweep) keeps its row and status
/// with NaN metrics, so no partial result is ever listed; `pending` counts them. InputError if DIR has no
/// runs.tsv.
CollectTable collect_sweep(const std::string& sweep_dir);

/// The same table as HDF5 (written to a temporary file, then renamed): dataset `/table` (float64, rows ×
/// numeric columns, NaN where missing) with the string-array attribute `columns` (its column names); every
/// numeric column also as the 1-D dataset `/columns/<name>` ('/' in a name becomes '_'); every text column
/// (description, status, …) as a string-array attribute `<name>` of `/table`, their names in its attribute
/// `text_columns`; root attribute `rows`.
void write_collect_hdf5(const CollectTable& table, const std::string& path);

/// Tab-separated, one header line of column names, numbers as the shortest text that reads back exactly ("nan" for missing).
std::string format_collect_tsv(const CollectTable& table);

/// For each run whose series.tsv exists: `<out_dir>/<description>_sim.txt` (`# c1 c2 …` header, then the
/// chosen series columns) and `<description>_param.txt` (`# p1 p2 …` then the run's parameter values), as
/// GrainLearning's IODynamicSystem reads them. Returns the number of runs written; InputError names a
/// series file that lacks a requested column.
std::size_t write_grainlearning_files(const std::string& sweep_dir, const std::vector<std::string>& columns,
                                      const std::string& out_dir);

/// A series.tsv (`# name …` header line, `# units:` line, rows) as named columns.
std::map<std::string, std::vector<double>> read_series_file(const std::string& path);

}  // namespace grainlab::batch
