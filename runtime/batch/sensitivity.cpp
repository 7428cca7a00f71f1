#include "runtime/batch/sensitivity.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include <Eigen/Dense>

#include "runtime/batch/plan.hpp"
#include "runtime/errors.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab::batch {

namespace fs = std::filesystem;

std::vector<SensitivityRow> linear_sensitivity(const CollectTable& table, const std::vector<std::string>& parameters,
                                               const std::vector<std::string>& metrics) {
  const auto column = [&](const std::string& name, const char* what) -> const CollectTable::Column& {
    const CollectTable::Column* c = table.find(name);
    if (!c || !c->numeric) throw InputError(std::string("sensitivity: ") + what + " '" + name + "' is not a numeric column of the table");
    return *c;
  };
  const CollectTable::Column* status = table.find("status");
  std::vector<const CollectTable::Column*> xs;
  for (const auto& p : parameters) xs.push_back(&column(p, "parameter"));
  std::vector<SensitivityRow> out;
  const std::size_t np = parameters.size();
  for (const auto& m : metrics) {
    const CollectTable::Column& y = column(m, "metric");
    std::vector<std::size_t> rows;
    for (std::size_t r = 0; r < table.rows; ++r)
      if ((!status || status->texts[r] == "finished") && std::isfinite(y.numbers[r])) rows.push_back(r);
    if (rows.size() < np + 1)
      throw InputError("sensitivity: metric '" + m + "' has " + std::to_string(rows.size()) + " finished runs, need at least " +
                       std::to_string(np + 1) + " for " + std::to_string(np) + " parameters");
    const auto n = static_cast<Eigen::Index>(rows.size());
    Eigen::MatrixXd a(n, static_cast<Eigen::Index>(np + 1));
    Eigen::VectorXd b(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const std::size_t r = rows[static_cast<std::size_t>(i)];
      a(i, 0) = 1.0;
      for (std::size_t j = 0; j < np; ++j) a(i, static_cast<Eigen::Index>(j + 1)) = xs[j]->numbers[r];
      b(i) = y.numbers[r];
    }
    const auto qr = a.colPivHouseholderQr();
    if (qr.rank() < static_cast<Eigen::Index>(np + 1))
      throw InputError("sensitivity: metric '" + m + "': the design does not vary every parameter independently");
    const Eigen::VectorXd coef = qr.solve(b);
    const double ymean = b.mean();
    const double ss_tot = (b.array() - ymean).square().sum();
    const double ss_res = (a * coef - b).squaredNorm();
    const double sy = std::sqrt(ss_tot / static_cast<double>(n));
    for (std::size_t j = 0; j < np; ++j) {
      const Eigen::VectorXd x = a.col(static_cast<Eigen::Index>(j + 1));
      const double xmean = x.mean();
      const double sx = std::sqrt((x.array() - xmean).square().sum() / static_cast<double>(n));
      SensitivityRow row;
      row.metric = m;
      row.parameter = parameters[j];
      row.slope = coef(static_cast<Eigen::Index>(j + 1));
      row.elasticity = ymean != 0.0 ? row.slope * xmean / ymean : std::nan("");
      row.standardized = sy > 0.0 ? row.slope * sx / sy : 0.0;
      row.r_squared = ss_tot > 0.0 ? 1.0 - ss_res / ss_tot : 1.0;
      row.runs = rows.size();
      out.push_back(row);
    }
  }
  return out;
}

std::string format_sensitivity_tsv(const std::vector<SensitivityRow>& rows) {
  std::ostringstream s;
  s << table_header({"metric", "parameter", "slope", "elasticity", "standardized", "r_squared", "runs"});
  for (const auto& r : rows)
    s << r.metric << "\t" << r.parameter << "\t"
      << table_row({r.slope, r.elasticity, r.standardized, r.r_squared, static_cast<double>(r.runs)});
  return s.str();
}

int sensitivity_command(const SensitivityOptions& o) {
  const std::string& dir = o.dir;
  const CollectTable t = collect_sweep(dir);
  const ParameterTable runs = read_parameter_table((fs::path(dir) / "runs.tsv").string());
  std::vector<std::string> metrics = o.metrics;
  if (metrics.empty()) {
    for (const char* m : {"e50_pa", "phi_peak_deg", "phi_cs_deg", "dilatancy_angle_deg", "e0"})
      if (t.find(m)) metrics.emplace_back(m);
    if (metrics.empty()) throw InputError("sensitivity: " + dir + " has none of the default metrics; name them with --metrics");
  }
  const auto rows = linear_sensitivity(t, runs.parameters, metrics);
  const std::string file = (fs::path(dir) / "sensitivity.tsv").string();
  write_file_atomically(file, format_sensitivity_tsv(rows));
  std::printf("%s\n", file.c_str());
  for (const auto& png : write_sensitivity_plots(t, runs.parameters, metrics, dir)) std::printf("%s\n", png.c_str());
  return 0;
}

}  // namespace grainlab::batch
