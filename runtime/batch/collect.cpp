#include "runtime/batch/collect.hpp"

#include <charconv>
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

std::string format_number(double v) {
  if (std::isnan(v)) return "nan";
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back to v
  return std::string(buf, r.ptr);
}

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
  std::ostringstream s;
  for (std::size_t c = 0; c < table.columns.size(); ++c) s << (c ? "\t" : "") << table.columns[c].name;
  s << "\n";
  for (std::size_t r = 0; r < table.rows; ++r) {
    for (std::size_t c = 0; c < table.columns.size(); ++c) {
      const auto& col = table.columns[c];
      s << (c ? "\t" : "") << (col.numeric ? format_number(col.numbers[r]) : col.texts[r]);
    }
    s << "\n";
  }
  return s.str();
}

std::map<std::string, std::vector<double>> read_series_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": series file not found");
  std::vector<std::string> names;
  std::map<std::string, std::vector<double>> cols;
  std::size_t line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (line.empty()) continue;
    if (line[0] == '#') {
      if (names.empty()) {
        std::istringstream w(line.substr(1));
        for (std::string n; w >> n;) names.push_back(n);
      }
      continue;
    }
    if (names.empty()) throw InputError(path + ": no '# name …' header line before the data");
    std::istringstream w(line);
    std::size_t k = 0;
    for (std::string cell; w >> cell; ++k) {
      if (k >= names.size()) throw InputError(path + ":" + std::to_string(line_no) + ": more cells than header names");
      cols[names[k]].push_back(std::strtod(cell.c_str(), nullptr));
    }
    if (k != names.size()) throw InputError(path + ":" + std::to_string(line_no) + ": fewer cells than header names");
  }
  for (const auto& n : names) cols[n];
  return cols;
}

std::size_t write_grainlearning_files(const std::string& sweep_dir, const std::vector<std::string>& columns,
                                      const std::string& out_dir) {
  const ParameterTable runs = read_parameter_table((fs::path(sweep_dir) / "runs.tsv").string());
  fs::create_directories(out_dir);
  std::size_t written = 0;
  for (std::size_t r = 0; r < runs.keys.size(); ++r) {
    const fs::path run = fs::path(sweep_dir) / "runs" / runs.descriptions[r];
    if (manifest_status(run.string()) != "finished" || !fs::is_regular_file(run / "series.tsv")) continue;
    const auto series = read_series_file((run / "series.tsv").string());
    std::ostringstream sim;
    sim << "#";
    for (const auto& c : columns) {
      if (!series.count(c)) throw InputError((run / "series.tsv").string() + ": no column '" + c + "' (asked by --sim)");
      sim << " " << c;
    }
    sim << "\n";
    const std::size_t n = series.at(columns.front()).size();
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t c = 0; c < columns.size(); ++c) sim << (c ? " " : "") << format_number(series.at(columns[c])[i]);
      sim << "\n";
    }
    std::ostringstream par;
    par << "#";
    for (const auto& p : runs.parameters) par << " " << p;
    par << "\n";
    for (std::size_t j = 0; j < runs.parameters.size(); ++j) par << (j ? " " : "") << runs.values[r][j];
    par << "\n";
    write_file_atomically((fs::path(out_dir) / (runs.descriptions[r] + "_sim.txt")).string(), sim.str());
    write_file_atomically((fs::path(out_dir) / (runs.descriptions[r] + "_param.txt")).string(), par.str());
    ++written;
  }
  return written;
}

}  // namespace grainlab::batch
