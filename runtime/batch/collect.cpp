#include "runtime/batch/collect.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "runtime/batch/plan.hpp"
#include "runtime/batch/pool.hpp"
#include "runtime/errors.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab::batch {

namespace fs = std::filesystem;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot be read");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class JsonScanner {
 public:
  JsonScanner(const std::string& t, const std::string& name) : t_(t), name_(name) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(name_ + ": JSON error at byte " + std::to_string(i_) + ": " + what);
  }
  void ws() {
    while (i_ < t_.size() && (t_[i_] == ' ' || t_[i_] == '\n' || t_[i_] == '\t' || t_[i_] == '\r')) ++i_;
  }
  char peek() {
    ws();
    if (i_ >= t_.size()) fail("unexpected end");
    return t_[i_];
  }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++i_;
  }
  std::string string() {
    expect('"');
    std::string s;
    while (true) {
      if (i_ >= t_.size()) fail("unterminated string");
      const char c = t_[i_++];
      if (c == '"') return s;
      if (c != '\\') {
        s += c;
        continue;
      }
      if (i_ >= t_.size()) fail("unterminated escape");
      const char e = t_[i_++];
      switch (e) {
        case 'n': s += '\n'; break;
        case 't': s += '\t'; break;
        case 'r': s += '\r'; break;
        case 'b': s += '\b'; break;
        case 'f': s += '\f'; break;
        case 'u': {
          if (i_ + 4 > t_.size()) fail("bad \\u escape");
          const unsigned cp = static_cast<unsigned>(std::strtoul(t_.substr(i_, 4).c_str(), nullptr, 16));
          i_ += 4;
          if (cp < 0x80) s += static_cast<char>(cp);
          else if (cp < 0x800) {
            s += static_cast<char>(0xC0 | (cp >> 6));
            s += static_cast<char>(0x80 | (cp & 0x3F));
          } else {
            s += static_cast<char>(0xE0 | (cp >> 12));
            s += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
            s += static_cast<char>(0x80 | (cp & 0x3F));
          }
          break;
        }
        default: s += e;
      }
    }
  }
  bool literal(const char* word) {
    const std::size_t n = std::char_traits<char>::length(word);
    if (t_.compare(i_, n, word) == 0) {
      i_ += n;
      return true;
    }
    return false;
  }
  double number() {
    const char* begin = t_.c_str() + i_;
    char* end = nullptr;
    const double v = std::strtod(begin, &end);
    if (end == begin) fail("expected a value");
    i_ += static_cast<std::size_t>(end - begin);
    return v;
  }
  void skip_value() {
    const char c = peek();
    if (c == '"') string();
    else if (c == '{' || c == '[') {
      const char close = c == '{' ? '}' : ']';
      ++i_;
      if (peek() == close) {
        ++i_;
        return;
      }
      while (true) {
        if (close == '}') {
          string();
          expect(':');
        }
        skip_value();
        if (peek() == ',') {
          ++i_;
          continue;
        }
        expect(close);
        return;
      }
    } else if (!literal("true") && !literal("false") && !literal("null")) number();
  }
  std::size_t i_ = 0;
  const std::string& t_;
  const std::string& name_;
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

FlatJson parse_flat_json(const std::string& text, const std::string& name) {
  JsonScanner s(text, name);
  FlatJson out;
  s.expect('{');
  if (s.peek() == '}') return out;
  while (true) {
    const std::string key = s.string();
    s.expect(':');
    const char c = s.peek();
    if (c == '"') out.strings[key] = s.string();
    else if (c == '{' || c == '[') s.skip_value();
    else if (s.literal("null")) {
    } else {
      double v = 0.0;
      if (s.literal("true")) v = 1.0;
      else if (s.literal("false")) v = 0.0;
      else v = s.number();
      if (!out.numbers.count(key)) out.number_order.push_back(key);
      out.numbers[key] = v;
    }
    if (s.peek() == ',') {
      ++s.i_;
      continue;
    }
    s.expect('}');
    return out;
  }
}

FlatJson read_flat_json_file(const std::string& path) { return parse_flat_json(slurp(path), path); }

const CollectTable::Column* CollectTable::find(const std::string& name) const {
  for (const auto& c : columns)
    if (c.name == name) return &c;
  return nullptr;
}

bool run_pending(const std::string& status) {
  return status == "not_started" || status == "running" || status == "interrupted";
}

CollectTable collect_sweep(const std::string& sweep_dir) {
  const std::string runs_tsv = (fs::path(sweep_dir) / "runs.tsv").string();
  if (!fs::is_regular_file(runs_tsv))
    throw InputError(sweep_dir + ": no runs.tsv (not a sweep directory written by `grainlab sweep`)");
  const ParameterTable runs = read_parameter_table(runs_tsv);
  CollectTable t;
  t.rows = runs.keys.size();
  CollectTable::Column desc{"description", false, {}, runs.descriptions};
  CollectTable::Column key{"key", true, {}, {}};
  for (auto k : runs.keys) key.numbers.push_back(static_cast<double>(k));
  CollectTable::Column status{"status", false, {}, {}};
  std::vector<CollectTable::Column> params;
  for (std::size_t j = 0; j < runs.parameters.size(); ++j) {
    CollectTable::Column c{runs.parameters[j], true, {}, {}};
    for (std::size_t r = 0; r < t.rows; ++r) c.numbers.push_back(std::strtod(runs.values[r][j].c_str(), nullptr));
    params.push_back(std::move(c));
  }
  std::vector<CollectTable::Column> metrics;
  std::map<std::string, std::size_t> metric_index;
  for (std::size_t r = 0; r < t.rows; ++r) {
    const std::string manifest = (fs::path(sweep_dir) / "runs" / runs.descriptions[r] / "manifest.json").string();
    if (!fs::is_regular_file(manifest)) {
      status.texts.push_back("not_started");
      ++t.pending;
      continue;
    }
    const FlatJson j = read_flat_json_file(manifest);
    const auto st = j.strings.find("status");
    status.texts.push_back(st == j.strings.end() ? "unknown" : st->second);
    if (run_pending(status.texts.back())) {  // a run still going (or stopped to resume): none of its numbers yet
      ++t.pending;
      continue;
    }
    for (const auto& name : j.number_order) {
      auto it = metric_index.find(name);
      if (it == metric_index.end()) {
        it = metric_index.emplace(name, metrics.size()).first;
        metrics.push_back({name, true, std::vector<double>(t.rows, kNaN), {}});
      }
      metrics[it->second].numbers[r] = j.numbers.at(name);
    }
  }
  t.columns.push_back(std::move(desc));
  t.columns.push_back(std::move(key));
  t.columns.push_back(std::move(status));
  for (auto& c : params) t.columns.push_back(std::move(c));
  for (auto& c : metrics) {
    if (t.find(c.name)) c.name = "manifest." + c.name;  // a manifest key named like a parameter
    t.columns.push_back(std::move(c));
  }
  return t;
}

std::string format_collect_tsv(const CollectTable& table) {
  std::vector<std::string> names;
  for (const auto& c : table.columns) names.push_back(c.name);
  std::string s = table_header(names);
  for (std::size_t r = 0; r < table.rows; ++r) {
    for (std::size_t c = 0; c < table.columns.size(); ++c) {
      const auto& col = table.columns[c];
      s += (c ? "\t" : "") + (col.numeric ? table_number(col.numbers[r]) : col.texts[r]);
    }
    s += "\n";
  }
  return s;
}

std::map<std::string, std::vector<double>> read_series_file(const std::string& path) {
  return read_numeric_table(path).columns;
}

namespace {

/// GrainLearning's name of a sample, `<sim_name>_Iter<i>_Sample<j>` (tools.py write_to_table), split up.
struct SampleName {
  std::string sim_name;
  int iteration = -1;
  std::string sample;  ///< the digits, with GrainLearning's zero padding
};

bool parse_sample_name(const std::string& d, SampleName& out) {
  const auto s = d.rfind("_Sample"), i = d.rfind("_Iter", s);
  if (s == std::string::npos || i == std::string::npos || i == 0) return false;
  const std::string iter = d.substr(i + 5, s - i - 5), sample = d.substr(s + 7);
  const auto digits = [](const std::string& x) {
    return !x.empty() && x.size() < 9 && std::all_of(x.begin(), x.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (!digits(iter) || !digits(sample)) return false;
  out = {d.substr(0, i), std::stoi(iter), sample};
  return true;
}

/// y at x by linear interpolation in a non-decreasing column xs (NaN outside it).
double interpolate_at(const std::vector<double>& xs, const std::vector<double>& ys, double x) {
  if (xs.empty() || x < xs.front() || x > xs.back()) return kNaN;
  const auto hi = std::lower_bound(xs.begin(), xs.end(), x);
  const std::size_t k = static_cast<std::size_t>(hi - xs.begin());
  if (xs[k] == x) return ys[k];
  const double t = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
  return ys[k - 1] + t * (ys[k] - ys[k - 1]);
}

/// Rows of cells, space-separated as GrainLearning's own text files are.
std::string space_separated(const std::vector<std::vector<std::string>>& rows) {
  std::string s;
  for (const auto& row : rows) {
    for (std::size_t c = 0; c < row.size(); ++c) s += (c ? " " : "") + row[c];
    s += "\n";
  }
  return s;
}

/// `# a b c` then the rows: the layout of GrainLearning's text files (tools.py write_dict_to_file), which its
/// get_keys_and_data reads (np.genfromtxt skips the '#' line, the names come from splitting it).
std::string grainlearning_text(const std::vector<std::string>& names,
                               const std::vector<std::vector<std::string>>& rows) {
  std::string s = "#";
  for (const auto& n : names) s += " " + n;
  return s + "\n" + space_separated(rows);
}

}  // namespace

GrainLearningReport write_grainlearning_files(const std::string& sweep_dir, const GrainLearningOptions& o) {
  const ParameterTable runs = read_parameter_table((fs::path(sweep_dir) / "runs.tsv").string());
  if (o.columns.empty()) throw InputError("collect --sim: no series column given");
  if (o.observation_file.empty())
    throw InputError("collect --sim needs --obs FILE: GrainLearning compares at the observation file's control points");

  // Where GrainLearning will look: sim_name and iteration from descriptions it wrote itself, else the options.
  std::vector<SampleName> names(runs.keys.size());
  bool from_descriptions = !names.empty();
  for (std::size_t r = 0; r < names.size() && from_descriptions; ++r)
    from_descriptions = parse_sample_name(runs.descriptions[r], names[r]) && names[r].sim_name == names[0].sim_name &&
                        names[r].iteration == names[0].iteration;
  const std::string sim_name = !o.sim_name.empty() ? o.sim_name : from_descriptions ? names[0].sim_name : "grainlab";
  const int iteration = o.iteration >= 0 ? o.iteration : from_descriptions ? names[0].iteration : 0;
  const bool safe = !sim_name.empty() && std::all_of(sim_name.begin(), sim_name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
  // GrainLearning splits file names at "_sim", "_param" and "_Sample" (dynamic_systems.py load_sim_data).
  if (!safe || sim_name.find("_sim") != std::string::npos || sim_name.find("_param") != std::string::npos ||
      sim_name.find("_Sample") != std::string::npos)
    throw InputError("collect --sim-name '" + sim_name +
                     "': letters, digits, '_', '-', '.', without '_sim', '_param' or "
                     "'_Sample' (GrainLearning splits its file names there)");
  // GrainLearning's zero padding of the sample number: floor(log10(samples)) + 1 digits.
  const std::size_t width = std::to_string(std::max<std::size_t>(runs.keys.size(), 1)).size();
  auto sample_label = [&](std::size_t r) {
    if (from_descriptions && o.sim_name.empty() && o.iteration < 0) return names[r].sample;
    std::string k = std::to_string(runs.keys[r]);
    return std::string(k.size() < width ? width - k.size() : 0, '0') + k;
  };

  const NumericTable obs = read_numeric_table(o.observation_file);
  const std::string control = o.control.empty() ? obs.names.front() : o.control;
  if (!obs.columns.count(control)) {
    std::string listed;
    for (const auto& n : obs.names) listed += (listed.empty() ? "" : ", ") + n;
    throw InputError(o.observation_file + ": no control column '" + control + "' (--ctrl; the file names " + listed +
                     ")");
  }
  const std::vector<double>& points = obs.columns.at(control);
  if (points.empty()) throw InputError(o.observation_file + ": no rows (GrainLearning needs control points)");
  std::vector<std::string> sim_columns{control};
  for (const auto& c : o.columns)
    if (c != control) sim_columns.push_back(c);

  GrainLearningReport report;
  report.folder = (fs::path(o.out_dir) / ("iter" + std::to_string(iteration))).string();
  fs::create_directories(report.folder);
  const std::string stem = sim_name + "_Iter" + std::to_string(iteration) + "_Sample";
  std::vector<std::vector<std::string>> table;
  for (std::size_t r = 0; r < runs.keys.size(); ++r) {
    const std::string sample = stem + sample_label(r);
    std::vector<std::string> row{std::to_string(runs.threads[r] > 0 ? runs.threads[r] : 1), sample,
                                 std::to_string(runs.keys[r])};
    row.insert(row.end(), runs.values[r].begin(), runs.values[r].end());
    table.push_back(std::move(row));
    const fs::path run = fs::path(sweep_dir) / "runs" / runs.descriptions[r];
    if (manifest_status(run.string()) != "finished" || !fs::is_regular_file(run / "series.tsv")) continue;
    const std::string series_path = (run / "series.tsv").string();
    const auto series = read_series_file(series_path);
    for (const auto& c : sim_columns)
      if (!series.count(c)) throw InputError(series_path + ": no column '" + c + "' (asked by --sim / --ctrl)");
    const std::vector<double>& x = series.at(control);
    for (std::size_t i = 1; i < x.size(); ++i)
      if (x[i] < x[i - 1])
        throw InputError(series_path + ": row " + std::to_string(i + 1) + ": control column '" + control +
                         "' goes back (" + table_number(x[i - 1]) + " then " + table_number(x[i]) +
                         "); choose a control column that only grows");
    std::vector<std::vector<std::string>> rows;
    for (std::size_t k = 0; k < points.size(); ++k) {
      if (!(points[k] >= x.front() && points[k] <= x.back()))
        throw InputError(o.observation_file + ": control point " + control + " = " + table_number(points[k]) +
                         " (row " + std::to_string(k + 1) + ") lies outside run " + runs.descriptions[r] + " (" +
                         table_number(x.front()) + " to " + table_number(x.back()) +
                         "): run further or drop the point");
      std::vector<std::string> cells;
      for (const auto& c : sim_columns) cells.push_back(table_number(interpolate_at(x, series.at(c), points[k])));
      rows.push_back(std::move(cells));
    }
    const fs::path base = fs::path(report.folder) / sample;
    write_file_atomically(base.string() + "_sim.txt", grainlearning_text(sim_columns, rows));
    write_file_atomically(base.string() + "_param.txt", grainlearning_text(runs.parameters, {runs.values[r]}));
    ++report.written;
  }
  // The parameter table as GrainLearning's write_to_table writes it; its loader reads it with
  // np.genfromtxt(comments='!') and takes the last columns as the parameters.
  std::vector<std::string> head{"!OMP_NUM_THREADS", "description", "key"};
  head.insert(head.end(), runs.parameters.begin(), runs.parameters.end());
  table.insert(table.begin(), head);
  report.table = (fs::path(report.folder) / (sim_name + "_Iter" + std::to_string(iteration) + "_Samples.txt")).string();
  write_file_atomically(report.table, space_separated(table));
  report.samples = runs.keys.size();
  return report;
}

}  // namespace grainlab::batch
