#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>

#include "runtime/batch/sensitivity.hpp"
#include "runtime/errors.hpp"
#include "runtime/output/plot.hpp"

namespace grainlab::batch {

std::vector<std::string> write_sensitivity_plots(const CollectTable& table, const std::vector<std::string>& parameters,
                                                 const std::vector<std::string>& metrics, const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<const CollectTable::Column*> xs;
  for (const auto& p : parameters) {
    const CollectTable::Column* c = table.find(p);
    if (!c || !c->numeric) throw InputError("sensitivity: parameter '" + p + "' is not a numeric column of the table");
    xs.push_back(c);
  }
  const CollectTable::Column* status = table.find("status");
  std::vector<std::size_t> done;
  for (std::size_t r = 0; r < table.rows; ++r)
    if (!status || status->texts[r] == "finished") done.push_back(r);
  // One at a time: each row differs from row 0 (the base) in at most one parameter.
  const auto differs = [&](std::size_t r, std::size_t j) { return xs[j]->numbers[r] != xs[j]->numbers[0]; };
  bool oat = table.rows > 0;
  for (std::size_t r = 0; r < table.rows && oat; ++r) {
    std::size_t n = 0;
    for (std::size_t j = 0; j < xs.size(); ++j) n += differs(r, j);
    oat = n <= 1;
  }
  std::vector<std::string> files;
  const int cols = static_cast<int>(std::min<std::size_t>(xs.size(), 3));
  const int rows = static_cast<int>((xs.size() + 2) / 3);
  for (const auto& m : metrics) {
    const CollectTable::Column* y = table.find(m);
    if (!y || !y->numeric) throw InputError("sensitivity: metric '" + m + "' is not a numeric column of the table");
    plot::FigureGrid fig(rows, cols, 520, 400);
    for (std::size_t j = 0; j < xs.size(); ++j) {
      std::vector<std::size_t> pick;
      for (std::size_t r : done) {
        if (!std::isfinite(y->numbers[r]) || !std::isfinite(xs[j]->numbers[r])) continue;
        bool others_at_base = true;
        for (std::size_t k = 0; k < xs.size(); ++k)
          if (k != j && differs(r, k)) others_at_base = false;
        if (!oat || others_at_base) pick.push_back(r);
      }
      std::sort(pick.begin(), pick.end(), [&](std::size_t a, std::size_t b) { return xs[j]->numbers[a] < xs[j]->numbers[b]; });
      std::vector<double> px, py;
      for (std::size_t r : pick) px.push_back(xs[j]->numbers[r]), py.push_back(y->numbers[r]);
      plot::LinePlot& panel = fig.panel(static_cast<int>(j) / 3, static_cast<int>(j) % 3);
      panel.title(m + " vs " + parameters[j]).x_label(parameters[j]).y_label(m).legend(plot::LegendPosition::none).grid();
      plot::Series s;
      s.x = px;
      s.y = py;
      s.line = oat;
      s.markers = true;
      s.colour = 0;
      if (!px.empty()) panel.add(std::move(s));
    }
    const std::string file = (fs::path(dir) / ("sensitivity_" + m + ".png")).string();
    fig.save(file);
    files.push_back(file);
  }
  return files;
}

}  // namespace grainlab::batch
