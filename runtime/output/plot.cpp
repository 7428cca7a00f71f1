#include "runtime/output/plot.hpp"

#include <cairo-svg.h>
#include <cairo.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <utility>

#include "runtime/run_directory.hpp"

namespace grainlab::plot {

namespace {

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument("plot: " + what); }

// ---- text ----------------------------------------------------------------------------------------------------
// DejaVu Sans through fontconfig (Debian fonts-dejavu-core): Greek, primes, degree signs and super/subscript
// digits are all in it. Labels may carry "_{...}" (subscript) and "^{...}" (superscript); only the braced forms
// are markup, so run names such as "dense_300kPa" print as they are.

constexpr const char* font_family = "DejaVu Sans";
constexpr double script_scale = 0.7;  // size of a sub/superscript relative to the text

struct TextRun {
  std::string text;
  int level = 0;  // -1 subscript, 0 baseline, +1 superscript
};

std::vector<TextRun> parse_markup(const std::string& s) {
  std::vector<TextRun> runs(1);
  for (std::size_t i = 0; i < s.size(); ++i) {
    if ((s[i] == '_' || s[i] == '^') && i + 1 < s.size() && s[i + 1] == '{') {
      const std::size_t close = s.find('}', i + 2);
      if (close != std::string::npos) {
        runs.push_back({s.substr(i + 2, close - i - 2), s[i] == '_' ? -1 : 1});
        runs.push_back({});
        i = close;
        continue;
      }
    }
    runs.back().text += s[i];
  }
  return runs;
}

void set_font(cairo_t* cr, double size_px) {
  cairo_select_font_face(cr, font_family, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size_px);
}

/// A context on a 1×1 image, for measuring text outside any drawing (one per thread: cairo contexts are not shared).
cairo_t* measuring_context() {
  struct Scratch {
    cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_RGB24, 1, 1);
    cairo_t* cr = cairo_create(surface);
    ~Scratch() {
      cairo_destroy(cr);
      cairo_surface_destroy(surface);
    }
  };
  thread_local Scratch scratch;
  return scratch.cr;
}

double run_size(const TextRun& r, double size_px) { return r.level == 0 ? size_px : script_scale * size_px; }
double run_rise(const TextRun& r, double size_px) { return r.level < 0 ? 0.22 * size_px : r.level > 0 ? -0.38 * size_px : 0.0; }

double markup_width(cairo_t* cr, const std::vector<TextRun>& runs, double size_px) {
  double w = 0.0;
  for (const TextRun& r : runs) {
    if (r.text.empty()) continue;
    set_font(cr, run_size(r, size_px));
    cairo_text_extents_t e;
    cairo_text_extents(cr, r.text.c_str(), &e);
    w += e.x_advance;
  }
  return w;
}

struct FontBox {
  double ascent, descent;
};
FontBox font_box(cairo_t* cr, double size_px) {
  set_font(cr, size_px);
  cairo_font_extents_t f;
  cairo_font_extents(cr, &f);
  return {f.ascent, f.descent};
}

double aligned(double at, double extent, Align a) {
  return a == Align::start ? at : a == Align::centre ? at - 0.5 * extent : at - extent;
}

void set_colour(cairo_t* cr, Rgb c) { cairo_set_source_rgb(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0); }

cairo_status_t append_to_string(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

// ---- colours -------------------------------------------------------------------------------------------------

Rgb grey(double level) {
  if (!(level >= 0.0 && level <= 1.0)) bad("grey level " + std::to_string(level) + " outside [0, 1]");
  const auto v = static_cast<std::uint8_t>(std::lround(255.0 * level));
  return {v, v, v};
}

Rgb palette(std::size_t i) {
  static constexpr Rgb tab10[10] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44},   {214, 39, 40},  {148, 103, 189},
                                    {140, 86, 75},  {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}};
  return tab10[i % 10];
}

Rgb colour_map(double t) {
  if (!(t >= 0.0 && t <= 1.0)) bad("colour map position " + std::to_string(t) + " outside [0, 1]");
  // matplotlib's "viridis" at nine evenly spaced stops, linearly interpolated (perceptually ordered, prints in grey).
  static constexpr Rgb stops[9] = {{68, 1, 84},    {71, 45, 123},  {59, 82, 139},  {44, 114, 142}, {33, 145, 140},
                                   {40, 174, 128}, {94, 201, 98},  {173, 220, 48}, {253, 231, 37}};
  const double u = t * 8.0;
  const int k = std::min(7, static_cast<int>(u));
  const double f = u - k;
  const auto mix = [&](std::uint8_t a, std::uint8_t b) { return static_cast<std::uint8_t>(std::lround(a + f * (b - a))); };
  return {mix(stops[k].r, stops[k + 1].r), mix(stops[k].g, stops[k + 1].g), mix(stops[k].b, stops[k + 1].b)};
}

// ---- Canvas --------------------------------------------------------------------------------------------------

Canvas::Canvas(int width, int height, Rgb background) : w_(width), h_(height) {
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    bad("canvas of " + std::to_string(width) + " x " + std::to_string(height) + " px (each side must be 1 to 16384)");
  const cairo_rectangle_t extent{0.0, 0.0, static_cast<double>(w_), static_cast<double>(h_)};
  surface_ = cairo_recording_surface_create(CAIRO_CONTENT_COLOR, &extent);
  cr_ = cairo_create(surface_);
  cairo_set_line_join(cr_, CAIRO_LINE_JOIN_ROUND);
  set_colour(cr_, background);
  cairo_paint(cr_);
}

Canvas::~Canvas() {
  if (cr_) cairo_destroy(cr_);
  if (surface_) cairo_surface_destroy(surface_);
}

Canvas::Canvas(Canvas&& o) noexcept
    : w_(o.w_), h_(o.h_), surface_(o.surface_), cr_(o.cr_), clipped_(o.clipped_), raster_(std::move(o.raster_)),
      raster_current_(o.raster_current_) {
  o.surface_ = nullptr;
  o.cr_ = nullptr;
}

Canvas& Canvas::operator=(Canvas&& o) noexcept {  // swap: `o` destroys what this canvas held
  std::swap(w_, o.w_);
  std::swap(h_, o.h_);
  std::swap(surface_, o.surface_);
  std::swap(cr_, o.cr_);
  std::swap(clipped_, o.clipped_);
  std::swap(raster_, o.raster_);
  std::swap(raster_current_, o.raster_current_);
  return *this;
}

const std::vector<std::uint8_t>& Canvas::rgb() const {
  if (raster_current_) return raster_;
  cairo_surface_t* img = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w_, h_);
  cairo_t* cr = cairo_create(img);
  cairo_set_source_surface(cr, surface_, 0.0, 0.0);
  cairo_paint(cr);
  cairo_destroy(cr);
  cairo_surface_flush(img);
  const unsigned char* data = cairo_image_surface_get_data(img);
  const int stride = cairo_image_surface_get_stride(img);
  raster_.resize(3 * static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_));
  for (int y = 0; y < h_; ++y) {
    const auto* row = reinterpret_cast<const std::uint32_t*>(data + static_cast<std::size_t>(y) * stride);
    for (int x = 0; x < w_; ++x) {
      const std::uint32_t p = row[x];  // 0x00RRGGBB in native byte order
      const std::size_t i = 3 * (static_cast<std::size_t>(y) * w_ + x);
      raster_[i] = static_cast<std::uint8_t>(p >> 16);
      raster_[i + 1] = static_cast<std::uint8_t>(p >> 8);
      raster_[i + 2] = static_cast<std::uint8_t>(p);
    }
  }
  cairo_surface_destroy(img);
  raster_current_ = true;
  return raster_;
}

Rgb Canvas::pixel(int x, int y) const {
  if (x < 0 || y < 0 || x >= w_ || y >= h_) throw std::out_of_range("plot: pixel outside the canvas");
  const std::vector<std::uint8_t>& px = rgb();
  const std::size_t i = 3 * (static_cast<std::size_t>(y) * w_ + x);
  return {px[i], px[i + 1], px[i + 2]};
}

void Canvas::set_clip(const Rect& r) {
  reset_clip();
  cairo_save(cr_);
  cairo_rectangle(cr_, r.x0, r.y0, r.width(), r.height());
  cairo_clip(cr_);
  clipped_ = true;
}

void Canvas::reset_clip() {
  if (clipped_) cairo_restore(cr_);
  clipped_ = false;
}

void Canvas::set_pixel(int x, int y, Rgb c) { fill_rect({x, y, x + 1, y + 1}, c); }

void Canvas::fill_rect(const Rect& r, Rgb c) {
  raster_current_ = false;
  set_colour(cr_, c);
  cairo_rectangle(cr_, r.x0, r.y0, r.width(), r.height());
  cairo_fill(cr_);
}

void Canvas::stroke_rect(const Rect& r, Rgb c, int width_px) {
  const double w = std::max(1, width_px);
  raster_current_ = false;
  set_colour(cr_, c);
  cairo_set_line_width(cr_, w);
  cairo_rectangle(cr_, r.x0 + 0.5 * w, r.y0 + 0.5 * w, r.width() - w, r.height() - w);
  cairo_stroke(cr_);
}

void Canvas::line(double x0, double y0, double x1, double y1, Rgb c, double width_px) {
  if (!(std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1))) return;
  polyline({x0, x1}, {y0, y1}, c, width_px);
}

void Canvas::polyline(const std::vector<double>& x, const std::vector<double>& y, Rgb c, double width_px) {
  if (x.size() != y.size()) bad("polyline with " + std::to_string(x.size()) + " x and " + std::to_string(y.size()) + " y");
  if (x.empty()) return;
  raster_current_ = false;
  set_colour(cr_, c);
  cairo_set_line_width(cr_, std::max(width_px, 0.5));
  cairo_set_line_cap(cr_, CAIRO_LINE_CAP_ROUND);
  cairo_move_to(cr_, x[0], y[0]);
  if (x.size() == 1) cairo_line_to(cr_, x[0], y[0]);  // a dot (round caps)
  for (std::size_t k = 1; k < x.size(); ++k) cairo_line_to(cr_, x[k], y[k]);
  cairo_stroke(cr_);
}

void Canvas::marker(double x, double y, Marker m, double size_px, Rgb c) {
  if (!(std::isfinite(x) && std::isfinite(y))) return;
  raster_current_ = false;
  const double h = 0.5 * std::max(size_px, 1.0);
  set_colour(cr_, c);
  switch (m) {
    case Marker::circle: cairo_arc(cr_, x, y, h, 0.0, 2.0 * M_PI); break;
    case Marker::square: cairo_rectangle(cr_, x - h, y - h, 2.0 * h, 2.0 * h); break;
    case Marker::diamond:
      cairo_move_to(cr_, x, y - 1.2 * h);
      cairo_line_to(cr_, x + 1.2 * h, y);
      cairo_line_to(cr_, x, y + 1.2 * h);
      cairo_line_to(cr_, x - 1.2 * h, y);
      cairo_close_path(cr_);
      break;
    case Marker::triangle:  // apex up
      cairo_move_to(cr_, x, y - h);
      cairo_line_to(cr_, x + 1.1547 * h, y + h);
      cairo_line_to(cr_, x - 1.1547 * h, y + h);
      cairo_close_path(cr_);
      break;
  }
  cairo_fill(cr_);
}

double Canvas::text_width(const std::string& s, double size_px) {
  return markup_width(measuring_context(), parse_markup(s), size_px);
}

double Canvas::text_height(double size_px) {
  const FontBox f = font_box(measuring_context(), size_px);
  return f.ascent + f.descent;
}

void Canvas::draw_text(double x, double y, const std::string& s, Rgb c, double size_px, Align h, Align v, bool vertical) {
  raster_current_ = false;
  const std::vector<TextRun> runs = parse_markup(s);
  const FontBox f = font_box(cr_, size_px);
  const double w = markup_width(cr_, runs, size_px);
  cairo_save(cr_);
  cairo_translate(cr_, x, y);
  if (vertical) cairo_rotate(cr_, -0.5 * M_PI);  // reads bottom to top
  double pen = aligned(0.0, w, h);
  const double baseline = aligned(0.0, f.ascent + f.descent, v) + f.ascent;
  set_colour(cr_, c);
  for (const TextRun& r : runs) {
    if (r.text.empty()) continue;
    set_font(cr_, run_size(r, size_px));
    cairo_move_to(cr_, pen, baseline + run_rise(r, size_px));
    cairo_show_text(cr_, r.text.c_str());
    cairo_text_extents_t e;
    cairo_text_extents(cr_, r.text.c_str(), &e);
    pen += e.x_advance;
  }
  cairo_restore(cr_);
}

void Canvas::text(double x, double y, const std::string& s, Rgb c, double size_px, Align h, Align v) {
  draw_text(x, y, s, c, size_px, h, v, false);
}

void Canvas::text_vertical(double x, double y, const std::string& s, Rgb c, double size_px, Align along, Align across) {
  draw_text(x, y, s, c, size_px, along, across, true);
}

// ---- PNG and SVG ---------------------------------------------------------------------------------------------

namespace {
void put_u32(std::string& out, std::uint32_t v) {
  for (int k = 3; k >= 0; --k) out.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}

void put_chunk(std::string& out, const char type[4], const std::string& data) {
  put_u32(out, static_cast<std::uint32_t>(data.size()));
  std::string body(type, 4);
  body += data;
  out += body;
  put_u32(out, static_cast<std::uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()))));
}
}  // namespace

std::string Canvas::encode_png() const {
  const std::vector<std::uint8_t>& px = rgb();
  std::string raw;
  raw.reserve(static_cast<std::size_t>(h_) * (1 + 3 * static_cast<std::size_t>(w_)));
  for (int y = 0; y < h_; ++y) {
    raw.push_back('\0');  // filter 0: rows stored as they are
    raw.append(reinterpret_cast<const char*>(px.data()) + 3 * static_cast<std::size_t>(y) * w_, 3 * static_cast<std::size_t>(w_));
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(packed_size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(packed.data()), &packed_size, reinterpret_cast<const Bytef*>(raw.data()),
                static_cast<uLong>(raw.size()), 9) != Z_OK)
    throw std::runtime_error("plot: zlib could not compress the PNG image data");
  packed.resize(packed_size);
  std::string header;
  put_u32(header, static_cast<std::uint32_t>(w_));
  put_u32(header, static_cast<std::uint32_t>(h_));
  header += std::string("\x08\x02\x00\x00\x00", 5);  // 8-bit RGB, deflate, adaptive filtering, no interlace
  std::string png("\x89PNG\r\n\x1a\n", 8);
  put_chunk(png, "IHDR", header);
  put_chunk(png, "IDAT", packed);
  put_chunk(png, "IEND", "");
  return png;
}

std::string Canvas::encode_svg() const {
  std::string svg;
  cairo_surface_t* s = cairo_svg_surface_create_for_stream(append_to_string, &svg, w_, h_);
  cairo_svg_surface_set_document_unit(s, CAIRO_SVG_UNIT_PX);
  cairo_t* cr = cairo_create(s);
  cairo_set_source_surface(cr, surface_, 0.0, 0.0);
  cairo_paint(cr);
  cairo_destroy(cr);
  cairo_surface_finish(s);
  const cairo_status_t status = cairo_surface_status(s);
  cairo_surface_destroy(s);
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("plot: cairo could not write the SVG: ") + cairo_status_to_string(status));
  return svg;
}

void Canvas::write_png(const std::string& path) const { write_file_atomically(path, encode_png()); }

void Canvas::save(const std::string& png_path) const {
  write_png(png_path);
  write_file_atomically(svg_path_for(png_path), encode_svg());
}

std::string svg_path_for(const std::string& png_path) {
  const std::string ext = ".png";
  if (png_path.size() < ext.size() || png_path.compare(png_path.size() - ext.size(), ext.size(), ext) != 0)
    bad("figure path '" + png_path + "' must end in .png (its vector twin takes .svg)");
  return png_path.substr(0, png_path.size() - ext.size()) + ".svg";
}

// ---- ticks ---------------------------------------------------------------------------------------------------

namespace {
constexpr double tick_eps = 1e-9;  // relative slack when deciding whether a value is a tick multiple
double pow10i(int k) { return k >= 0 ? std::pow(10.0, k) : 1.0 / std::pow(10.0, -k); }
}  // namespace

Ticks linear_ticks(double lo, double hi, int max_ticks, bool widen) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi)
    bad("axis range [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (must be finite with lo <= hi)");
  if (max_ticks < 2) bad("max_ticks " + std::to_string(max_ticks) + " (must be >= 2)");
  if (hi == lo) {
    const double d = lo == 0.0 ? 1.0 : 0.1 * std::abs(lo);
    lo -= d;
    hi += d;
  }
  Ticks t;
  const int e0 = static_cast<int>(std::floor(std::log10((hi - lo) / max_ticks))) - 1;
  for (int e = e0; t.step == 0.0; ++e)
    for (int m : {1, 2, 5}) {
      const double step = m * pow10i(e);
      double klo = widen ? std::floor(lo / step + tick_eps) : std::ceil(lo / step - tick_eps);
      double khi = widen ? std::ceil(hi / step - tick_eps) : std::floor(hi / step + tick_eps);
      if (widen) {  // k * step rounds: make sure the widened range really covers [lo, hi]
        if (klo * step > lo) klo -= 1.0;
        if (khi * step < hi) khi += 1.0;
      }
      if (khi - klo + 1 <= max_ticks) {
        t.step = step;
        t.lo = widen ? klo * step : lo;
        t.hi = widen ? khi * step : hi;
        for (double k = klo; k <= khi; k += 1.0) t.major.push_back(k == 0.0 ? 0.0 : k * step);
        break;
      }
    }
  return t;
}

Ticks log_ticks(double lo, double hi, bool widen) {
  if (!(lo > 0.0) || !std::isfinite(hi) || lo > hi)
    bad("log axis range [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (a log axis needs 0 < lo <= hi)");
  int dlo = static_cast<int>(std::floor(std::log10(lo) + tick_eps));
  int dhi = static_cast<int>(std::ceil(std::log10(hi) - tick_eps));
  if (dhi == dlo) ++dhi;
  Ticks t;
  t.lo = widen ? pow10i(dlo) : lo;
  t.hi = widen ? pow10i(dhi) : hi;
  const int step = std::max(1, (dhi - dlo + 7) / 8);
  t.step = step;
  const auto inside = [&](double v) { return v >= t.lo * (1 - tick_eps) && v <= t.hi * (1 + tick_eps); };
  for (int k = dlo; k <= dhi; ++k) {
    const double v = pow10i(k);
    if (inside(v) && (k - dlo) % step == 0) t.major.push_back(v);
    else if (inside(v)) t.minor.push_back(v);
    if (step == 1)
      for (int m = 2; m <= 9; ++m)
        if (inside(m * v)) t.minor.push_back(m * v);
  }
  if (t.major.size() < 2) {  // a fixed range inside one decade: label the 1-2-5 values too
    for (double v : t.minor) {
      const double lead = v / pow10i(static_cast<int>(std::floor(std::log10(v) + tick_eps)));
      if (std::abs(lead - 2.0) < 1e-6 || std::abs(lead - 5.0) < 1e-6) t.major.push_back(v);
    }
    std::sort(t.major.begin(), t.major.end());
  }
  return t;
}

std::string tick_label(double value, double step) {
  if (value == 0.0) return "0";
  char buf[64];
  const double mag = std::abs(value);
  if (mag >= 1e5 || step < 1e-4) {
    const int digits = std::max(1, static_cast<int>(std::floor(std::log10(mag) + tick_eps)) -
                                       static_cast<int>(std::floor(std::log10(step) + tick_eps)) + 1);
    std::snprintf(buf, sizeof buf, "%.*g", std::min(digits, 15), value);
    std::string s = buf;  // "2.5e+06" -> "2.5e6", "1e-05" -> "1e-5"
    const std::size_t e = s.find('e');
    if (e != std::string::npos) {
      std::string exp = s.substr(e + 1);
      const bool neg = exp[0] == '-';
      exp = exp.substr(exp.find_first_not_of("+-0") == std::string::npos ? exp.size() - 1 : exp.find_first_not_of("+-0"));
      s = s.substr(0, e) + "e" + (neg ? "-" : "") + exp;
    }
    return s;
  }
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + tick_eps)));
  std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  return buf;
}

// ---- axes shared by LinePlot and SegmentPlot -------------------------------------------------------------------

namespace {
constexpr double label_px = 15.0;  // tick labels, axis labels, legend (font size in px)
constexpr double title_px = 18.0;
constexpr int tick_len = 6;
constexpr double axis_margin = 0.03;  // automatic ranges: the data span plus this fraction on each side
constexpr Rgb grid_colour{228, 228, 228};
constexpr int colour_bar_reserve = 110;  // px right of a segment plot's data area for its colour bar and labels

std::string with_unit(const std::string& label, const std::string& unit) {
  return unit.empty() ? label : label + " [" + unit + "]";
}

struct Labels {
  const std::string& title;
  const std::string& x;
  const std::string& y;
};

/// Data → pixel: the ends of a range map to the centres of the first and last pixel of the area.
struct Map {
  Rect a;
  double xlo, xhi, ylo, yhi;
  bool log_x;
  double px(double x) const {
    const double t = log_x ? (std::log10(x) - std::log10(xlo)) / (std::log10(xhi) - std::log10(xlo)) : (x - xlo) / (xhi - xlo);
    return a.x0 + 0.5 + t * (a.width() - 1);
  }
  double py(double y) const { return a.y1 - 0.5 - (y - ylo) / (yhi - ylo) * (a.height() - 1); }
};

int log_exponent(double v) { return static_cast<int>(std::lround(std::log10(v))); }
bool is_decade(double v) { return std::abs(std::log10(v) - log_exponent(v)) < 1e-9; }

int text_px(double v) { return static_cast<int>(std::ceil(v)); }

int y_tick_label_width(const Ticks& yt) {
  double w = 0;
  for (double v : yt.major) w = std::max(w, Canvas::text_width(tick_label(v, yt.step), label_px));
  return text_px(w);
}

Rect axes_area(const Rect& panel, const Labels& l, int y_tick_w, bool log_x, int right_reserve = 0) {
  const int lh = text_px(Canvas::text_height(label_px)), th = text_px(Canvas::text_height(title_px));
  const int top = panel.y0 + (l.title.empty() ? 16 : 10 + th + 10);
  const int below = tick_len + 4 + lh + (log_x ? 6 : 0) + (l.x.empty() ? 10 : 8 + lh + 8);
  const int left = panel.x0 + 10 + (l.y.empty() ? 0 : lh + 8) + y_tick_w + 6 + tick_len;
  const Rect a{left, top, panel.x1 - 24 - right_reserve, panel.y1 - below};
  if (a.width() < 16 || a.height() < 16)
    bad("panel of " + std::to_string(panel.width()) + " x " + std::to_string(panel.height()) +
        " px leaves no room for the data area");
  return a;
}

void draw_axes(Canvas& c, const Rect& panel, const Map& m, const Ticks& xt, const Ticks& yt, const Labels& l, bool grid) {
  const Rect& a = m.a;
  c.set_clip(panel);
  const auto col = [&](double v) { return std::clamp(static_cast<int>(std::floor(m.px(v))), a.x0, a.x1 - 1); };
  const auto row = [&](double v) { return std::clamp(static_cast<int>(std::floor(m.py(v))), a.y0, a.y1 - 1); };
  if (grid) {
    for (double v : xt.major) c.fill_rect({col(v), a.y0, col(v) + 1, a.y1}, grid_colour);
    for (double v : yt.major) c.fill_rect({a.x0, row(v), a.x1, row(v) + 1}, grid_colour);
  }
  c.stroke_rect({a.x0 - 1, a.y0 - 1, a.x1 + 1, a.y1 + 1}, black);
  const int label_top = a.y1 + 1 + tick_len + 4;
  for (double v : xt.major) {
    c.fill_rect({col(v), a.y1 + 1, col(v) + 1, a.y1 + 1 + tick_len}, black);
    const std::string label = m.log_x && is_decade(v) ? "10^{" + std::to_string(log_exponent(v)) + "}"
                              : m.log_x              ? tick_label(v, v)
                                                     : tick_label(v, xt.step);
    c.text(col(v) + 0.5, label_top + (m.log_x ? 6 : 0), label, black, label_px, Align::centre);
  }
  for (double v : xt.minor) c.fill_rect({col(v), a.y1 + 1, col(v) + 1, a.y1 + 1 + tick_len / 2}, black);
  for (double v : yt.major) {
    c.fill_rect({a.x0 - 1 - tick_len, row(v), a.x0 - 1, row(v) + 1}, black);
    c.text(a.x0 - 1 - tick_len - 4, row(v) + 0.5, tick_label(v, yt.step), black, label_px, Align::end, Align::centre);
  }
  const double mid_x = 0.5 * (a.x0 + a.x1), mid_y = 0.5 * (a.y0 + a.y1);
  const int lh = text_px(Canvas::text_height(label_px));
  if (!l.title.empty()) c.text(mid_x, panel.y0 + 10, l.title, black, title_px, Align::centre);
  if (!l.x.empty()) c.text(mid_x, label_top + lh + (m.log_x ? 6 : 0) + 8, l.x, black, label_px, Align::centre);
  // The y label sits just left of the widest y tick label (the area may be narrower than its panel).
  const int y_label_x = std::max(panel.x0 + 10, a.x0 - 1 - tick_len - 6 - y_tick_label_width(yt) - 8 - lh);
  if (!l.y.empty()) c.text_vertical(y_label_x + 0.5 * lh, mid_y, l.y, black, label_px);
  c.reset_clip();
}

bool finite_point(double x, double y) { return !std::isnan(x) && !std::isnan(y); }

/// Ticks of an automatic linear axis: the data range plus a small margin, labelled at the 1-2-5 multiples inside.
Ticks fitted_ticks(double lo, double hi, int max_ticks = 7) {
  const double span = hi > lo ? hi - lo : std::max(std::abs(lo), 1.0) * 0.1;
  return linear_ticks(lo - axis_margin * span, hi + axis_margin * span, max_ticks, false);
}
}  // namespace

// ---- LinePlot ------------------------------------------------------------------------------------------------

LinePlot& LinePlot::title(const std::string& t) {
  title_ = t;
  return *this;
}
LinePlot& LinePlot::x_label(const std::string& label, const std::string& unit) {
  x_label_ = with_unit(label, unit);
  return *this;
}
LinePlot& LinePlot::y_label(const std::string& label, const std::string& unit) {
  y_label_ = with_unit(label, unit);
  return *this;
}
LinePlot& LinePlot::add(Series s) {
  if (s.x.size() != s.y.size())
    bad("series '" + s.name + "': x has " + std::to_string(s.x.size()) + " values, y has " + std::to_string(s.y.size()));
  series_.push_back(std::move(s));
  return *this;
}
LinePlot& LinePlot::add_line(const std::string& name, std::vector<double> x, std::vector<double> y) {
  Series s;
  s.name = name;
  s.x = std::move(x);
  s.y = std::move(y);
  return add(std::move(s));
}
LinePlot& LinePlot::add_markers(const std::string& name, std::vector<double> x, std::vector<double> y) {
  Series s;
  s.name = name;
  s.x = std::move(x);
  s.y = std::move(y);
  s.line = false;
  s.markers = true;
  std::size_t n = 0;
  for (const Series& o : series_) n += o.markers ? 1 : 0;
  s.marker = static_cast<Marker>(n % 4);
  return add(std::move(s));
}
LinePlot& LinePlot::log_x(bool on) {
  log_x_ = on;
  return *this;
}
namespace {
void check_range(const char* axis, double lo, double hi) {
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
    bad(std::string(axis) + " range [" + std::to_string(lo) + ", " + std::to_string(hi) + "] (must be finite with lo < hi)");
}
}  // namespace
LinePlot& LinePlot::x_range(double lo, double hi) {
  check_range("x", lo, hi);
  fixed_x_ = true;
  x_lo_ = lo;
  x_hi_ = hi;
  return *this;
}
LinePlot& LinePlot::y_range(double lo, double hi) {
  check_range("y", lo, hi);
  fixed_y_ = true;
  y_lo_ = lo;
  y_hi_ = hi;
  return *this;
}
LinePlot& LinePlot::legend(LegendPosition p) {
  legend_ = p;
  return *this;
}
LinePlot& LinePlot::grid(bool on) {
  grid_ = on;
  return *this;
}
LinePlot& LinePlot::size(int width, int height) {
  if (width < 1 || height < 1) bad("plot size " + std::to_string(width) + " x " + std::to_string(height));
  width_ = width;
  height_ = height;
  return *this;
}

namespace {
/// Range of the data on one axis (NaN points skipped); throws for infinite values and, on a log axis, x <= 0.
bool data_range(const std::vector<Series>& series, bool x_axis, bool log, double& lo, double& hi) {
  lo = std::numeric_limits<double>::infinity();
  hi = -lo;
  for (const Series& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const double v = x_axis ? s.x[i] : s.y[i];
      if (std::isinf(s.x[i]) || std::isinf(s.y[i]))
        bad("series '" + s.name + "': infinite value at index " + std::to_string(i) + " (use NaN for a gap)");
      if (!finite_point(s.x[i], s.y[i])) continue;
      if (log && v <= 0.0)
        bad("series '" + s.name + "': x = " + std::to_string(v) + " at index " + std::to_string(i) +
            " on a log axis (needs x > 0; use NaN for a gap)");
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  return lo <= hi;
}
}  // namespace

Ticks LinePlot::x_ticks() const {
  double lo, hi;
  const bool any = data_range(series_, true, log_x_, lo, hi);
  if (fixed_x_) return log_x_ ? log_ticks(x_lo_, x_hi_, false) : linear_ticks(x_lo_, x_hi_, 7, false);
  if (!any) return log_x_ ? log_ticks(1.0, 10.0) : linear_ticks(0.0, 1.0);
  return log_x_ ? log_ticks(lo, hi) : fitted_ticks(lo, hi);
}

Ticks LinePlot::y_ticks() const {
  double lo, hi;
  const bool any = data_range(series_, false, false, lo, hi);
  if (fixed_y_) return linear_ticks(y_lo_, y_hi_, 7, false);
  return any ? fitted_ticks(lo, hi) : linear_ticks(0.0, 1.0);
}

Rect LinePlot::plot_area(const Rect& panel) const {
  return axes_area(panel, {title_, x_label_, y_label_}, y_tick_label_width(y_ticks()), log_x_);
}

void LinePlot::render_into(Canvas& c, const Rect& panel) const {
  const Ticks xt = x_ticks(), yt = y_ticks();
  const Labels labels{title_, x_label_, y_label_};
  const Map m{axes_area(panel, labels, y_tick_label_width(yt), log_x_), xt.lo, xt.hi, yt.lo, yt.hi, log_x_};
  const Rect& a = m.a;
  draw_axes(c, panel, m, xt, yt, labels, grid_);

  std::vector<Rgb> colours;
  for (std::size_t i = 0; i < series_.size(); ++i)
    colours.push_back(palette(series_[i].colour >= 0 ? static_cast<std::size_t>(series_[i].colour) : i));
  c.set_clip(a);
  for (std::size_t i = 0; i < series_.size(); ++i) {
    const Series& s = series_[i];
    std::vector<double> px, py;  // the current unbroken piece of the curve (NaN ends it)
    const auto flush = [&] {
      if (px.size() > 1) c.polyline(px, py, colours[i], s.line_width);
      px.clear(), py.clear();
    };
    for (std::size_t k = 0; k < s.x.size(); ++k) {
      if (!finite_point(s.x[k], s.y[k])) {
        flush();
        continue;
      }
      if (s.line) px.push_back(m.px(s.x[k])), py.push_back(m.py(s.y[k]));
    }
    flush();
    if (s.markers)
      for (std::size_t k = 0; k < s.x.size(); ++k)
        if (finite_point(s.x[k], s.y[k])) c.marker(m.px(s.x[k]), m.py(s.y[k]), s.marker, s.marker_size, colours[i]);
  }
  c.reset_clip();

  // Legend: in the corner that hides the fewest samples of the curves (automatic) or where asked.
  std::vector<std::size_t> entries;
  for (std::size_t i = 0; i < series_.size(); ++i)
    if (!series_[i].name.empty()) entries.push_back(i);
  if (legend_ == LegendPosition::none || entries.empty()) return;
  const int row_h = text_px(Canvas::text_height(label_px)) + 6, sample_w = 36;
  int text_w = 0;
  for (std::size_t i : entries) text_w = std::max(text_w, text_px(Canvas::text_width(series_[i].name, label_px)));
  const int bw = 10 + sample_w + 10 + text_w + 12, bh = 6 + static_cast<int>(entries.size()) * row_h + 2;
  const auto box_at = [&](LegendPosition p) {
    const bool right = p == LegendPosition::top_right || p == LegendPosition::bottom_right;
    const bool top = p == LegendPosition::top_left || p == LegendPosition::top_right;
    const int x0 = right ? a.x1 - 10 - bw : a.x0 + 10, y0 = top ? a.y0 + 10 : a.y1 - 10 - bh;
    return Rect{x0, y0, x0 + bw, y0 + bh};
  };
  LegendPosition where = legend_;
  if (where == LegendPosition::automatic) {
    std::size_t best = std::numeric_limits<std::size_t>::max();
    for (LegendPosition p : {LegendPosition::top_right, LegendPosition::top_left, LegendPosition::bottom_right,
                             LegendPosition::bottom_left}) {
      const Rect r = box_at(p);
      const auto in = [&](double x, double y) { return x >= r.x0 - 4 && x < r.x1 + 4 && y >= r.y0 - 4 && y < r.y1 + 4; };
      std::size_t hidden = 0;
      for (const Series& s : series_)
        for (std::size_t k = 0; k < s.x.size(); ++k) {
          if (!finite_point(s.x[k], s.y[k])) continue;
          const double x1 = m.px(s.x[k]), y1 = m.py(s.y[k]);
          if (s.markers && in(x1, y1)) hidden += 4;
          if (!s.line || k == 0 || !finite_point(s.x[k - 1], s.y[k - 1])) continue;
          const double x0 = m.px(s.x[k - 1]), y0 = m.py(s.y[k - 1]);
          const int n = 1 + static_cast<int>(std::hypot(x1 - x0, y1 - y0) / 3.0);
          for (int j = 1; j <= n; ++j) hidden += in(x0 + (x1 - x0) * j / n, y0 + (y1 - y0) * j / n) ? 1 : 0;
        }
      if (hidden < best) {
        best = hidden;
        where = p;
      }
    }
  }
  const Rect box = box_at(where);
  c.set_clip(panel);
  c.fill_rect(box, white);
  c.stroke_rect(box, grey(0.6));
  for (std::size_t e = 0; e < entries.size(); ++e) {
    const Series& s = series_[entries[e]];
    const int yc = box.y0 + 6 + static_cast<int>(e) * row_h + row_h / 2 - 3;
    const int xs = box.x0 + 10;
    if (s.line) c.line(xs, yc + 0.5, xs + sample_w, yc + 0.5, colours[entries[e]], s.line_width);
    if (s.markers) c.marker(xs + sample_w / 2.0, yc + 0.5, s.marker, s.marker_size, colours[entries[e]]);
    c.text(xs + sample_w + 10, yc + 0.5, s.name, black, label_px, Align::start, Align::centre);
  }
  c.reset_clip();
}

Canvas LinePlot::render() const {
  Canvas c(width_, height_);
  render_into(c, {0, 0, width_, height_});
  return c;
}

void LinePlot::save(const std::string& png_path) const { render().save(png_path); }

// ---- FigureGrid ----------------------------------------------------------------------------------------------

FigureGrid::FigureGrid(int rows, int cols, int panel_width, int panel_height)
    : rows_(rows), cols_(cols), pw_(panel_width), ph_(panel_height) {
  if (rows < 1 || cols < 1 || panel_width < 1 || panel_height < 1)
    bad("figure grid of " + std::to_string(rows) + " x " + std::to_string(cols) + " panels of " +
        std::to_string(panel_width) + " x " + std::to_string(panel_height) + " px");
  panels_.resize(static_cast<std::size_t>(rows) * cols);
}

LinePlot& FigureGrid::panel(int row, int col) {
  if (row < 0 || col < 0 || row >= rows_ || col >= cols_)
    bad("panel (" + std::to_string(row) + ", " + std::to_string(col) + ") of a " + std::to_string(rows_) + " x " +
        std::to_string(cols_) + " grid");
  return panels_[static_cast<std::size_t>(row) * cols_ + col];
}

Canvas FigureGrid::render() const {
  Canvas c(cols_ * pw_, rows_ * ph_);
  for (int r = 0; r < rows_; ++r)
    for (int k = 0; k < cols_; ++k)
      panels_[static_cast<std::size_t>(r) * cols_ + k].render_into(c, {k * pw_, r * ph_, (k + 1) * pw_, (r + 1) * ph_});
  return c;
}

void FigureGrid::save(const std::string& png_path) const { render().save(png_path); }

// ---- SegmentPlot ---------------------------------------------------------------------------------------------

SegmentPlot& SegmentPlot::title(const std::string& t) {
  title_ = t;
  return *this;
}
SegmentPlot& SegmentPlot::x_label(const std::string& label, const std::string& unit) {
  x_label_ = with_unit(label, unit);
  return *this;
}
SegmentPlot& SegmentPlot::y_label(const std::string& label, const std::string& unit) {
  y_label_ = with_unit(label, unit);
  return *this;
}
SegmentPlot& SegmentPlot::bounds(double x_lo, double x_hi, double y_lo, double y_hi) {
  check_range("x", x_lo, x_hi);
  check_range("y", y_lo, y_hi);
  fixed_ = true;
  x_lo_ = x_lo;
  x_hi_ = x_hi;
  y_lo_ = y_lo;
  y_hi_ = y_hi;
  return *this;
}
SegmentPlot& SegmentPlot::size(int width, int height) {
  if (width < 1 || height < 1) bad("plot size " + std::to_string(width) + " x " + std::to_string(height));
  width_ = width;
  height_ = height;
  return *this;
}
SegmentPlot& SegmentPlot::add(double x0, double y0, double x1, double y1, double width_px, Rgb colour) {
  if (!(std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1) && std::isfinite(width_px)))
    bad("segment with a non-finite coordinate or width");
  seg_.push_back({x0, y0, x1, y1, width_px, colour});
  return *this;
}

void SegmentPlot::world(double& x_lo, double& x_hi, double& y_lo, double& y_hi) const {
  if (fixed_ || seg_.empty()) {
    x_lo = x_lo_, x_hi = x_hi_, y_lo = y_lo_, y_hi = y_hi_;
    return;
  }
  x_lo = y_lo = std::numeric_limits<double>::infinity();
  x_hi = y_hi = -x_lo;
  for (const Seg& s : seg_) {
    x_lo = std::min({x_lo, s.x0, s.x1});
    x_hi = std::max({x_hi, s.x0, s.x1});
    y_lo = std::min({y_lo, s.y0, s.y1});
    y_hi = std::max({y_hi, s.y0, s.y1});
  }
  double pad = 0.02 * std::max(x_hi - x_lo, y_hi - y_lo);
  if (pad == 0.0) pad = std::max({std::abs(x_lo), std::abs(y_lo), 1.0}) * 0.05;
  x_lo -= pad, x_hi += pad, y_lo -= pad, y_hi += pad;
}

Rect SegmentPlot::plot_area(const Rect& panel) const {
  double xlo, xhi, ylo, yhi;
  world(xlo, xhi, ylo, yhi);
  const int bar_reserve = bar_.empty() ? 0 : colour_bar_reserve;
  const Rect a = axes_area(panel, {title_, x_label_, y_label_}, y_tick_label_width(linear_ticks(ylo, yhi, 6, false)), false,
                           bar_reserve);
  // Equal aspect: one pixel scale for both axes, the area shrunk and centred along the other one.
  const double s = std::min((a.width() - 1) / (xhi - xlo), (a.height() - 1) / (yhi - ylo));
  const int w = 1 + static_cast<int>(std::lround(s * (xhi - xlo))), h = 1 + static_cast<int>(std::lround(s * (yhi - ylo)));
  const int x0 = a.x0 + (a.width() - w) / 2, y0 = a.y0 + (a.height() - h) / 2;
  return {x0, y0, x0 + w, y0 + h};
}

Canvas SegmentPlot::render() const {
  Canvas c(width_, height_);
  const Rect panel{0, 0, width_, height_};
  double xlo, xhi, ylo, yhi;
  world(xlo, xhi, ylo, yhi);
  const Map m{plot_area(panel), xlo, xhi, ylo, yhi, false};
  draw_axes(c, panel, m, linear_ticks(xlo, xhi, 6, false), linear_ticks(ylo, yhi, 6, false), {title_, x_label_, y_label_},
            false);
  // Thin segments first, so the strongest lines are drawn on top of the weak ones they cross.
  std::vector<std::size_t> order(seg_.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return seg_[a].width < seg_[b].width; });
  c.set_clip(m.a);
  for (std::size_t i : order) {
    const Seg& s = seg_[i];
    c.line(m.px(s.x0), m.py(s.y0), m.px(s.x1), m.py(s.y1), s.colour, s.width);
  }
  c.reset_clip();
  if (!bar_.empty()) {  // vertical bar right of the data area: colour_map(0) at the bottom, (1) at the top
    const int x0 = m.a.x1 + 24, x1 = x0 + 18, y0 = m.a.y0, y1 = m.a.y1;
    for (int y = y0; y < y1; ++y)
      c.fill_rect({x0, y, x1, y + 1}, colour_map(static_cast<double>(y1 - 1 - y) / std::max(1, y1 - y0 - 1)));
    c.stroke_rect({x0 - 1, y0 - 1, x1 + 1, y1 + 1}, black);
    const Ticks t = linear_ticks(bar_lo_, bar_hi_, 6, false);
    double label_w = 0.0;
    for (double v : t.major) label_w = std::max(label_w, Canvas::text_width(tick_label(v, t.step), label_px));
    for (double v : t.major) {
      const double y = y1 - 0.5 - (v - bar_lo_) / (bar_hi_ - bar_lo_) * (y1 - y0 - 1);
      c.fill_rect({x1 + 1, static_cast<int>(std::floor(y)), x1 + 1 + tick_len / 2 + 1, static_cast<int>(std::floor(y)) + 1}, black);
      c.text(x1 + 6 + tick_len / 2, y, tick_label(v, t.step), black, label_px, Align::start, Align::centre);
    }
    c.text_vertical(x1 + 6 + tick_len / 2 + label_w + 8 + 0.5 * Canvas::text_height(label_px), 0.5 * (y0 + y1), bar_,
                    black, label_px);
  }
  return c;
}

SegmentPlot& SegmentPlot::colour_bar(const std::string& label, double lo, double hi) {
  check_range("colour bar", lo, hi);
  if (label.empty()) bad("colour bar without a label (say what the colours measure)");
  bar_ = label;
  bar_lo_ = lo;
  bar_hi_ = hi;
  return *this;
}

void SegmentPlot::save(const std::string& png_path) const { render().save(png_path); }

}  // namespace grainlab::plot
