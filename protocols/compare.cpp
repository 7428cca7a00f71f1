/// `grainlab compare RUN_OR_SWEEP_DIR... [--out DIR] [--measured FILE]...`: the curves of several triaxial runs
/// (and measured curves), or of several simple shear runs, on one set of plots, and their summaries side by
/// side in one table. The kind is read from each run's series.tsv columns; all runs must be of one kind.
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <map>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "protocols/job.hpp"
#include "protocols/triaxial.hpp"
#include "protocols/triaxial_outputs.hpp"
#include "runtime/batch/collect.hpp"
#include "runtime/errors.hpp"
#include "runtime/output/plot.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab {

namespace {

namespace fs = std::filesystem;
using SeriesColumns = std::map<std::string, std::vector<double>>;  ///< as batch::read_series_file returns it

constexpr const char* kCompareUsage =
    "usage: grainlab compare RUN_DIR|SWEEP_DIR... [--out DIR] [--measured FILE]...\n"
    "Triaxial runs: draws q, eps_v and phi_mob against eps_a of every run (a sweep directory stands for its\n"
    "runs/*) with the measured curves (columns eps_a q eps_v) as markers. Simple shear runs: draws tau/sigma_v,\n"
    "the void ratio and sigma_v against gamma (no measured curves). Figures go to DIR/compare_*.png (default:\n"
    "the first directory), each run's summary to DIR/compare_summary.tsv. All runs must be of one kind.\n";

/// What `compare` draws for one kind of run: the series columns it needs, the summary keys it tabulates.
enum class RunKind { triaxial, simple_shear };

RunKind kind_of(const SeriesColumns& series, const fs::path& file) {
  auto has = [&](std::initializer_list<const char*> cols) {
    for (const char* c : cols)
      if (!series.count(c)) return false;
    return true;
  };
  if (has({"eps_a", "q", "eps_v", "phi_mob"})) return RunKind::triaxial;
  if (has({"gamma", "stress_ratio", "void_ratio", "sigma_v"})) return RunKind::simple_shear;
  throw InputError(file.string() + ": neither a triaxial series (columns eps_a q eps_v phi_mob) nor a simple shear "
                   "series (columns gamma stress_ratio void_ratio sigma_v)");
}

std::vector<double> scaled(std::vector<double> v, double s) {
  for (double& x : v) x *= s;
  return v;
}

/// Run directories with a series.tsv: the directory itself, or the runs of a sweep directory, sorted by name.
std::vector<fs::path> run_directories(const fs::path& dir) {
  if (fs::is_regular_file(dir / "series.tsv")) return {dir};
  std::vector<fs::path> runs;
  if (fs::is_directory(dir / "runs"))
    for (const auto& e : fs::directory_iterator(dir / "runs"))
      if (fs::is_regular_file(e.path() / "series.tsv")) runs.push_back(e.path());
  std::sort(runs.begin(), runs.end());
  if (runs.empty()) throw InputError(dir.string() + ": neither a run directory with series.tsv nor a sweep directory with runs/*/series.tsv");
  return runs;
}

}  // namespace

int compare_runs_command(const std::vector<std::string>& args) {
  std::vector<fs::path> dirs;
  std::vector<std::string> measured_files;
  std::string out;
  for (std::size_t k = 0; k < args.size(); ++k) {
    const std::string& a = args[k];
    auto value = [&]() -> const std::string& {
      if (k + 1 >= args.size()) throw InputError("option " + a + " needs a value\n" + kCompareUsage);
      return args[++k];
    };
    if (a == "--out") out = value();
    else if (a == "--measured") measured_files.push_back(value());
    else if (a == "--help" || a == "-h") {
      std::fputs(kCompareUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') throw InputError("compare: unknown option '" + a + "'\n" + kCompareUsage);
    else for (const fs::path& d : run_directories(a)) dirs.push_back(d);
  }
  if (dirs.empty()) throw InputError(std::string("compare: no run directory given\n") + kCompareUsage);
  std::vector<MeasuredCurve> measured;
  for (const std::string& f : measured_files) measured.push_back(read_measured_curve(f));
  if (out.empty()) out = fs::is_directory(args[0]) ? args[0] : dirs.front().string();
  fs::create_directories(out);

  std::vector<SeriesColumns> series;
  for (const fs::path& d : dirs) series.push_back(batch::read_series_file((d / "series.tsv").string()));
  const RunKind kind = kind_of(series.front(), dirs.front() / "series.tsv");
  for (std::size_t r = 1; r < dirs.size(); ++r)
    if (kind_of(series[r], dirs[r] / "series.tsv") != kind)
      throw InputError("compare: " + dirs[r].string() + " is not the same kind of run as " + dirs.front().string() +
                       " (triaxial and simple shear runs cannot share a figure)");
  if (kind == RunKind::simple_shear && !measured.empty())
    throw InputError("compare: --measured curves (eps_a q eps_v) belong to triaxial runs, not to simple shear runs");

  plot::FigureGrid fig(1, 3, 640, 480);
  plot::LinePlot& p0 = fig.panel(0, 0);
  plot::LinePlot& p1 = fig.panel(0, 1);
  plot::LinePlot& p2 = fig.panel(0, 2);
  std::vector<const char*> keys;
  if (kind == RunKind::triaxial) {
    label_triaxial_plots(p0, p1, p2);
    keys = {"e0", "peak_q", "peak_axial_strain", "phi_peak_deg", "phi_cs_deg", "dilatancy_angle_deg",
            "e50_pa", "inertial_number", "confining_stress", "grains", "wall_seconds"};
  } else {
    p0.title("Stress ratio").x_label("shear strain", "%").y_label("τ/σ_v", "-");
    p1.title("Void ratio").x_label("shear strain", "%").y_label("e", "-");
    p2.title("Vertical stress").x_label("shear strain", "%").y_label("σ_v", "kPa");
    keys = {"e0", "peak_stress_ratio", "peak_gamma", "final_void_ratio", "inertial_number", "max_sigma_v_error",
            "vertical_stress", "grains", "wall_seconds"};
  }
  std::ostringstream table;
  table << "run";
  for (const char* k : keys) table << "\t" << k;
  table << "\n";
  for (std::size_t r = 0; r < dirs.size(); ++r) {
    const fs::path& d = dirs[r];
    const SeriesColumns& s = series[r];
    const std::string name = d.filename().string();
    if (kind == RunKind::triaxial) {
      const std::vector<double> ea = scaled(s.at("eps_a"), 100.0);
      p0.add_line(name, ea, scaled(s.at("q"), 1e-3));
      p1.add_line(name, ea, scaled(s.at("eps_v"), 100.0));
      p2.add_line(name, ea, s.at("phi_mob"));
    } else {
      const std::vector<double> g = scaled(s.at("gamma"), 100.0);
      p0.add_line(name, g, s.at("stress_ratio"));
      p1.add_line(name, g, s.at("void_ratio"));
      p2.add_line(name, g, scaled(s.at("sigma_v"), 1e-3));
    }
    table << name;
    batch::FlatJson m;
    if (fs::is_regular_file(d / "manifest.json")) m = batch::read_flat_json_file((d / "manifest.json").string());
    for (const char* k : keys) {
      const auto it = m.numbers.find(k);
      table << "\t";
      if (it == m.numbers.end()) table << "nan";
      else table << it->second;
    }
    table << "\n";
  }
  std::vector<std::string> files;
  if (kind == RunKind::triaxial) {
    add_measured_markers(p0, p1, measured);
    files = {"compare_triaxial.png", "compare_q.png", "compare_volumetric.png", "compare_friction.png"};
  } else {
    files = {"compare_simple_shear.png", "compare_stress_ratio.png", "compare_void_ratio.png",
             "compare_vertical_stress.png"};
  }
  fig.write_png(out + "/" + files[0]);
  p0.write_png(out + "/" + files[1]);
  p1.write_png(out + "/" + files[2]);
  p2.write_png(out + "/" + files[3]);
  write_file_atomically(out + "/compare_summary.tsv", table.str());
  std::fprintf(stderr, "[compare] %zu runs -> %s/%s, %s, %s, %s, compare_summary.tsv\n", dirs.size(), out.c_str(),
               files[0].c_str(), files[1].c_str(), files[2].c_str(), files[3].c_str());
  return 0;
}

}  // namespace grainlab
