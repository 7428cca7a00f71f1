// The one table format of every TSV grainlab writes (runtime/run_directory.hpp, docs/config.md "Output tables"):
// the header lines, numbers that read back exactly, and the reader's rules and errors. tests/tables/read_tables.py
// reads the same files with pandas and numpy.
#include "tests/test_support.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "runtime/run_directory.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using namespace grainlab::testing;

TEST_CASE("tables: a names line, a units line, tab-separated rows that read back exactly", "[tables]") {
  TempDir dir("tables_write");
  const std::string path = dir.file("series.tsv");
  const double third = 1.0 / 3.0, tiny = 2.887748003541944e-04;
  {
    SeriesWriter w(path, {{"step", "-"}, {"time", "s"}, {"q", "Pa"}});
    w.write_row({100, third, 1e5});
    w.write_row({200, tiny, std::numeric_limits<double>::quiet_NaN()});
  }
  // no '#' before the names (pandas would take them for a comment); the fixed form of `tiny` has 19 digits,
  // more than pandas' default parser keeps, so it is written in scientific form
  CHECK(read_text(path) ==
        "step\ttime\tq\n# units:\t-\ts\tPa\n100\t0.3333333333333333\t1e+05\n"
        "200\t2.887748003541944e-04\tnan\n");
  const NumericTable t = read_numeric_table(path);
  CHECK(t.names == std::vector<std::string>{"step", "time", "q"});
  CHECK(t.units == std::vector<std::string>{"-", "s", "Pa"});
  CHECK(t.columns.at("time") == std::vector<double>{third, tiny});  // exactly
  CHECK(std::isnan(t.columns.at("q")[1]));
  for (double v : {0.1, 123456.78901234567, 1e-300, -2.5e17, 0.0})
    CHECK(std::strtod(table_number(v).c_str(), nullptr) == v);
  CHECK(table_header(std::vector<std::string>{"description", "key"}) == "description\tkey\n");
}

TEST_CASE("tables: the reader takes GrainLearning's and older '# name' headers and names bad cells", "[tables]") {
  TempDir dir("tables_read");
  write_text(dir.file("old.tsv"), "# eps_a q eps_v\n# units: - Pa -\n0 0 0\n0.01 1e5 -0.001\n");
  const NumericTable old = read_numeric_table(dir.file("old.tsv"));
  CHECK(old.names == std::vector<std::string>{"eps_a", "q", "eps_v"});
  CHECK(old.units == std::vector<std::string>{"-", "Pa", "-"});
  CHECK(old.columns.at("q") == std::vector<double>{0, 1e5});
  write_text(dir.file("gl.txt"), "# time Z\n# a comment\n\n1.5e-05 4.0\n");
  CHECK(read_numeric_table(dir.file("gl.txt")).columns.at("Z") == std::vector<double>{4.0});
  auto err = [&](const std::string& text) {
    write_text(dir.file("bad.tsv"), text);
    return input_error([&] { read_numeric_table(dir.file("bad.tsv")); });
  };
  CHECK(contains(err("a\tb\n1\tx\n"), "bad.tsv:2: column 'b': 'x' is not a number"));
  CHECK(contains(err("a\tb\n1\n"), "bad.tsv:2: 1 cells, the header names 2 columns"));
  CHECK(contains(err("a\ta\n"), "bad.tsv:1: column 'a' appears twice"));
  CHECK(contains(err(""), "bad.tsv: empty table"));
  CHECK(contains(input_error([&] { read_numeric_table(dir.file("missing.tsv")); }), "missing.tsv: table not found"));
}
