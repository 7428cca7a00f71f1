#include <filesystem>
#include <system_error>

#include "runtime/batch/collect.hpp"
#include "runtime/output/hdf5.hpp"

namespace grainlab::batch {

void write_collect_hdf5(const CollectTable& table, const std::string& path) {
  hdf5::File f = hdf5::File::create_pending(path);  // appears at `path` only complete (commit below)
  {
    f.set_attribute("rows", static_cast<std::int64_t>(table.rows));
    std::vector<std::string> names, text_names;
    std::vector<const CollectTable::Column*> numeric;
    for (const auto& c : table.columns) {
      if (c.numeric) {
        numeric.push_back(&c);
        names.push_back(c.name);
      } else {
        text_names.push_back(c.name);
      }
    }
    std::vector<double> block(table.rows * numeric.size());
    for (std::size_t r = 0; r < table.rows; ++r)
      for (std::size_t c = 0; c < numeric.size(); ++c) block[r * numeric.size() + c] = numeric[c]->numbers[r];
    hdf5::Dataset t = numeric.empty() ? f.write("table", std::vector<double>(table.rows, 0.0))
                                      : f.write("table", block, table.rows, numeric.size());
    t.set_attribute("columns", names);
    t.set_attribute("text_columns", text_names);
    for (const auto& c : table.columns)
      if (!c.numeric) t.set_attribute(c.name, c.texts);
    for (const auto* c : numeric) {
      std::string n = c->name;
      for (char& ch : n)
        if (ch == '/') ch = '_';
      f.write("columns/" + n, c->numbers);
    }
  }
  f.commit();
}

}  // namespace grainlab::batch
