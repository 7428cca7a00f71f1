#include "runtime/batch/plan.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include <toml++/toml.h>

#include "runtime/atomic_file.hpp"
#include "runtime/config.hpp"
#include "runtime/errors.hpp"
#include "runtime/grain_size.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab::batch {

namespace fs = std::filesystem;

namespace {

// counter_uniform purposes of the Latin hypercube (far from runtime/grain_size.hpp's small enum values).
constexpr std::uint64_t kPurposeLhsPermutation = 0x4c48530001ULL;
constexpr std::uint64_t kPurposeLhsOffset = 0x4c48530002ULL;

std::string absolute_from(const std::string& base_dir, const std::string& p) {
  fs::path path(p);
  if (path.is_relative() && !base_dir.empty()) path = fs::path(base_dir) / path;
  return fs::absolute(path).lexically_normal().string();
}

bool safe_name(const std::string& s) {
  if (s.empty() || s == "." || s == "..") return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.' || c == '+';
  });
}

bool safe_cell(const std::string& s) {
  return !s.empty() && s.find_first_of(" \t\r\n") == std::string::npos;
}

std::string zero_padded(std::int64_t k, std::size_t count) {
  std::size_t width = 1;
  for (std::size_t c = count; c >= 10; c /= 10) ++width;
  std::string s = std::to_string(k);
  return std::string(width > s.size() ? width - s.size() : 0, '0') + s;
}

/// TOML literal of a value node of the plan (numbers keep integer vs float).
std::string literal(const toml::node& n) {
  if (auto i = n.value_exact<std::int64_t>()) return std::to_string(*i);
  if (auto d = n.value_exact<double>()) return toml_number(*d);
  return "";
}

}  // namespace

std::string toml_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".en") == std::string::npos) s += ".0";
  return s;
}

SweepPlan read_sweep_plan(const std::string& path) {
  (void)ConfigReader::from_file(path);  // file checks and TOML syntax errors with line and column
  const toml::table raw = toml::parse_file(path);
  // sweep.set (an array of strings, which no typed getter reads) is taken from `raw`; the reader sees the rest.
  toml::table rest = raw;
  if (auto* sw = rest["sweep"].as_table()) sw->erase("set");
  ConfigReader cfg(std::move(rest), path);
  SweepPlan plan;
  plan.source = path;
  const std::string base = cfg.base_directory();
  const auto fail = [&](const std::string& key, const std::string& what) -> InputError {
    return InputError(path + ": key '" + key + "': " + what);
  };
  plan.name = cfg.string("sweep.name", fs::path(path).stem().string());
  if (!safe_name(plan.name)) throw fail("sweep.name", "'" + plan.name + "' must be letters, digits, '_', '-', '.', '+'");
  const std::string config = cfg.string("sweep.config", "");
  if (config.empty()) throw fail("sweep.config", "is required (the config file of every run)");
  plan.base_config = absolute_from(base, config);
  if (!fs::is_regular_file(plan.base_config)) throw fail("sweep.config", "file '" + plan.base_config + "' not found");
  plan.design = cfg.string("sweep.design", "grid", {"grid", "oat", "lhs", "sobol", "table"});
  plan.seed = static_cast<std::uint64_t>(cfg.integer("sweep.seed", 1, 0, INT64_MAX));
  plan.jobs = static_cast<int>(cfg.integer("sweep.jobs", 1, 1, 4096));
  plan.threads = static_cast<int>(cfg.integer("sweep.threads", 1, 1, 4096));
  plan.out_dir = absolute_from(base, cfg.string("sweep.out", "sweeps/" + plan.name));
  const bool sampled = plan.design == "lhs" || plan.design == "sobol";
  if (sampled) plan.samples = cfg.integer("sweep.samples", 0, 1, 1000000);
  if (plan.design == "table") {
    const std::string t = cfg.string("sweep.table", "");
    if (t.empty()) throw fail("sweep.table", "is required with design = \"table\" (a yade-batch / GrainLearning table)");
    plan.table_file = absolute_from(base, t);
  }
  if (const toml::array* set = raw.at_path("sweep.set").as_array()) {
    for (std::size_t i = 0; i < set->size(); ++i) {
      const auto s = (*set)[i].value<std::string>();
      if (!s || s->find('=') == std::string::npos || s->front() == '=')
        throw fail("sweep.set", "element " + std::to_string(i + 1) + ": expected a string \"key=value\"");
      plan.overrides.push_back(*s);
    }
  } else if (raw.at_path("sweep.set")) {
    throw fail("sweep.set", "expected an array of strings \"key=value\"");
  }
  if (raw.at_path("sweep.specimen").as_table()) {
    plan.has_specimen = true;
    plan.specimen.config = absolute_from(base, cfg.string("sweep.specimen.config", ""));
    if (!fs::is_regular_file(plan.specimen.config))
      throw fail("sweep.specimen.config", "file '" + plan.specimen.config + "' not found (the specimen's genesis config)");
    plan.specimen.path_key = cfg.string("sweep.specimen.path_key", "");
    if (plan.specimen.path_key.empty())
      throw fail("sweep.specimen.path_key", "is required (config key of each run that receives the specimen path)");
    plan.specimen.file = cfg.string("sweep.specimen.file", "");
  }
  plan.specimen_cache = cfg.boolean("sweep.specimen_cache", false);
  if (plan.specimen_cache && plan.has_specimen)
    throw fail("sweep.specimen_cache", "cannot be combined with a [sweep.specimen] table (both use OUT/specimens)");
  plan.rebalance = cfg.boolean("sweep.rebalance", false);
  plan.rebalance_min_seconds = cfg.number("sweep.rebalance_min_seconds", 120.0, Range::non_negative(), "s");
  const toml::table* params = raw.at_path("sweep.parameters").as_table();
  if (!params || params->empty()) throw fail("sweep.parameters", "at least one [sweep.parameters.NAME] table is required");
  for (const auto& [k, node] : *params) {
    SweepParameter p;
    p.name = std::string(k.str());
    const std::string pre = "sweep.parameters." + p.name + ".";
    if (!node.is_table()) throw fail("sweep.parameters." + p.name, "expected a table with key = \"config.key\"");
    if (!safe_name(p.name) || p.name == "description" || p.name == "key")
      throw fail("sweep.parameters." + p.name, "parameter names must be letters, digits, '_', '-', '.', '+' and not 'description' or 'key'");
    p.key = cfg.string(pre + "key", "");
    if (p.key.empty()) throw fail(pre + "key", "is required (the config key this parameter sets)");
    p.specimen = cfg.string(pre + "target", "run", {"run", "specimen"}) == "specimen";
    if (p.specimen && !plan.has_specimen) throw fail(pre + "target", "\"specimen\" needs a [sweep.specimen] table");
    if (plan.design == "grid" || plan.design == "oat") {
      const toml::array* vals = raw.at_path(pre + "values").as_array();
      if (!vals || vals->empty()) throw fail(pre + "values", "is required with design = \"grid\": a non-empty array of numbers");
      cfg.numbers(pre + "values", "-");  // type and finiteness check
      for (std::size_t i = 0; i < vals->size(); ++i) p.values.push_back(literal((*vals)[i]));
      if (plan.design == "oat") {  // the base point first, then the other values
        const toml::node* b = raw.at_path(pre + "base").node();
        if (!b || literal(*b).empty()) throw fail(pre + "base", "is required with design = \"oat\": a number");
        cfg.number(pre + "base", 0.0, Range{}, "-");
        const std::string base_value = literal(*b);
        p.values.erase(std::remove(p.values.begin(), p.values.end(), base_value), p.values.end());
        p.values.insert(p.values.begin(), base_value);
      }
    } else if (sampled) {
      p.min = cfg.required_number(pre + "min", Range{}, "(the config key's unit)");
      p.max = cfg.required_number(pre + "max", Range{}, "(the config key's unit)");
      if (!(p.min < p.max)) throw fail(pre + "max", "must be larger than min = " + toml_number(p.min));
      p.log_scale = cfg.string(pre + "scale", "linear", {"linear", "log"}) == "log";
      if (p.log_scale && p.min <= 0.0) throw fail(pre + "min", "must be > 0 with scale = \"log\"");
    }
    plan.parameters.push_back(std::move(p));
  }
  if (sampled && plan.parameters.size() > 10 && plan.design == "sobol")
    throw fail("sweep.parameters", "design \"sobol\" supports at most 10 parameters (Joe-Kuo table here)");
  cfg.reject_unknown_keys();
  return plan;
}

std::vector<std::vector<double>> sobol_points(std::size_t n, std::size_t dims) {
  if (dims < 1 || dims > 10) throw InputError("sobol_points: dims must be in [1, 10], got " + std::to_string(dims));
  // Joe & Kuo (2008), new-joe-kuo-6.21201, dimensions 2..10: degree s, coefficients a, initial m_1..m_s.
  struct Row { unsigned s, a; unsigned m[5]; };
  static const Row rows[9] = {{1, 0, {1}},          {2, 1, {1, 3}},        {3, 1, {1, 3, 1}},
                              {3, 2, {1, 1, 1}},    {4, 1, {1, 1, 3, 3}},  {4, 4, {1, 3, 5, 13}},
                              {5, 2, {1, 1, 5, 5, 17}}, {5, 4, {1, 1, 5, 5, 5}}, {5, 7, {1, 1, 7, 11, 19}}};
  constexpr unsigned kBits = 32;
  std::vector<std::vector<std::uint32_t>> v(dims, std::vector<std::uint32_t>(kBits + 1));
  for (unsigned k = 1; k <= kBits; ++k) v[0][k] = 1u << (kBits - k);
  for (std::size_t j = 1; j < dims; ++j) {
    const Row& r = rows[j - 1];
    std::vector<std::uint32_t> m(kBits + 1);
    for (unsigned k = 1; k <= r.s; ++k) m[k] = r.m[k - 1];
    for (unsigned k = r.s + 1; k <= kBits; ++k) {
      std::uint32_t x = m[k - r.s] ^ (m[k - r.s] << r.s);
      for (unsigned i = 1; i < r.s; ++i)
        if ((r.a >> (r.s - 1 - i)) & 1u) x ^= m[k - i] << i;
      m[k] = x;
    }
    for (unsigned k = 1; k <= kBits; ++k) v[j][k] = m[k] << (kBits - k);
  }
  if (n > (std::size_t{1} << kBits)) throw InputError("sobol_points: at most 2^32 points");
  std::vector<std::vector<double>> pts(n, std::vector<double>(dims));
  std::vector<std::uint32_t> x(dims, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) {
      // Gray-code order: flip the direction number of the lowest zero bit of i - 1.
      unsigned c = 1;
      for (std::size_t t = i - 1; t & 1u; t >>= 1) ++c;
      for (std::size_t j = 0; j < dims; ++j) x[j] ^= v[j][c];
    }
    for (std::size_t j = 0; j < dims; ++j) pts[i][j] = std::ldexp(static_cast<double>(x[j]), -static_cast<int>(kBits));
  }
  return pts;
}

std::vector<std::vector<double>> latin_hypercube(std::size_t n, std::size_t dims, std::uint64_t seed) {
  std::vector<std::vector<double>> pts(n, std::vector<double>(dims));
  std::vector<std::size_t> order(n);
  for (std::size_t j = 0; j < dims; ++j) {
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::vector<std::uint64_t> keys(n);
    for (std::size_t i = 0; i < n; ++i) keys[i] = counter_random_bits(seed, kPurposeLhsPermutation, j, i);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return keys[a] != keys[b] ? keys[a] < keys[b] : a < b;
    });
    // point order[s] lies in stratum s
    for (std::size_t s = 0; s < n; ++s) {
      const std::size_t i = order[s];
      pts[i][j] = (static_cast<double>(s) + counter_uniform(seed, kPurposeLhsOffset, j, i)) / static_cast<double>(n);
    }
  }
  return pts;
}

ParameterTable read_parameter_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": parameter table not found");
  ParameterTable t;
  std::vector<std::string> header;
  int desc_col = -1, key_col = -1, threads_col = -1, config_col = -1;
  std::vector<int> param_cols;
  std::vector<std::string> previous;
  std::size_t line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    std::vector<std::string> cells;
    for (std::string w; words >> w;) cells.push_back(w);
    if (cells.empty()) continue;
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    if (header.empty()) {
      header = cells;
      for (std::size_t c = 0; c < header.size(); ++c) {
        const std::string& h = header[c];
        const int ci = static_cast<int>(c);
        if (std::count(header.begin(), header.end(), h) > 1) throw InputError(where + "column '" + h + "' appears twice");
        if (h == "description") desc_col = ci;
        else if (h == "key") key_col = ci;
        else if (h == "!THREADS" || h == "!OMP_NUM_THREADS") {
          if (threads_col >= 0) throw InputError(where + "give only one of !THREADS and !OMP_NUM_THREADS");
          threads_col = ci;
        } else if (h == "!CONFIG") config_col = ci;
        else if (h[0] == '!')
          throw InputError(where + "runner column '" + h + "' is not supported (allowed: !THREADS, !OMP_NUM_THREADS, !CONFIG)");
        else {
          if (!safe_name(h)) throw InputError(where + "column name '" + h + "' must be letters, digits, '_', '-', '.', '+'");
          param_cols.push_back(ci);
          t.parameters.push_back(h);
        }
      }
      continue;
    }
    if (cells.size() != header.size())
      throw InputError(where + "row has " + std::to_string(cells.size()) + " cells, the header " +
                       std::to_string(header.size()));
    for (std::size_t c = 0; c < cells.size(); ++c)
      if (cells[c] == "=") {
        if (previous.empty()) throw InputError(where + "'=' (repeat the cell above) in the first row");
        cells[c] = previous[c];
      }
    previous = cells;
    const std::size_t row = t.keys.size();
    t.descriptions.push_back(desc_col >= 0 ? cells[static_cast<std::size_t>(desc_col)] : "");
    if (desc_col >= 0 && !safe_name(t.descriptions.back()))
      throw InputError(where + "description '" + t.descriptions.back() + "' must be letters, digits, '_', '-', '.', '+'");
    std::int64_t key = static_cast<std::int64_t>(row);
    if (key_col >= 0) {
      const std::string& s = cells[static_cast<std::size_t>(key_col)];
      const auto r = std::from_chars(s.data(), s.data() + s.size(), key);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size() || key < 0)
        throw InputError(where + "key '" + s + "' must be a non-negative integer");
    }
    t.keys.push_back(key);
    int th = 0;
    if (threads_col >= 0) {
      const std::string& s = cells[static_cast<std::size_t>(threads_col)];
      const auto r = std::from_chars(s.data(), s.data() + s.size(), th);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size() || th < 1 || th > 4096)
        throw InputError(where + header[static_cast<std::size_t>(threads_col)] + " '" + s + "' must be an integer in [1, 4096]");
    }
    t.threads.push_back(th);
    std::string config;  // a row's own config: a path relative to the table, "-" for sweep.config
    if (config_col >= 0 && cells[static_cast<std::size_t>(config_col)] != "-") {
      config = absolute_from(fs::path(path).parent_path().string(), cells[static_cast<std::size_t>(config_col)]);
      if (!fs::is_regular_file(config))
        throw InputError(where + "!CONFIG '" + cells[static_cast<std::size_t>(config_col)] + "': file " + config +
                         " not found (a config relative to the table, or - for sweep.config)");
    }
    t.configs.push_back(config);
    std::vector<std::string> vals;
    for (int c : param_cols) {
      const std::string& s = cells[static_cast<std::size_t>(c)];
      double d = 0.0;
      const auto r = std::from_chars(s.data(), s.data() + s.size(), d);
      if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(d))
        throw InputError(where + "column '" + header[static_cast<std::size_t>(c)] + "': '" + s + "' is not a finite number");
      vals.push_back(s.find_first_of(".eE") == std::string::npos ? s : toml_number(d));
    }
    t.values.push_back(std::move(vals));
  }
  if (header.empty() || t.keys.empty()) throw InputError(path + ": parameter table has no header or no rows");
  std::map<std::int64_t, int> seen;
  for (std::int64_t k : t.keys)
    if (seen[k]++) throw InputError(path + ": key " + std::to_string(k) + " appears twice");
  std::map<std::string, int> names;
  for (const auto& d : t.descriptions)
    if (!d.empty() && names[d]++) throw InputError(path + ": description '" + d + "' appears twice");
  return t;
}

RunTable expand_plan(const SweepPlan& plan) {
  const std::size_t np = plan.parameters.size();
  std::vector<std::vector<std::string>> rows;  // per run, per parameter
  std::vector<std::string> descriptions;
  std::vector<std::int64_t> keys;
  std::vector<int> threads;
  std::vector<std::string> configs;  // table design: a row's own config ("" for the plan's)
  if (plan.design == "grid") {
    std::size_t count = 1;
    for (const auto& p : plan.parameters) {
      if (count > 10000000 / p.values.size()) throw InputError(plan.source + ": grid has more than 1e7 runs");
      count *= p.values.size();
    }
    for (std::size_t r = 0; r < count; ++r) {
      std::vector<std::string> row(np);
      std::size_t rest = r;  // the last parameter varies fastest
      for (std::size_t j = np; j-- > 0;) {
        row[j] = plan.parameters[j].values[rest % plan.parameters[j].values.size()];
        rest /= plan.parameters[j].values.size();
      }
      rows.push_back(std::move(row));
    }
  } else if (plan.design == "oat") {
    // one at a time: the base point, then each parameter through its other values, the rest at base
    std::vector<std::string> base(np);
    for (std::size_t j = 0; j < np; ++j) base[j] = plan.parameters[j].values.front();
    rows.push_back(base);
    for (std::size_t j = 0; j < np; ++j)
      for (std::size_t v = 1; v < plan.parameters[j].values.size(); ++v) {
        rows.push_back(base);
        rows.back()[j] = plan.parameters[j].values[v];
      }
  } else if (plan.design == "lhs" || plan.design == "sobol") {
    const auto n = static_cast<std::size_t>(plan.samples);
    const auto unit = plan.design == "lhs" ? latin_hypercube(n, np, plan.seed) : sobol_points(n, np);
    for (const auto& u : unit) {
      std::vector<std::string> row(np);
      for (std::size_t j = 0; j < np; ++j) {
        const SweepParameter& p = plan.parameters[j];
        const double v = p.log_scale ? std::exp(std::log(p.min) + u[j] * (std::log(p.max) - std::log(p.min)))
                                     : p.min + u[j] * (p.max - p.min);
        row[j] = toml_number(v);
      }
      rows.push_back(std::move(row));
    }
  } else {  // table
    const ParameterTable t = read_parameter_table(plan.table_file);
    std::vector<std::size_t> col(np);
    for (std::size_t j = 0; j < np; ++j) {
      const auto it = std::find(t.parameters.begin(), t.parameters.end(), plan.parameters[j].name);
      if (it == t.parameters.end())
        throw InputError(plan.source + ": key 'sweep.parameters." + plan.parameters[j].name + "': table " +
                         plan.table_file + " has no column '" + plan.parameters[j].name + "'");
      col[j] = static_cast<std::size_t>(it - t.parameters.begin());
    }
    for (const auto& name : t.parameters)
      if (std::none_of(plan.parameters.begin(), plan.parameters.end(), [&](const SweepParameter& p) { return p.name == name; }))
        throw InputError(plan.table_file + ": column '" + name + "' is not mapped to a config key: add [sweep.parameters." +
                         name + "] key = \"...\" to " + plan.source);
    for (std::size_t r = 0; r < t.keys.size(); ++r) {
      std::vector<std::string> row(np);
      for (std::size_t j = 0; j < np; ++j) row[j] = t.values[r][col[j]];
      rows.push_back(std::move(row));
      descriptions.push_back(t.descriptions[r]);
      keys.push_back(t.keys[r]);
      threads.push_back(t.threads[r]);
      configs.push_back(t.configs[r]);
    }
  }
  RunTable table;
  for (const auto& p : plan.parameters) table.columns.push_back(p.name);
  std::map<std::vector<std::string>, std::int64_t> specimen_of;  // specimen values -> index
  for (std::size_t r = 0; r < rows.size(); ++r) {
    RunSpec run;
    run.key = keys.empty() ? static_cast<std::int64_t>(r) : keys[r];
    run.description = descriptions.empty() || descriptions[r].empty() ? plan.name + "_" + zero_padded(run.key, rows.size())
                                                                       : descriptions[r];
    run.threads = threads.empty() || threads[r] == 0 ? plan.threads : threads[r];
    run.values = rows[r];
    run.config = configs.empty() || configs[r].empty() ? plan.base_config : configs[r];
    run.out_dir = (fs::path(plan.out_dir) / "runs" / run.description).string();
    run.overrides = plan.overrides;
    if (plan.specimen_cache)
      run.overrides.push_back("specimen.cache_dir=\"" + (fs::path(plan.out_dir) / "specimens").string() + "\"");
    std::vector<std::string> specimen_values, specimen_overrides;
    for (std::size_t j = 0; j < np; ++j) {
      const std::string kv = plan.parameters[j].key + "=" + rows[r][j];
      if (plan.parameters[j].specimen) {
        specimen_values.push_back(rows[r][j]);
        specimen_overrides.push_back(kv);
      } else {
        run.overrides.push_back(kv);
      }
    }
    if (plan.has_specimen) {
      auto it = specimen_of.find(specimen_values);
      if (it == specimen_of.end()) {
        RunSpec s;
        s.key = static_cast<std::int64_t>(table.specimens.size());
        s.description = plan.name + "_specimen_" + std::to_string(s.key);
        s.threads = plan.threads;
        for (std::size_t j = 0; j < np; ++j) s.values.push_back(plan.parameters[j].specimen ? rows[r][j] : "-");
        s.config = plan.specimen.config;
        s.out_dir = (fs::path(plan.out_dir) / "specimens" / s.description).string();
        s.overrides = specimen_overrides;
        it = specimen_of.emplace(specimen_values, s.key).first;
        table.specimens.push_back(std::move(s));
      }
      run.specimen = it->second;
      const RunSpec& s = table.specimens[static_cast<std::size_t>(it->second)];
      const std::string target = plan.specimen.file.empty() ? s.out_dir : (fs::path(s.out_dir) / plan.specimen.file).string();
      run.overrides.push_back(plan.specimen.path_key + "=\"" + target + "\"");
    }
    table.runs.push_back(std::move(run));
  }
  std::map<std::string, int> names;
  for (const auto& run : table.runs)
    if (names[run.description]++) throw InputError(plan.source + ": run name '" + run.description + "' appears twice");
  for (const auto& run : table.runs)
    for (const auto& v : run.values)
      if (!safe_cell(v)) throw InputError(plan.source + ": value '" + v + "' of run " + run.description + " is empty or has white space");
  return table;
}

std::string format_run_table(const RunTable& table) {
  std::vector<std::string> names{"!THREADS", "description", "key"};  // yade-batch's runner column first
  names.insert(names.end(), table.columns.begin(), table.columns.end());
  std::ostringstream s;
  s << table_header(names);
  for (const auto& run : table.runs) {
    s << run.threads << "\t" << run.description << "\t" << run.key;
    for (const auto& v : run.values) s << "\t" << v;
    s << "\n";
  }
  return s.str();
}

std::vector<std::string> run_argv(const RunSpec& run, const std::string& binary) {
  std::vector<std::string> argv{binary, "run", run.config};
  for (const auto& o : run.overrides) {
    argv.push_back("--set");
    argv.push_back(o);
  }
  argv.insert(argv.end(), {"--out", run.out_dir, "--threads", std::to_string(run.threads), "--quiet"});
  return argv;
}

std::string shell_command(const std::vector<std::string>& argv) {
  std::string cmd;
  for (const auto& a : argv) {
    if (!cmd.empty()) cmd += ' ';
    const bool plain = !a.empty() && std::all_of(a.begin(), a.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
             std::string_view("_-./=+:,@%").find(c) != std::string_view::npos;
    });
    if (plain) {
      cmd += a;
      continue;
    }
    cmd += '\'';
    for (char c : a) {
      if (c == '\'') cmd += "'\\''";
      else cmd += c;
    }
    cmd += '\'';
  }
  return cmd;
}

void write_or_check_run_table(const SweepPlan& plan, const RunTable& table) {
  const std::string text = format_run_table(table);
  const std::string file = (fs::path(plan.out_dir) / "runs.tsv").string();
  if (fs::is_regular_file(file)) {
    if (read_whole_file(file, "the run table") != text)
      throw InputError(file + ": the sweep directory holds a different run table (another plan or changed ranges); "
                       "choose another sweep.out or remove " + plan.out_dir);
    return;
  }
  fs::create_directories(plan.out_dir);
  write_file_atomically(file, text);
}

}  // namespace grainlab::batch
