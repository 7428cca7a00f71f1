#pragma once
/// @file plan.hpp
/// @brief Sweep plans (`grainlab sweep PLAN.toml`, ecosystem.md §7): strict parsing of the `[sweep]`
/// keys, deterministic expansion of a grid, Latin hypercube, Sobol or table design into a run table, the
/// yade-batch / GrainLearning table format, and the exact `grainlab run` command of every run.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace grainlab::batch {

/// One swept parameter: a name (its column in runs.tsv) mapped onto a config key.
struct SweepParameter {
  std::string name;
  std::string key;                  ///< config key it sets through `--set key=value`
  std::vector<std::string> values;  ///< grid / oat: the values as TOML literals (oat: the base value first)
  double min = 0.0, max = 0.0;      ///< lhs / sobol: the range
  bool log_scale = false;           ///< lhs / sobol: uniform in log(value) instead of value
  bool specimen = false;            ///< sets a key of the specimen (genesis) config instead of the run's
};

/// Shared specimens: one specimen run per distinct setting of the specimen parameters.
struct SpecimenPlan {
  std::string config;    ///< genesis config (absolute path)
  std::string path_key;  ///< config key of each run that receives the specimen's run directory (+ file)
  std::string file;      ///< file inside the specimen's run directory ("" for the directory itself)
};

struct SweepPlan {
  std::string source;        ///< the plan file
  std::string name;          ///< run name prefix (default: the plan file's stem)
  std::string base_config;   ///< config of every run (absolute path)
  std::string design;        ///< "grid", "oat" (one at a time around `base`), "lhs", "sobol" or "table"
  std::string table_file;    ///< design "table": the table (absolute path)
  std::vector<SweepParameter> parameters;
  std::vector<std::string> overrides;  ///< `key=value` applied to every run (before the swept ones)
  std::int64_t samples = 0;            ///< lhs / sobol
  std::uint64_t seed = 1;              ///< lhs
  int jobs = 1;                        ///< runs at once (local pool)
  int threads = 1;                     ///< threads per run (default of the table's `!THREADS`)
  std::string out_dir;                 ///< sweep directory (absolute path)
  bool has_specimen = false;
  SpecimenPlan specimen;
  /// `sweep.specimen_cache`: every run gets `specimen.cache_dir=<out_dir>/specimens` (triaxial job: one
  /// specimen per distinct genesis fingerprint, built by the first run that needs it); the local pool runs
  /// the first run alone before the others so that a specimen common to all runs is built once.
  bool specimen_cache = false;
  /// `sweep.rebalance`: the local pool hands the CPUs that free up once no run is queued to the running run with
  /// the most time left, restarting it from its checkpoint with more threads (same results; pool.hpp).
  bool rebalance = false;
  double rebalance_min_seconds = 120.0;  ///< `sweep.rebalance_min_seconds`: no move with less time left, s
};

/// Read and validate a plan file. Every problem is an InputError naming the file and key.
SweepPlan read_sweep_plan(const std::string& path);

/// One run of the table.
struct RunSpec {
  std::string description;  ///< run name (directory name under runs/ or specimens/)
  std::int64_t key = 0;     ///< row id, 0-based
  int threads = 1;
  std::vector<std::string> values;     ///< value text per column of RunTable::columns
  std::vector<std::string> overrides;  ///< every `key=value` given to `grainlab run`
  std::string config;                  ///< config file
  std::string out_dir;                 ///< run directory
  std::int64_t specimen = -1;          ///< index into RunTable::specimens, -1 for none
};

struct RunTable {
  std::vector<std::string> columns;  ///< parameter names of the runs (specimen parameters included)
  std::vector<RunSpec> specimens;    ///< specimen runs, built before the runs that need them
  std::vector<RunSpec> runs;
};

/// Expand a plan into its run table (a pure function of the plan and, for "table", the table file).
RunTable expand_plan(const SweepPlan& plan);

// ---- designs on the unit cube

/// The first n points of the Sobol sequence in `dims` ≤ 10 dimensions (Joe & Kuo 2008 direction numbers,
/// new-joe-kuo-6.21201, unscrambled, point 0 = origin included as in scipy's `Sobol(scramble=False)`).
std::vector<std::vector<double>> sobol_points(std::size_t n, std::size_t dims);

/// Latin hypercube of n points: in each dimension exactly one point per stratum [k/n, (k+1)/n); the
/// permutation and the position in the stratum come from counter_uniform(seed, ...), so the design is a
/// function of (n, dims, seed) only.
std::vector<std::vector<double>> latin_hypercube(std::size_t n, std::size_t dims, std::uint64_t seed);

// ---- the yade-batch / GrainLearning parameter table

/// A parameter table: header line of column names, then one row per run; `#` starts a comment; a cell
/// `=` repeats the cell above (yade-batch). Columns starting with `!` are runner directives (`!THREADS`,
/// `!OMP_NUM_THREADS`: threads of that run); `description` names the run, `key` is the row id; every other
/// column is a parameter.
struct ParameterTable {
  std::vector<std::string> parameters;          ///< parameter column names, in file order
  std::vector<std::string> descriptions;        ///< per row ("" where the table has no description column)
  std::vector<std::int64_t> keys;               ///< per row (row index where the table has no key column)
  std::vector<int> threads;                     ///< per row (0 where no `!THREADS` column)
  std::vector<std::string> configs;             ///< per row: its `!CONFIG` (absolute path), "" for sweep.config
  std::vector<std::vector<std::string>> values; ///< per row, per parameter
};
ParameterTable read_parameter_table(const std::string& path);

/// Write the run table as a yade-batch / GrainLearning table (`!THREADS description key <columns…>`).
std::string format_run_table(const RunTable& table);

/// A number as the shortest TOML literal that reads back to the same double (always with '.' or 'e').
std::string toml_number(double v);

/// The argv of `grainlab run` for a run (argv[0] = `binary`).
std::vector<std::string> run_argv(const RunSpec& run, const std::string& binary);
/// The same as one POSIX shell command line (each word single-quoted where needed).
std::string shell_command(const std::vector<std::string>& argv);

/// Write runs.tsv into the sweep directory; if it is there already it must be identical (else InputError:
/// the directory holds another sweep).
void write_or_check_run_table(const SweepPlan& plan, const RunTable& table);

}  // namespace grainlab::batch
