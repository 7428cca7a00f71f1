/// `grainlab compare RUN_OR_SWEEP_DIR... [--out DIR] [--measured FILE]...`: the curves of several triaxial runs
/// (and measured curves) on one set of plots, and their summaries side by side in one table.
#include <cmath>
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

constexpr const char* kCompareUsage =
    "usage: grainlab compare RUN_DIR|SWEEP_DIR... [--out DIR] [--measured FILE]...\n"
    "Draws q, eps_v and phi_mob against eps_a of every triaxial run (a sweep directory stands for its runs/*)\n"
    "with the measured curves (columns eps_a q eps_v) as markers, into DIR/compare_*.png (default: the first\n"
    "directory), and writes DIR/compare_summary.tsv with each run's summary.\n";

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

int compare_triaxial_command(const std::vector<std::string>& args) {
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

  plot::FigureGrid fig(1, 3, 640, 480);
  plot::LinePlot& pq = fig.panel(0, 0);
  plot::LinePlot& pv = fig.panel(0, 1);
  plot::LinePlot& pf = fig.panel(0, 2);
  label_triaxial_plots(pq, pv, pf);
  const char* keys[] = {"e0", "peak_q", "peak_axial_strain", "phi_peak_deg", "phi_cs_deg", "dilatancy_angle_deg",
                        "e50_pa", "inertial_number", "confining_stress", "grains", "wall_seconds"};
  std::ostringstream table;
  table << "run";
  for (const char* k : keys) table << "\t" << k;
  table << "\n";
  for (const fs::path& d : dirs) {
    const auto series = batch::read_series_file((d / "series.tsv").string());
    for (const char* c : {"eps_a", "q", "eps_v", "phi_mob"})
      if (!series.count(c)) throw InputError((d / "series.tsv").string() + ": no column '" + c + "' (not a triaxial run?)");
    const std::string name = d.filename().string();
    const std::vector<double> ea = scaled(series.at("eps_a"), 100.0);
    pq.add_line(name, ea, scaled(series.at("q"), 1e-3));
    pv.add_line(name, ea, scaled(series.at("eps_v"), 100.0));
    pf.add_line(name, ea, series.at("phi_mob"));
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
  add_measured_markers(pq, pv, measured);
  fig.write_png(out + "/compare_triaxial.png");
  pq.write_png(out + "/compare_q.png");
  pv.write_png(out + "/compare_volumetric.png");
  pf.write_png(out + "/compare_friction.png");
  write_file_atomically(out + "/compare_summary.tsv", table.str());
  std::fprintf(stderr, "[compare] %zu runs -> %s/compare_triaxial.png, compare_q.png, compare_volumetric.png, "
                       "compare_friction.png, compare_summary.tsv\n", dirs.size(), out.c_str());
  return 0;
}

}  // namespace grainlab
