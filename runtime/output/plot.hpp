#pragma once
/// @file plot.hpp
/// @brief Figures without Python, drawn with Cairo: a Canvas (anti-aliased lines, markers, rectangles, text in
/// DejaVu Sans with sub/superscripts, also vertical) that writes an 8-bit RGB PNG and the same drawing as SVG,
/// and on top LinePlot (stress–strain curves: 1-2-5 ticks on axes fitted to the data, optional log x axis,
/// legend), FigureGrid (panels side by side) and SegmentPlot (force chains: world→pixel with equal aspect,
/// per-segment width and colour, an optional colour bar).
///
/// Text is UTF-8 (Greek, primes, degree signs as they are); "_{...}" and "^{...}" are subscript and superscript,
/// nothing else is markup. Pixel coordinates: x to the right, y downwards, pixel (i, j) covers
/// [i, i+1) × [j, j+1), its centre is (i + 0.5, j + 0.5). Bad input (zero-size canvas, a log axis over
/// non-positive values, mismatched x/y lengths) throws std::invalid_argument; NaN data points are gaps.
#include <cstdint>
#include <string>
#include <vector>

typedef struct _cairo_surface cairo_surface_t;
typedef struct _cairo cairo_t;

namespace grainlab::plot {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb& o) const { return r == o.r && g == o.g && b == o.b; }
  bool operator!=(const Rgb& o) const { return !(*this == o); }
};
inline constexpr Rgb white{255, 255, 255};
inline constexpr Rgb black{0, 0, 0};
/// Grey level in [0, 1] (0 black, 1 white); throws outside.
Rgb grey(double level);
/// Colour i of the fixed 10-colour palette (matplotlib's "tab10"), cycling.
Rgb palette(std::size_t i);
/// Sequential colour map (matplotlib's "viridis"): t in [0, 1] from dark violet to yellow; throws outside.
Rgb colour_map(double t);
/// The SVG written beside a figure: "dir/q.png" → "dir/q.svg" (throws unless the path ends in .png).
std::string svg_path_for(const std::string& png_path);

/// Integer pixel rectangle [x0, x1) × [y0, y1).
struct Rect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
};

enum class Marker { circle, square, diamond, triangle };
enum class Align { start, centre, end };

class Canvas {
 public:
  /// width × height pixels (each in 1 … 16384) filled with `background`. Drawing is recorded, so the same
  /// canvas rasterises to PNG and writes as vector SVG.
  Canvas(int width, int height, Rgb background = white);
  ~Canvas();
  Canvas(Canvas&&) noexcept;
  Canvas& operator=(Canvas&&) noexcept;
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;

  int width() const { return w_; }
  int height() const { return h_; }
  Rgb pixel(int x, int y) const;  ///< of the rasterised drawing; throws std::out_of_range outside
  const std::vector<std::uint8_t>& rgb() const;  ///< rasterised, row-major, 3 bytes a pixel

  /// Drawing is limited to the clip rectangle (the whole canvas by default).
  void set_clip(const Rect& r);
  void reset_clip();

  void set_pixel(int x, int y, Rgb c);
  void fill_rect(const Rect& r, Rgb c);
  void stroke_rect(const Rect& r, Rgb c, int width_px = 1);  ///< outline drawn inside r
  /// Segment between points in pixel coordinates, `width_px` wide, round caps, anti-aliased.
  void line(double x0, double y0, double x1, double y1, Rgb c, double width_px = 1.0);
  /// Connected line through the points (round joins and caps).
  void polyline(const std::vector<double>& x, const std::vector<double>& y, Rgb c, double width_px = 1.0);
  /// Filled marker centred on (x, y); `size_px` is the diameter (circle) or edge length (others).
  void marker(double x, double y, Marker m, double size_px, Rgb c);

  /// Text with its anchor at (x, y), aligned horizontally and vertically (start = left / top of the font's
  /// box); `size_px` is the font size. Vertical text reads bottom to top (rotated 90° counter-clockwise).
  void text(double x, double y, const std::string& s, Rgb c, double size_px = 15.0, Align h = Align::start,
            Align v = Align::start);
  void text_vertical(double x, double y, const std::string& s, Rgb c, double size_px = 15.0,
                     Align along = Align::centre, Align across = Align::centre);
  static double text_width(const std::string& s, double size_px = 15.0);  ///< px, markup applied
  static double text_height(double size_px = 15.0);                       ///< px, ascent + descent

  /// PNG file content (8-bit RGB, zlib-deflated, no interlace).
  std::string encode_png() const;
  /// SVG file content of the same drawing (vector: lines, markers and glyph outlines).
  std::string encode_svg() const;
  /// Write the PNG so readers see the old file or the new one, never half (temp file + rename).
  void write_png(const std::string& path) const;
  /// The PNG at `png_path` and the SVG beside it (svg_path_for), each written atomically.
  void save(const std::string& png_path) const;

 private:
  void draw_text(double x, double y, const std::string& s, Rgb c, double size_px, Align h, Align v, bool vertical);
  int w_, h_;
  cairo_surface_t* surface_ = nullptr;  // recording surface: the drawing, replayed to raster or SVG
  cairo_t* cr_ = nullptr;
  bool clipped_ = false;
  mutable std::vector<std::uint8_t> raster_;
  mutable bool raster_current_ = false;
};

/// Ticks of an axis: the (possibly widened) range and the tick values in it.
struct Ticks {
  double lo = 0.0, hi = 1.0;
  double step = 0.0;           ///< linear: 1, 2 or 5 × 10^k; log: decades between major ticks
  std::vector<double> major;   ///< labelled ticks, ascending
  std::vector<double> minor;   ///< log axes: 2…9 × 10^k inside the range (empty for linear axes)
};
/// Linear ticks with a 1-2-5 step giving at most `max_ticks` ticks. With `widen`, the range grows to the
/// enclosing tick multiples (automatic ranges); otherwise ticks are the multiples inside [lo, hi]. A zero-width
/// range is widened around its value. Throws for non-finite input or lo > hi.
Ticks linear_ticks(double lo, double hi, int max_ticks = 7, bool widen = true);
/// Decade ticks 10^k (every `step` decades so at most ~8 are labelled); with `widen` the range grows to whole
/// decades. Throws unless 0 < lo <= hi.
Ticks log_ticks(double lo, double hi, bool widen = true);
/// Tick label for a linear tick (digits fixed by the step, exponent form for very large or small values).
std::string tick_label(double value, double step);

/// One curve. x and y of equal length; NaN in either makes a gap.
struct Series {
  std::string name;            ///< legend entry ("" keeps it out of the legend)
  std::vector<double> x, y;
  bool line = true;            ///< connect points
  bool markers = false;        ///< draw a marker at each point (measured data: line = false, markers = true)
  Marker marker = Marker::circle;
  double line_width = 2.0;     ///< px
  double marker_size = 7.0;    ///< px
  int colour = -1;             ///< palette index, -1: next colour in order of series
};

enum class LegendPosition { automatic, none, top_left, top_right, bottom_left, bottom_right };

/// A 2-D line plot. Set what you need, then render or save.
class LinePlot {
 public:
  LinePlot& title(const std::string& t);
  /// Axis label; a non-empty unit is shown in brackets: "σ'_v [kPa]".
  LinePlot& x_label(const std::string& label, const std::string& unit = "");
  LinePlot& y_label(const std::string& label, const std::string& unit = "");
  LinePlot& add(Series s);
  LinePlot& add_line(const std::string& name, std::vector<double> x, std::vector<double> y);
  LinePlot& add_markers(const std::string& name, std::vector<double> x, std::vector<double> y);
  LinePlot& log_x(bool on = true);
  LinePlot& x_range(double lo, double hi);  ///< fixed range (no widening); throws if lo >= hi
  LinePlot& y_range(double lo, double hi);
  LinePlot& legend(LegendPosition p);
  LinePlot& grid(bool on = true);           ///< light grid lines at the major ticks (off by default)
  LinePlot& size(int width, int height);    ///< default 800 × 600 px

  /// The axes as they will be drawn (validates the data: throws for mismatched lengths, infinite values, or
  /// x <= 0 on a log axis).
  Ticks x_ticks() const;
  Ticks y_ticks() const;
  /// Pixel rectangle of the data area inside a panel of the given size.
  Rect plot_area(const Rect& panel) const;
  Canvas render() const;
  void render_into(Canvas& canvas, const Rect& panel) const;
  void save(const std::string& png_path) const;  ///< PNG and SVG (Canvas::save)

 private:
  std::string title_, x_label_, y_label_;
  std::vector<Series> series_;
  bool log_x_ = false, grid_ = false;
  bool fixed_x_ = false, fixed_y_ = false;
  double x_lo_ = 0, x_hi_ = 1, y_lo_ = 0, y_hi_ = 1;
  LegendPosition legend_ = LegendPosition::automatic;
  int width_ = 800, height_ = 600;
};

/// Panels in a grid (e.g. q–ε_a and ε_v–ε_a side by side), each panel_width × panel_height px.
class FigureGrid {
 public:
  FigureGrid(int rows, int cols, int panel_width = 640, int panel_height = 480);
  LinePlot& panel(int row, int col);
  Canvas render() const;
  void save(const std::string& png_path) const;  ///< PNG and SVG (Canvas::save)

 private:
  int rows_, cols_, pw_, ph_;
  std::vector<LinePlot> panels_;
};

/// Segments in world coordinates with equal aspect ratio (force chains in a slice, contact networks).
class SegmentPlot {
 public:
  SegmentPlot& title(const std::string& t);
  SegmentPlot& x_label(const std::string& label, const std::string& unit = "");
  SegmentPlot& y_label(const std::string& label, const std::string& unit = "");
  /// World window; default: the bounding box of the segments. Throws if lo >= hi.
  SegmentPlot& bounds(double x_lo, double x_hi, double y_lo, double y_hi);
  SegmentPlot& size(int width, int height);  ///< default 800 × 800 px
  /// One segment from (x0, y0) to (x1, y1) in world units, width in px. Throws for non-finite coordinates.
  SegmentPlot& add(double x0, double y0, double x1, double y1, double width_px, Rgb colour);
  /// A vertical colour bar right of the data: colour_map(0…1) labelled lo…hi (what the segment colours mean).
  SegmentPlot& colour_bar(const std::string& label, double lo, double hi);
  std::size_t segment_count() const { return seg_.size(); }

  /// Data area (equal scale in x and y) inside a panel, and the world → pixel map for it.
  Rect plot_area(const Rect& panel) const;
  Canvas render() const;
  void save(const std::string& png_path) const;  ///< PNG and SVG (Canvas::save)

 private:
  struct Seg {
    double x0, y0, x1, y1, width;
    Rgb colour;
  };
  std::string title_, x_label_, y_label_;
  std::vector<Seg> seg_;
  bool fixed_ = false;
  double x_lo_ = 0, x_hi_ = 1, y_lo_ = 0, y_hi_ = 1;
  std::string bar_;  // colour bar label ("" no bar)
  double bar_lo_ = 0, bar_hi_ = 1;
  int width_ = 800, height_ = 800;
  void world(double& x_lo, double& x_hi, double& y_lo, double& y_hi) const;
};

}  // namespace grainlab::plot
