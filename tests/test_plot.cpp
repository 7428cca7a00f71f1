// Figures: the encoder gives a valid PNG (checked by an independent minimal decoder) and the same drawing as SVG,
// lines land where the axes put them (anti-aliased: within the line's half-width plus half a pixel diagonal),
// axes fit the data, text is a real font (descenders, Greek, sub/superscripts), ticks are 1-2-5 multiples or
// decades, NaN makes gaps, bad input throws.
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "runtime/output/csv.hpp"
#include "runtime/output/plot.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using namespace grainlab::plot;
using grainlab::testing::TempDir;

namespace {

std::uint32_t be32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v = (v << 8) | static_cast<unsigned char>(s[at + k]);
  return v;
}

struct DecodedPng {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // filter bytes removed (the encoder uses filter 0 only)
};

/// Minimal PNG checker: signature, chunk CRCs, IHDR, IDAT inflated to h * (1 + 3w) bytes, IEND last.
DecodedPng check_png(const std::string& png) {
  REQUIRE(png.size() > 8);
  REQUIRE(png.substr(0, 8) == std::string("\x89PNG\r\n\x1a\n", 8));
  DecodedPng out;
  std::string idat;
  std::size_t at = 8;
  std::string last;
  bool first = true;
  while (at < png.size()) {
    REQUIRE(at + 12 <= png.size());
    const std::uint32_t len = be32(png, at);
    REQUIRE(at + 12 + len <= png.size());
    const std::string type = png.substr(at + 4, 4);
    const std::string body = png.substr(at + 4, 4 + len);
    const auto crc = static_cast<std::uint32_t>(
        crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size())));
    CHECK(crc == be32(png, at + 8 + len));
    if (first) {
      REQUIRE(type == "IHDR");
      REQUIRE(len == 13);
      out.width = be32(png, at + 8);
      out.height = be32(png, at + 12);
      CHECK(png[at + 16] == 8);  // bit depth
      CHECK(png[at + 17] == 2);  // RGB
      first = false;
    }
    if (type == "IDAT") idat += png.substr(at + 8, len);
    last = type;
    at += 12 + len;
  }
  CHECK(last == "IEND");
  const std::size_t expected = static_cast<std::size_t>(out.height) * (1 + 3 * static_cast<std::size_t>(out.width));
  std::vector<std::uint8_t> raw(expected + 16);
  uLongf raw_size = static_cast<uLongf>(raw.size());
  REQUIRE(uncompress(raw.data(), &raw_size, reinterpret_cast<const Bytef*>(idat.data()), static_cast<uLong>(idat.size())) ==
          Z_OK);
  REQUIRE(raw_size == expected);
  for (std::uint32_t y = 0; y < out.height; ++y) {
    const std::size_t row = y * (1 + 3 * static_cast<std::size_t>(out.width));
    CHECK(raw[row] == 0);
    out.rgb.insert(out.rgb.end(), raw.begin() + row + 1, raw.begin() + row + 1 + 3 * out.width);
  }
  return out;
}

bool is_125_step(double step) {
  const double lead = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
  return std::abs(lead - 1) < 1e-9 || std::abs(lead - 2) < 1e-9 || std::abs(lead - 5) < 1e-9;
}

/// Colours within `tol` per channel (anti-aliased edges and cairo's coverage rounding).
bool near(Rgb a, Rgb b, int tol = 6) {
  return std::abs(a.r - b.r) <= tol && std::abs(a.g - b.g) <= tol && std::abs(a.b - b.b) <= tol;
}

/// Rows [first, last] that hold a pixel darker than mid-grey, or {-1, -1}.
std::pair<int, int> inked_rows(const Canvas& c) {
  int first = -1, last = -1;
  for (int y = 0; y < c.height(); ++y)
    for (int x = 0; x < c.width(); ++x)
      if (c.pixel(x, y).r < 128) {
        if (first < 0) first = y;
        last = y;
        break;
      }
  return {first, last};
}

template <class F>
std::string invalid(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  FAIL_CHECK("expected std::invalid_argument");
  return "";
}

}  // namespace

TEST_CASE("plot: the PNG encoder writes a valid file that decodes to the canvas", "[plot]") {
  Canvas c(37, 11, Rgb{10, 20, 30});  // odd sizes: no row padding assumptions
  c.set_pixel(0, 0, Rgb{255, 0, 0});
  c.set_pixel(36, 10, Rgb{0, 255, 0});
  c.fill_rect({5, 2, 9, 6}, Rgb{1, 2, 3});
  const DecodedPng d = check_png(c.encode_png());
  CHECK(d.width == 37);
  CHECK(d.height == 11);
  CHECK(d.rgb == c.rgb());

  TempDir dir("plot");
  const std::string path = dir.file("c.png");
  c.write_png(path);
  CHECK(testing::read_text(path) == c.encode_png());
  CHECK_FALSE(std::filesystem::exists(path + ".tmp"));

  // save: the PNG and its vector twin beside it.
  c.save(dir.file("d.png"));
  CHECK(testing::read_text(dir.file("d.png")) == c.encode_png());
  const std::string svg = testing::read_text(dir.file("d.svg"));
  CHECK(testing::contains(svg, "<svg"));
  CHECK(testing::contains(svg, "width=\"37"));
  CHECK(svg_path_for("/a/b/q_axial_strain.png") == "/a/b/q_axial_strain.svg");
  // Move assignment takes the drawing over (and releases the one it replaces).
  Canvas other(3, 4, black);
  other = Canvas(37, 11, Rgb{10, 20, 30});
  CHECK(other.width() == 37);
  CHECK(other.height() == 11);
  CHECK(other.pixel(36, 10) == (Rgb{10, 20, 30}));
  CHECK(testing::contains(invalid([] { svg_path_for("figure.pdf"); }), "must end in .png"));
}

TEST_CASE("plot: a line from (0,0) to (1,1) covers the diagonal of the plot area and nothing else there", "[plot]") {
  LinePlot p;
  p.x_range(0, 1).y_range(0, 1).legend(LegendPosition::none).add_line("diag", {0.0, 1.0}, {0.0, 1.0});
  const Canvas c = p.render();
  const Rect a = p.plot_area({0, 0, c.width(), c.height()});
  REQUIRE(a.width() > 100);
  REQUIRE(a.height() > 100);
  // (0,0) maps to the centre of the bottom-left pixel of the area, (1,1) to the centre of the top-right one.
  const double x0 = a.x0 + 0.5, y0 = a.y1 - 0.5, x1 = a.x1 - 0.5, y1 = a.y0 + 0.5;
  const double dx = x1 - x0, dy = y1 - y0, len = std::hypot(dx, dy);
  int on = 0;
  for (int y = a.y0; y < a.y1; ++y)
    for (int x = a.x0; x < a.x1; ++x) {
      const double dist = std::abs((x + 0.5 - x0) * dy - (y + 0.5 - y0) * dx) / len;
      const bool coloured = c.pixel(x, y) != white;
      if (dist <= 0.7) {
        CHECK(coloured);
        on += coloured;
      } else if (dist > 1.8) {  // 2 px wide: half-width 1 plus half a pixel diagonal 0.71 may be touched
        if (coloured) FAIL_CHECK("pixel (" << x << ", " << y << ") off the diagonal is drawn, distance " << dist);
      }
    }
  CHECK(on >= std::max(a.width(), a.height()));
  CHECK(near(c.pixel(a.x0, a.y1 - 1), palette(0)));  // the first series has the first palette colour
  // The frame is just outside the area, black.
  CHECK(c.pixel(a.x0 - 1, (a.y0 + a.y1) / 2) == black);
  CHECK(c.pixel((a.x0 + a.x1) / 2, a.y1) == black);
}

TEST_CASE("plot: linear ticks are 1-2-5 multiples covering the range", "[plot]") {
  struct Case {
    double lo, hi;
  };
  for (const Case k : {Case{0.0, 1.0}, Case{0.0, 0.2}, Case{-3.7, 12.2}, Case{1.0e5, 3.5e5}, Case{0.0013, 0.0061},
                       Case{-1e-7, 0.0}, Case{42.0, 42.0}, Case{0.0, 0.0}, Case{0.3, 0.30000001}}) {
    INFO("range [" << k.lo << ", " << k.hi << "]");
    const Ticks t = linear_ticks(k.lo, k.hi, 7, true);
    CHECK(is_125_step(t.step));
    CHECK(t.lo <= k.lo);
    CHECK(t.hi >= k.hi);
    CHECK(t.lo < t.hi);
    REQUIRE(t.major.size() >= 2);
    CHECK(t.major.size() <= 7);
    CHECK(t.major.front() == Approx(t.lo).margin(1e-12 * t.step));
    CHECK(t.major.back() == Approx(t.hi).margin(1e-12 * t.step));
    for (std::size_t i = 0; i < t.major.size(); ++i) {
      CHECK(t.major[i] / t.step == Approx(std::round(t.major[i] / t.step)).margin(1e-9));
      if (i > 0) CHECK(t.major[i] - t.major[i - 1] == Approx(t.step));
    }
    CHECK(t.minor.empty());
  }
  const Ticks u = linear_ticks(0.0, 1.0, 7, true);
  CHECK(u.step == Approx(0.2));
  CHECK(u.major.size() == 6);
  // Fixed range: ticks inside it, range kept.
  const Ticks f = linear_ticks(-0.05, 0.93, 7, false);
  CHECK(f.lo == -0.05);
  CHECK(f.hi == 0.93);
  CHECK(f.major.front() >= -0.05);
  CHECK(f.major.back() <= 0.93);
  CHECK(is_125_step(f.step));
  // Labels follow the step.
  CHECK(tick_label(0.30000000000000004, 0.1) == "0.3");
  CHECK(tick_label(-2.0, 1.0) == "-2");
  CHECK(tick_label(2.5e6, 5e5) == "2.5e6");
  CHECK(tick_label(2e-5, 1e-5) == "2e-5");
  CHECK(tick_label(0.0, 0.1) == "0");
}

TEST_CASE("plot: log axis ticks sit at decades", "[plot]") {
  const Ticks t = log_ticks(3.2e3, 4.1e5);
  CHECK(t.lo == 1e3);
  CHECK(t.hi == 1e6);
  REQUIRE(t.major.size() == 4);
  for (std::size_t i = 0; i < t.major.size(); ++i) CHECK(t.major[i] == Approx(std::pow(10.0, 3 + int(i))));
  CHECK(t.minor.size() == 3 * 8);  // 2…9 in each of the three decades
  CHECK(t.minor.front() == Approx(2e3));
  const Ticks one = log_ticks(5.0, 5.0);  // inside one decade: widened to it
  CHECK(one.lo == 1.0);
  CHECK(one.hi == 10.0);
  const Ticks wide = log_ticks(1e-10, 1e10);  // 20 decades: every third labelled
  CHECK(wide.step == 3);
  CHECK(wide.major.size() <= 8);
  for (double v : wide.major) CHECK(std::log10(v) == Approx(std::round(std::log10(v))).margin(1e-12));
  // A plot on a log axis draws and decades appear as ticks.
  LinePlot p;
  p.log_x().add_line("e", {1e4, 1e5, 1e6}, {0.70, 0.65, 0.60});
  CHECK(p.x_ticks().major == std::vector<double>{1e4, 1e5, 1e6});
  check_png(p.render().encode_png());
}

TEST_CASE("plot: NaN points are gaps, not drawn", "[plot]") {
  LinePlot p;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  p.x_range(0, 4).y_range(0, 1).legend(LegendPosition::none);
  p.add_line("gappy", {0.0, 1.0, 2.0, 3.0, 4.0}, {0.5, 0.5, nan, 0.5, 0.5});
  const Canvas c = p.render();
  const Rect a = p.plot_area({0, 0, c.width(), c.height()});
  const int mid_row = static_cast<int>(std::floor(a.y1 - 0.5 - 0.5 * (a.height() - 1)));
  const auto col = [&](double x) { return static_cast<int>(std::floor(a.x0 + 0.5 + x / 4.0 * (a.width() - 1))); };
  CHECK(c.pixel(col(0.5), mid_row) != white);
  CHECK(c.pixel(col(3.5), mid_row) != white);
  for (double x : {1.3, 1.5, 2.0, 2.5, 2.7}) {
    INFO("x = " << x);
    CHECK(c.pixel(col(x), mid_row) == white);
  }
  // NaN does not enter the automatic range either.
  LinePlot q;
  q.add_line("r", {0.0, nan, 10.0}, {1.0, 1e9, 2.0});
  CHECK(q.y_ticks().hi < 10.0);
  CHECK(q.x_ticks().hi == Approx(10.3));  // the data range plus 3 % on each side
  CHECK(q.x_ticks().lo == Approx(-0.3));
}

TEST_CASE("plot: automatic axes fit the data", "[plot]") {
  LinePlot p;
  p.add_line("q", {0.0, 5.0, 20.0}, {0.0, 1180.0, 700.0});
  const Ticks y = p.y_ticks(), x = p.x_ticks();
  CHECK(y.lo == Approx(-0.03 * 1180.0));
  CHECK(y.hi == Approx(1.03 * 1180.0));
  CHECK(y.major.front() == 0.0);
  CHECK(y.major.back() == Approx(1200.0));  // 1200 lies inside 1.03 × 1180
  CHECK(is_125_step(y.step));
  CHECK(x.lo == Approx(-0.6));
  CHECK(x.hi == Approx(20.6));
  CHECK(x.major.back() == Approx(20.0));
}

TEST_CASE("plot: text is a real font with descenders, Greek letters and sub/superscripts", "[plot]") {
  const auto ink = [](const std::string& s) {
    Canvas c(220, 90);
    c.text(10, 10, s, black, 40.0);
    return inked_rows(c);
  };
  const auto plain = ink("ab"), descending = ink("gq");
  REQUIRE(plain.first >= 0);
  REQUIRE(descending.first >= 0);
  CHECK(descending.second >= plain.second + 5);  // g and q reach below the baseline
  // γ is its own glyph, not a v.
  Canvas gamma(60, 60), vee(60, 60);
  gamma.text(10, 5, "γ", black, 40.0);
  vee.text(10, 5, "v", black, 40.0);
  CHECK(gamma.rgb() != vee.rgb());
  CHECK(inked_rows(gamma).second > inked_rows(vee).second + 3);  // γ has a tail below the baseline
  // Markup: "_{v}" is a smaller subscript; an underscore without braces is text.
  CHECK(Canvas::text_width("σ_{v}", 20) < Canvas::text_width("σv", 20));
  CHECK(Canvas::text_width("σ_{v}", 20) > Canvas::text_width("σ", 20));
  CHECK(Canvas::text_width("dense_300kPa", 20) > Canvas::text_width("dense300kPa", 20));
  const auto sub = ink("x_{2}"), sup = ink("x^{2}");
  CHECK(sub.second > sup.second);  // the subscript reaches lower than the superscript
  CHECK(sup.first < sub.first);    // and the superscript higher
  CHECK(Canvas::text_height(30) > Canvas::text_height(15));
}

TEST_CASE("plot: the colour map runs from viridis' dark violet to its yellow", "[plot]") {
  CHECK(colour_map(0.0) == Rgb{68, 1, 84});
  CHECK(colour_map(1.0) == Rgb{253, 231, 37});
  const Rgb mid = colour_map(0.5);
  CHECK(mid == Rgb{33, 145, 140});
  CHECK(testing::contains(invalid([] { colour_map(1.5); }), "colour map position"));
  CHECK(testing::contains(invalid([] { SegmentPlot().colour_bar("", 0, 1); }), "colour bar"));
  CHECK(testing::contains(invalid([] { SegmentPlot().colour_bar("F", 1, 1); }), "colour bar"));
}

TEST_CASE("plot: an empty plot still has axes and a valid PNG", "[plot]") {
  LinePlot p;
  p.title("empty").x_label("ε_a", "-").y_label("q", "Pa");
  const Canvas c = p.render();
  const DecodedPng d = check_png(c.encode_png());
  CHECK(d.width == 800);
  CHECK(d.height == 600);
  const Rect a = p.plot_area({0, 0, 800, 600});
  CHECK(c.pixel(a.x0 - 1, a.y0 + 10) == black);  // frame
  CHECK(c.pixel(a.x0 + 10, a.y0 + 10) == white);
  CHECK(p.x_ticks().major.size() >= 2);
  LinePlot with_empty_series;
  with_empty_series.add_line("none", {}, {});
  check_png(with_empty_series.render().encode_png());
}

TEST_CASE("plot: bad input throws", "[plot]") {
  CHECK(testing::contains(invalid([] { Canvas(0, 10); }), "canvas of 0 x 10"));
  CHECK(testing::contains(invalid([] { Canvas(10, -1); }), "canvas"));
  CHECK(testing::contains(invalid([] { log_ticks(0.0, 10.0); }), "log axis"));
  CHECK(testing::contains(invalid([] { log_ticks(-5.0, -1.0); }), "log axis"));
  CHECK(testing::contains(invalid([] { LinePlot().log_x().x_range(-1, 10).render(); }), "log axis"));
  CHECK(testing::contains(invalid([] { LinePlot().log_x().add_line("s", {0.0, 1.0}, {1, 2}).render(); }),
                          "series 's'"));
  CHECK(testing::contains(invalid([] { LinePlot().add_line("s", {0.0, 1.0}, {1.0}); }), "x has 2 values, y has 1"));
  CHECK(testing::contains(invalid([] { LinePlot().x_range(1, 1); }), "x range"));
  CHECK(testing::contains(
      invalid([] { LinePlot().add_line("s", {0.0, std::numeric_limits<double>::infinity()}, {1, 2}).render(); }),
      "infinite"));
  CHECK(testing::contains(invalid([] { LinePlot().size(60, 40).render(); }), "no room"));
  CHECK(testing::contains(invalid([] { linear_ticks(1.0, 0.0); }), "lo <= hi"));
  CHECK(testing::contains(invalid([] { grey(1.5); }), "grey level"));
  CHECK(testing::contains(invalid([] { FigureGrid(1, 2).panel(0, 2); }), "panel (0, 2)"));
}

TEST_CASE("plot: legend, markers, panels and segment plots render", "[plot]") {
  LinePlot p;
  p.x_range(0, 1).y_range(0, 1).legend(LegendPosition::top_left);
  p.add_line("rising", {0.0, 1.0}, {0.0, 1.0}).add_markers("data", {0.9}, {0.1});
  const Canvas c = p.render();
  const Rect a = p.plot_area({0, 0, c.width(), c.height()});
  CHECK(c.pixel(a.x0 + 10, a.y0 + 10) != white);  // legend frame in the top-left corner
  const int mx = static_cast<int>(std::floor(a.x0 + 0.5 + 0.9 * (a.width() - 1)));
  const int my = static_cast<int>(std::floor(a.y1 - 0.5 - 0.1 * (a.height() - 1)));
  CHECK(near(c.pixel(mx, my), palette(1)));
  // Automatic placement avoids the curve: a rising line leaves the top-left and bottom-right corners free.
  LinePlot q;
  q.add_line("up", {0.0, 1.0}, {0.0, 1.0});
  const Canvas cq = q.render();
  const Rect aq = q.plot_area({0, 0, cq.width(), cq.height()});
  CHECK(cq.pixel(aq.x1 - 11, aq.y0 + 10) == white);  // not top right (the curve ends there)

  FigureGrid g(1, 2, 400, 300);
  g.panel(0, 0).add_line("q", {0, 1, 2}, {0, 2, 1});
  g.panel(0, 1).add_line("ε_v", {0, 1, 2}, {0, -1, 1});
  const DecodedPng d = check_png(g.render().encode_png());
  CHECK(d.width == 800);
  CHECK(d.height == 300);

  SegmentPlot s;
  s.bounds(0, 2, 0, 1).add(0, 0.5, 2, 0.5, 3, black);
  const Canvas cs = s.render();
  const Rect as = s.plot_area({0, 0, cs.width(), cs.height()});
  CHECK(std::abs(as.width() - 1 - 2 * (as.height() - 1)) <= 1);  // equal aspect ratio
  CHECK(cs.pixel((as.x0 + as.x1) / 2, (as.y0 + as.y1) / 2) == black);
  CHECK(cs.pixel((as.x0 + as.x1) / 2, as.y0 + 5) == white);
  CHECK(s.segment_count() == 1);
  // A colour bar right of the data area: the top of the scale is yellow, the bottom violet.
  SegmentPlot bar;
  bar.bounds(0, 2, 0, 1).colour_bar("F_{n} / ⟨F_{n}⟩", 1, 6).add(0, 0.5, 2, 0.5, 3, colour_map(1.0));
  const Canvas cb = bar.render();
  const Rect ab = bar.plot_area({0, 0, cb.width(), cb.height()});
  CHECK(ab.x1 < cb.width() - 100);  // room kept for the bar
  const Rgb top = cb.pixel(ab.x1 + 33, ab.y0 + 1), bottom = cb.pixel(ab.x1 + 33, ab.y1 - 2);
  CHECK(near(top, colour_map(1.0), 12));
  CHECK(near(bottom, colour_map(0.0), 12));
  CHECK(testing::contains(invalid([] { SegmentPlot().add(0, std::nan(""), 1, 1, 1, black); }), "non-finite"));
}

TEST_CASE("csv: header with units, exact doubles, NaN as an empty field", "[plot][csv]") {
  TempDir dir("csv");
  const std::string path = dir.file("q.csv");
  write_csv(path, {{"eps_a", "-"}, {"q", "Pa"}, {"note, quoted", ""}},
            {{0.0, 1.0 / 3.0, -2.0}, {0.01, std::numeric_limits<double>::quiet_NaN(), 5e-300}});
  CHECK(testing::read_text(path) == "eps_a [-],q [Pa],\"note, quoted\"\n0,0.33333333333333331,-2\n0.01,,5e-300\n");
  CHECK(std::stod("0.33333333333333331") == 1.0 / 3.0);
  CHECK(testing::contains(invalid([&] { write_csv(path, {{"a", "-"}}, {{1.0, 2.0}}); }), "row 0 has 2 values for 1"));
}
