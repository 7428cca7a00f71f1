// HDF5 layer: round trips of every element type and shape, attributes, groups, the extendible table, errors,
// and a writer that dies without closing its file.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "runtime/output/hdf5.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using grainlab::testing::TempDir;

namespace {

template <class T>
void round_trip(hdf5::File& f, const std::string& name, const std::vector<T>& v) {
  f.write(name + "_1d", v);
  f.write(name + "_2d", v, 2, v.size() / 2);
}

template <class T>
void check_round_trip(const hdf5::File& f, const std::string& name, const std::vector<T>& v) {
  const hdf5::Array<T> a = f.read<T>(name + "_1d");
  CHECK(a.dims == std::vector<std::size_t>{v.size()});
  CHECK(a.values == v);
  const hdf5::Array<T> b = f.read<T>(name + "_2d");
  CHECK(b.dims == std::vector<std::size_t>{2, v.size() / 2});
  CHECK(b.rows() == 2);
  CHECK(b.cols() == v.size() / 2);
  CHECK(b.values == v);
}

template <class E, class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  FAIL_CHECK("expected an exception");
  return "";
}

}  // namespace

TEST_CASE("hdf5: datasets of every type and shape round-trip exactly", "[hdf5]") {
  TempDir dir("hdf5");
  const std::string path = dir.file("a.h5");
  const std::vector<double> d = {1.5, -2.25, 1e-300, std::numeric_limits<double>::max(), 0.0, -0.0};
  const std::vector<std::int64_t> i64 = {std::numeric_limits<std::int64_t>::min(), -1, 0, 1, 42,
                                         std::numeric_limits<std::int64_t>::max()};
  const std::vector<std::uint64_t> u64 = {0, 1, 2, 3, std::uint64_t(1) << 63, std::numeric_limits<std::uint64_t>::max()};
  const std::vector<std::int32_t> i32 = {std::numeric_limits<std::int32_t>::min(), -7, 0, 7, 8,
                                         std::numeric_limits<std::int32_t>::max()};
  {
    hdf5::File f = hdf5::File::create(path);
    round_trip(f, "d", d);
    round_trip(f, "i64", i64);
    round_trip(f, "u64", u64);
    round_trip(f, "i32", i32);
    f.write("nested/deep/empty", std::vector<double>{});
  }
  const hdf5::File f = hdf5::File::open_read_only(path);
  CHECK_FALSE(f.writable());
  check_round_trip(f, "d", d);
  check_round_trip(f, "i64", i64);
  check_round_trip(f, "u64", u64);
  check_round_trip(f, "i32", i32);
  CHECK(f.read<double>("nested/deep/empty").values.empty());
  CHECK(f.read<double>("/nested/deep/empty").dims == std::vector<std::size_t>{0});

  // Exact widening conversions are allowed...
  CHECK(f.read<std::int64_t>("i32_1d").values == std::vector<std::int64_t>(i32.begin(), i32.end()));
  CHECK(f.read<double>("i32_1d").values[1] == -7.0);
  // ...anything that could change a value is refused.
  CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.read<std::int64_t>("d_1d"); }), "float64"));
  CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.read<std::int64_t>("u64_1d"); }), "uint64"));
  CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.read<std::int32_t>("i64_1d"); }), "int64"));
}

TEST_CASE("hdf5: groups are created on demand and listed", "[hdf5]") {
  TempDir dir("hdf5");
  const std::string path = dir.file("g.h5");
  {
    hdf5::File f = hdf5::File::create(path);
    hdf5::Group c = f.group("a/b/c");
    CHECK(c.path() == "/a/b/c");
    CHECK(f.group("a/b").path() == "/a/b");  // existing: opened, not re-created
    c.write("x", std::vector<double>{1.0});
    f.group("a").write("z", std::vector<std::int32_t>{1, 2});
    f.group("/a/y");
  }
  const hdf5::File f = hdf5::File::open_read_only(path);
  CHECK(f.members() == std::vector<std::string>{"a"});
  CHECK(f.open_group("a").members() == std::vector<std::string>{"b", "y", "z"});
  CHECK(f.is_group("a/b/c"));
  CHECK_FALSE(f.is_dataset("a/b/c"));
  CHECK(f.is_dataset("a/b/c/x"));
  CHECK(f.contains("/a/b/c/x"));
  CHECK_FALSE(f.contains("a/q/r"));
  CHECK(f.open_group("a/b").open_dataset("c/x").path() == "/a/b/c/x");
}

TEST_CASE("hdf5: attributes on files, groups and datasets", "[hdf5]") {
  TempDir dir("hdf5");
  const std::string path = dir.file("attr.h5");
  {
    hdf5::File f = hdf5::File::create(path);
    f.set_attribute("program", "grainlab");
    f.set_attribute("units", std::string("SI"));
    f.set_attribute("empty", "");
    f.set_attribute("seed", std::int64_t(-1234567890123));
    f.set_attribute("count", 7);
    f.set_attribute("program", "grainlab 0.1");  // replaced
    hdf5::Group g = f.group("series");
    g.set_attribute("box", std::vector<double>{0.1, 0.2, 0.3});
    hdf5::Dataset d = g.write("t", std::vector<double>{0.0, 1.0});
    d.set_attribute("unit", "s");
    d.set_attribute("scale", 2.5);
    d.set_attribute("names", std::vector<std::string>{"step", "", "σ_v"});
  }
  const hdf5::File f = hdf5::File::open_read_only(path);
  CHECK(f.string_attribute("program") == "grainlab 0.1");
  CHECK(f.string_attribute("units") == "SI");
  CHECK(f.string_attribute("empty").empty());
  CHECK(f.int_attribute("seed") == -1234567890123);
  CHECK(f.int_attribute("count") == 7);
  CHECK(f.double_attribute("count") == 7.0);
  CHECK(f.has_attribute("units"));
  CHECK_FALSE(f.has_attribute("nope"));
  CHECK(f.attribute_names() == std::vector<std::string>{"count", "empty", "program", "seed", "units"});
  CHECK(f.open_group("series").double_array_attribute("box") == std::vector<double>{0.1, 0.2, 0.3});
  const hdf5::Dataset d = f.open_dataset("series/t");
  CHECK(d.string_attribute("unit") == "s");
  CHECK(d.double_attribute("scale") == 2.5);
  CHECK(d.string_array_attribute("names") == std::vector<std::string>{"step", "", "σ_v"});
  CHECK(d.string_array_attribute("unit") == std::vector<std::string>{"s"});
  // Wrong kind or missing: a clear message naming file, object and attribute.
  const std::string missing = error_of<std::invalid_argument>([&] { d.string_attribute("nope"); });
  CHECK(testing::contains(missing, "'nope'"));
  CHECK(testing::contains(missing, "/series/t"));
  CHECK(testing::contains(missing, path));
  CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.string_attribute("seed"); }), "not a string"));
  CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.int_attribute("program"); }), "string"));
  CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.open_group("series").double_attribute("box"); }),
                          "not a scalar"));
}

TEST_CASE("hdf5: an extendible table appended in three pieces reads back exactly", "[hdf5]") {
  TempDir dir("hdf5");
  const std::string path = dir.file("t.h5");
  std::vector<double> all;
  {
    hdf5::File f = hdf5::File::create(path);
    hdf5::Table t = f.create_table<double>("series", 3, 4);  // chunks of 4 rows: the pieces straddle chunks
    CHECK(t.rows() == 0);
    CHECK(t.cols() == 3);
    const std::vector<double> one = {1.0, 2.0, 3.0};
    t.append_row(one);
    std::vector<double> block;
    for (int i = 0; i < 5 * 3; ++i) block.push_back(0.5 * i - 3.0);
    t.append_rows(block);
    t.append_rows(std::vector<double>{});  // no-op
    const std::vector<double> last = {7.0, 8.0, 9.0, 10.0, 11.0, 12.0};
    t.append_rows(last);
    CHECK(t.rows() == 8);
    all = one;
    all.insert(all.end(), block.begin(), block.end());
    all.insert(all.end(), last.begin(), last.end());

    CHECK(testing::contains(error_of<std::invalid_argument>([&] { t.append_row(std::vector<double>{1.0}); }),
                            "3 columns"));
    CHECK(testing::contains(error_of<std::invalid_argument>([&] { t.append_rows(std::vector<double>(4)); }),
                            "whole rows"));
    CHECK(testing::contains(error_of<std::invalid_argument>([&] { t.append_row(std::vector<std::int64_t>{1, 2, 3}); }),
                            "int64"));
    hdf5::Table ids = f.create_table<std::int64_t>("contacts/pairs", 2);
    ids.append_row(std::vector<std::int64_t>{4, 5});
    ids.append_rows(std::vector<std::int64_t>{6, 7, 8, 9});
  }
  {
    hdf5::File f = hdf5::File::open_read_write(path);  // a resumed run appends to the same table
    hdf5::Table t = f.open_table("series");
    t.append_row(std::vector<double>{-1.0, -2.0, -3.0});
    all.insert(all.end(), {-1.0, -2.0, -3.0});
    f.write("fixed", std::vector<double>{1.0, 2.0}, 1, 2);
    f.write("flat", std::vector<double>{1.0});
    CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.open_table("fixed"); }), "not an extendible table"));
    CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.open_table("flat"); }), "not a 2-D table"));
  }
  const hdf5::File f = hdf5::File::open_read_only(path);
  const hdf5::Array<double> a = f.read<double>("series");
  CHECK(a.dims == std::vector<std::size_t>{9, 3});
  CHECK(a.values == all);
  CHECK(f.read<std::int64_t>("contacts/pairs").values == std::vector<std::int64_t>{4, 5, 6, 7, 8, 9});
}

TEST_CASE("hdf5: a writer that dies without closing leaves every flushed row readable", "[hdf5]") {
  TempDir dir("hdf5");
  const std::string path = dir.file("crash.h5");
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    // The child writes, appends in pieces (each flushed) and leaves without closing anything.
    int status = 1;
    try {
      auto* f = new hdf5::File(hdf5::File::create(path));  // leaked on purpose
      f->set_attribute("program", "grainlab");
      auto* t = new hdf5::Table(f->create_table<double>("series", 2, 8));
      for (int i = 0; i < 20; ++i) t->append_row(std::vector<double>{double(i), 0.25 * i});
      t->append_rows(std::vector<double>{100.0, 101.0, 102.0, 103.0});
      status = 0;
    } catch (...) {
    }
    ::_exit(status);
  }
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  REQUIRE(testing::exit_code(status) == 0);
  const hdf5::File f = hdf5::File::open_read_only(path);
  CHECK(f.string_attribute("program") == "grainlab");
  const hdf5::Array<double> a = f.read<double>("series");
  REQUIRE(a.dims == std::vector<std::size_t>{22, 2});
  for (int i = 0; i < 20; ++i) {
    CHECK(a.values[2 * i] == double(i));
    CHECK(a.values[2 * i + 1] == 0.25 * i);
  }
  CHECK(a.values[40] == 100.0);
  CHECK(a.values[43] == 103.0);
}

TEST_CASE("hdf5: a pending file replaces the old one only when committed, and a killed writer leaves the old one",
          "[hdf5]") {
  TempDir dir("hdf5");
  const std::string path = dir.file("results.h5");
  auto write_version = [&](double v, bool commit) {
    hdf5::File f = hdf5::File::create_pending(path);
    f.write("value", std::vector<double>{v});
    if (commit) f.commit();
  };
  write_version(1.0, true);
  CHECK(hdf5::File::open_read_only(path).read<double>("value").values == std::vector<double>{1.0});
  // A writer that gives up (an exception unwinding it) leaves the committed file and no temporary behind.
  write_version(2.0, false);
  CHECK(hdf5::File::open_read_only(path).read<double>("value").values == std::vector<double>{1.0});
  auto entries = [&] {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir.path())) names.push_back(e.path().filename().string());
    return names;
  };
  CHECK(entries() == std::vector<std::string>{"results.h5"});
  // A writer killed (no destructors) in the middle: the complete old file is still there, readable.
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    auto* f = new hdf5::File(hdf5::File::create_pending(path));  // leaked on purpose
    f->write("value", std::vector<double>{3.0});
    f->flush();
    ::_exit(0);
  }
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  CHECK(hdf5::File::open_read_only(path).read<double>("value").values == std::vector<double>{1.0});
  write_version(4.0, true);
  CHECK(hdf5::File::open_read_only(path).read<double>("value").values == std::vector<double>{4.0});
  // commit() with a group still open would rename a file HDF5 still writes to: refused.
  hdf5::File f = hdf5::File::create_pending(path);
  hdf5::Group g = f.group("open");
  CHECK_THROWS_AS(f.commit(), std::logic_error);
  CHECK_THROWS_AS(hdf5::File::create(dir.file("plain.h5")).commit(), std::invalid_argument);
}

TEST_CASE("hdf5: errors name the file and the object", "[hdf5]") {
  TempDir dir("hdf5");
  const std::string path = dir.file("e.h5");
  CHECK(testing::contains(error_of<std::invalid_argument>([&] { hdf5::File::open_read_only(dir.file("none.h5")); }),
                          "none.h5"));
  testing::write_text(dir.file("not.h5"), "this is not HDF5");
  const std::string bad = error_of<std::runtime_error>([&] { hdf5::File::open_read_only(dir.file("not.h5")); });
  CHECK(testing::contains(bad, "not.h5"));
  CHECK(testing::contains(bad, "cannot open file"));
  CHECK(testing::contains(error_of<std::runtime_error>([&] { hdf5::File::create(dir.file("no/such/dir/x.h5")); }),
                          "cannot create file"));
  {
    hdf5::File f = hdf5::File::create(path);
    f.write("x", std::vector<double>{1.0});
    CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.write("x", std::vector<double>{2.0}); }),
                            "already exists"));
    CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.write("y", std::vector<double>(5), 2, 3); }),
                            "2 x 3"));
    CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.group("x/sub"); }), "not a group"));
    CHECK(testing::contains(error_of<std::invalid_argument>([&] { f.create_table<double>("t", 0); }), "column"));
  }
  hdf5::File f = hdf5::File::open_read_only(path);
  const std::string missing = error_of<std::invalid_argument>([&] { f.read<double>("a/b"); });
  CHECK(testing::contains(missing, "'/a/b'"));
  CHECK(testing::contains(missing, path));
  // A read-only file refuses writes with an HDF5 error, not a crash.
  const std::string ro = error_of<std::runtime_error>([&] { f.write("z", std::vector<double>{1.0}); });
  CHECK(testing::contains(ro, "'/z'"));
  CHECK(testing::contains(error_of<std::runtime_error>([&] { f.set_attribute("a", 1.0); }), "attribute 'a'"));
}

TEST_CASE("hdf5: a series table carries the column names and units of series.tsv", "[hdf5]") {
  TempDir dir("hdf5");
  const std::string path = dir.file("s.h5");
  const std::vector<SeriesColumn> columns = {{"step", "-"}, {"time", "s"}, {"p", "Pa"}};
  {
    hdf5::File f = hdf5::File::create(path);
    hdf5::Group out = f.group("run");
    hdf5::Table t = hdf5::create_series_table(out, "series", columns);
    t.append_row(std::vector<double>{0.0, 0.0, 1.0e5});
    t.append_row(std::vector<double>{10.0, 1.0e-6, 1.5e5});
  }
  const hdf5::File f = hdf5::File::open_read_only(path);
  const hdf5::Table t = f.open_table("run/series");
  CHECK(t.string_array_attribute("columns") == std::vector<std::string>{"step", "time", "p"});
  CHECK(t.string_array_attribute("units") == std::vector<std::string>{"-", "s", "Pa"});
  CHECK(t.read<double>().values == std::vector<double>{0.0, 0.0, 1.0e5, 10.0, 1.0e-6, 1.5e5});
}
