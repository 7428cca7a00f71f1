#include "runtime/output/plot.hpp"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "runtime/run_directory.hpp"

namespace grainlab::plot {

namespace {

// ---- font ----------------------------------------------------------------------------------------------------
// 5×7 glyphs, one byte per column (left to right), bit 0 the top row. Printable ASCII 0x20–0x7E after the
// classic public-domain 5×7 LCD font, then the extra symbols. Written out here (no font file to install).
constexpr std::uint8_t ascii_font[95][5] = {
    {0x00,0x00,0x00,0x00,0x00},  // space
    {0x00,0x00,0x5F,0x00,0x00},  // !
    {0x00,0x07,0x00,0x07,0x00},  // "
    {0x14,0x7F,0x14,0x7F,0x14},  // #
    {0x24,0x2A,0x7F,0x2A,0x12},  // $
    {0x23,0x13,0x08,0x64,0x62},  // %
    {0x36,0x49,0x55,0x22,0x50},  // &
    {0x00,0x05,0x03,0x00,0x00},  // '
    {0x00,0x1C,0x22,0x41,0x00},  // (
    {0x00,0x41,0x22,0x1C,0x00},  // )
    {0x14,0x08,0x3E,0x08,0x14},  // *
    {0x08,0x08,0x3E,0x08,0x08},  // +
    {0x00,0x50,0x30,0x00,0x00},  // ,
    {0x08,0x08,0x08,0x08,0x08},  // -
    {0x00,0x60,0x60,0x00,0x00},  // .
    {0x20,0x10,0x08,0x04,0x02},  // /
    {0x3E,0x51,0x49,0x45,0x3E},  // 0
    {0x00,0x42,0x7F,0x40,0x00},  // 1
    {0x42,0x61,0x51,0x49,0x46},  // 2
    {0x21,0x41,0x45,0x4B,0x31},  // 3
    {0x18,0x14,0x12,0x7F,0x10},  // 4
    {0x27,0x45,0x45,0x45,0x39},  // 5
    {0x3C,0x4A,0x49,0x49,0x30},  // 6
    {0x01,0x71,0x09,0x05,0x03},  // 7
    {0x36,0x49,0x49,0x49,0x36},  // 8
    {0x06,0x49,0x49,0x29,0x1E},  // 9
    {0x00,0x36,0x36,0x00,0x00},  // :
    {0x00,0x56,0x36,0x00,0x00},  // ;
    {0x08,0x14,0x22,0x41,0x00},  // <
    {0x14,0x14,0x14,0x14,0x14},  // =
    {0x00,0x41,0x22,0x14,0x08},  // >
    {0x02,0x01,0x51,0x09,0x06},  // ?
    {0x32,0x49,0x79,0x41,0x3E},  // @
    {0x7E,0x11,0x11,0x11,0x7E},  // A
    {0x7F,0x49,0x49,0x49,0x36},  // B
    {0x3E,0x41,0x41,0x41,0x22},  // C
    {0x7F,0x41,0x41,0x22,0x1C},  // D
    {0x7F,0x49,0x49,0x49,0x41},  // E
    {0x7F,0x09,0x09,0x09,0x01},  // F
    {0x3E,0x41,0x49,0x49,0x7A},  // G
    {0x7F,0x08,0x08,0x08,0x7F},  // H
    {0x00,0x41,0x7F,0x41,0x00},  // I
    {0x20,0x40,0x41,0x3F,0x01},  // J
    {0x7F,0x08,0x14,0x22,0x41},  // K
    {0x7F,0x40,0x40,0x40,0x40},  // L
    {0x7F,0x02,0x0C,0x02,0x7F},  // M
    {0x7F,0x04,0x08,0x10,0x7F},  // N
    {0x3E,0x41,0x41,0x41,0x3E},  // O
    {0x7F,0x09,0x09,0x09,0x06},  // P
    {0x3E,0x41,0x51,0x21,0x5E},  // Q
    {0x7F,0x09,0x19,0x29,0x46},  // R
    {0x46,0x49,0x49,0x49,0x31},  // S
    {0x01,0x01,0x7F,0x01,0x01},  // T
    {0x3F,0x40,0x40,0x40,0x3F},  // U
    {0x1F,0x20,0x40,0x20,0x1F},  // V
    {0x3F,0x40,0x38,0x40,0x3F},  // W
    {0x63,0x14,0x08,0x14,0x63},  // X
    {0x07,0x08,0x70,0x08,0x07},  // Y
    {0x61,0x51,0x49,0x45,0x43},  // Z
    {0x00,0x7F,0x41,0x41,0x00},  // [
    {0x02,0x04,0x08,0x10,0x20},  // backslash
    {0x00,0x41,0x41,0x7F,0x00},  // ]
    {0x04,0x02,0x01,0x02,0x04},  // ^
    {0x40,0x40,0x40,0x40,0x40},  // _
    {0x00,0x01,0x02,0x04,0x00},  // `
    {0x20,0x54,0x54,0x54,0x78},  // a
    {0x7F,0x48,0x44,0x44,0x38},  // b
    {0x38,0x44,0x44,0x44,0x20},  // c
    {0x38,0x44,0x44,0x48,0x7F},  // d
    {0x38,0x54,0x54,0x54,0x18},  // e
    {0x08,0x7E,0x09,0x01,0x02},  // f
    {0x0C,0x52,0x52,0x52,0x3E},  // g
    {0x7F,0x08,0x04,0x04,0x78},  // h
    {0x00,0x44,0x7D,0x40,0x00},  // i
    {0x20,0x40,0x44,0x3D,0x00},  // j
    {0x7F,0x10,0x28,0x44,0x00},  // k
    {0x00,0x41,0x7F,0x40,0x00},  // l
    {0x7C,0x04,0x18,0x04,0x78},  // m
    {0x7C,0x08,0x04,0x04,0x78},  // n
    {0x38,0x44,0x44,0x44,0x38},  // o
    {0x7C,0x14,0x14,0x14,0x08},  // p
    {0x08,0x14,0x14,0x18,0x7C},  // q
    {0x7C,0x08,0x04,0x04,0x08},  // r
    {0x48,0x54,0x54,0x54,0x20},  // s
    {0x04,0x3F,0x44,0x40,0x20},  // t
    {0x3C,0x40,0x40,0x20,0x7C},  // u
    {0x1C,0x20,0x40,0x20,0x1C},  // v
    {0x3C,0x40,0x30,0x40,0x3C},  // w
    {0x44,0x28,0x10,0x28,0x44},  // x
    {0x0C,0x50,0x50,0x50,0x3C},  // y
    {0x44,0x64,0x54,0x4C,0x44},  // z
    {0x00,0x08,0x36,0x41,0x00},  // {
    {0x00,0x00,0x7F,0x00,0x00},  // |
    {0x00,0x41,0x36,0x08,0x00},  // }
    {0x08,0x04,0x08,0x10,0x08},  // ~
};

struct ExtraGlyph {
  char32_t cp;
  std::uint8_t col[5];
};
constexpr ExtraGlyph extra_font[] = {
    {U'ε', {0x28, 0x54, 0x54, 0x44, 0x00}}, {U'σ', {0x38, 0x44, 0x44, 0x4C, 0x34}},
    {U'τ', {0x04, 0x04, 0x3C, 0x44, 0x44}}, {U'γ', {0x0C, 0x10, 0x60, 0x10, 0x0C}},
    {U'μ', {0x7C, 0x20, 0x20, 0x3C, 0x20}}, {U'φ', {0x18, 0x24, 0x7E, 0x24, 0x18}},
    {U'Δ', {0x70, 0x4C, 0x43, 0x4C, 0x70}}, {U'°', {0x00, 0x06, 0x09, 0x09, 0x06}},
    {U'²', {0x00, 0x09, 0x0D, 0x0A, 0x00}}, {U'³', {0x00, 0x09, 0x0B, 0x05, 0x00}},
    {U'·', {0x00, 0x00, 0x08, 0x00, 0x00}},
};

const std::uint8_t* glyph_columns(char32_t cp) {
  if (cp == U'\u2212') cp = U'-';
  if (cp >= 0x20 && cp <= 0x7E) return ascii_font[cp - 0x20];
  for (const ExtraGlyph& g : extra_font)
    if (g.cp == cp) return g.col;
  return ascii_font['?' - 0x20];
}

/// Code points of a UTF-8 string (a malformed byte becomes U+FFFD, drawn as '?').
std::u32string decode_utf8(const std::string& s) {
  std::u32string out;
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    int n = c < 0x80 ? 0 : (c >> 5) == 0x6 ? 1 : (c >> 4) == 0xE ? 2 : (c >> 3) == 0x1E ? 3 : -1;
    if (n < 0 || i + static_cast<std::size_t>(n) >= s.size()) {
      out.push_back(0xFFFD);
      ++i;
      continue;
    }
    char32_t cp = n == 0 ? c : n == 1 ? (c & 0x1F) : n == 2 ? (c & 0x0F) : (c & 0x07);
    bool ok = true;
    for (int k = 1; k <= n; ++k) {
      const unsigned char cc = static_cast<unsigned char>(s[i + k]);
      ok = ok && (cc >> 6) == 0x2;
      cp = (cp << 6) | (cc & 0x3F);
    }
    out.push_back(ok ? cp : 0xFFFD);
    i += ok ? n + 1 : 1;
  }
  return out;
}

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument("plot: " + what); }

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

// ---- Canvas --------------------------------------------------------------------------------------------------

Canvas::Canvas(int width, int height, Rgb background) : w_(width), h_(height) {
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    bad("canvas of " + std::to_string(width) + " x " + std::to_string(height) + " px (each side must be 1 to 16384)");
  px_.resize(3 * static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_));
  for (std::size_t i = 0; i < px_.size(); i += 3) {
    px_[i] = background.r;
    px_[i + 1] = background.g;
    px_[i + 2] = background.b;
  }
  reset_clip();
}

Rgb Canvas::pixel(int x, int y) const {
  if (x < 0 || y < 0 || x >= w_ || y >= h_) throw std::out_of_range("plot: pixel outside the canvas");
  const std::size_t i = 3 * (static_cast<std::size_t>(y) * w_ + x);
  return {px_[i], px_[i + 1], px_[i + 2]};
}

void Canvas::set_clip(const Rect& r) {
  clip_ = {std::max(0, r.x0), std::max(0, r.y0), std::min(w_, r.x1), std::min(h_, r.y1)};
}
void Canvas::reset_clip() { clip_ = {0, 0, w_, h_}; }

void Canvas::set_pixel(int x, int y, Rgb c) {
  if (x < clip_.x0 || y < clip_.y0 || x >= clip_.x1 || y >= clip_.y1) return;
  const std::size_t i = 3 * (static_cast<std::size_t>(y) * w_ + x);
  px_[i] = c.r;
  px_[i + 1] = c.g;
  px_[i + 2] = c.b;
}

void Canvas::fill_rect(const Rect& r, Rgb c) {
  for (int y = std::max(r.y0, clip_.y0); y < std::min(r.y1, clip_.y1); ++y)
    for (int x = std::max(r.x0, clip_.x0); x < std::min(r.x1, clip_.x1); ++x) set_pixel(x, y, c);
}

void Canvas::stroke_rect(const Rect& r, Rgb c, int width_px) {
  const int w = std::max(1, width_px);
  fill_rect({r.x0, r.y0, r.x1, r.y0 + w}, c);
  fill_rect({r.x0, r.y1 - w, r.x1, r.y1}, c);
  fill_rect({r.x0, r.y0, r.x0 + w, r.y1}, c);
  fill_rect({r.x1 - w, r.y0, r.x1, r.y1}, c);
}

void Canvas::line(double x0, double y0, double x1, double y1, Rgb c, double width_px) {
  if (!(std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1))) return;
  const double r = 0.5 * std::max(width_px, 1.0);
  const double dx = x1 - x0, dy = y1 - y0, len2 = dx * dx + dy * dy;
  const int ix0 = std::max(clip_.x0, static_cast<int>(std::floor(std::min(x0, x1) - r))),
            ix1 = std::min(clip_.x1 - 1, static_cast<int>(std::ceil(std::max(x0, x1) + r)));
  const int iy0 = std::max(clip_.y0, static_cast<int>(std::floor(std::min(y0, y1) - r))),
            iy1 = std::min(clip_.y1 - 1, static_cast<int>(std::ceil(std::max(y0, y1) + r)));
  for (int y = iy0; y <= iy1; ++y)
    for (int x = ix0; x <= ix1; ++x) {
      const double px = x + 0.5 - x0, py = y + 0.5 - y0;
      const double t = len2 > 0.0 ? std::clamp((px * dx + py * dy) / len2, 0.0, 1.0) : 0.0;
      const double ex = px - t * dx, ey = py - t * dy;
      if (ex * ex + ey * ey <= r * r) set_pixel(x, y, c);
    }
}

void Canvas::marker(double x, double y, Marker m, double size_px, Rgb c) {
  if (!(std::isfinite(x) && std::isfinite(y))) return;
  const double h = 0.5 * std::max(size_px, 1.0);
  for (int iy = static_cast<int>(std::floor(y - h)); iy <= static_cast<int>(std::ceil(y + h)); ++iy)
    for (int ix = static_cast<int>(std::floor(x - h)); ix <= static_cast<int>(std::ceil(x + h)); ++ix) {
      const double dx = ix + 0.5 - x, dy = iy + 0.5 - y;
      bool in = false;
      switch (m) {
        case Marker::circle: in = dx * dx + dy * dy <= h * h; break;
        case Marker::square: in = std::abs(dx) <= h && std::abs(dy) <= h; break;
        case Marker::diamond: in = std::abs(dx) + std::abs(dy) <= 1.2 * h; break;
        case Marker::triangle:  // apex up, base at y + h
          in = dy <= h && dy >= -h && std::abs(dx) <= 0.5 * (dy + h) * 1.1547;
          break;
      }
      if (in) set_pixel(ix, iy, c);
    }
}

int Canvas::text_width(const std::string& s, int scale) {
  const int n = static_cast<int>(decode_utf8(s).size());
  return n == 0 ? 0 : (6 * n - 1) * scale;
}

void Canvas::glyph(int x, int y, char32_t cp, Rgb c, int scale, bool vertical) {
  const std::uint8_t* col = glyph_columns(cp);
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 7; ++j) {
      if (((col[i] >> j) & 1) == 0) continue;
      // Horizontal: column i to the right, row j down. Vertical (90° counter-clockwise): column i up, row j right.
      const int gx = vertical ? x + j * scale : x + i * scale;
      const int gy = vertical ? y - (i + 1) * scale : y + j * scale;
      fill_rect({gx, gy, gx + scale, gy + scale}, c);
    }
}

namespace {
int aligned(int at, int extent, Align a) { return a == Align::start ? at : a == Align::centre ? at - extent / 2 : at - extent; }
}  // namespace

void Canvas::text(int x, int y, const std::string& s, Rgb c, int scale, Align h, Align v) {
  if (scale < 1) bad("text scale " + std::to_string(scale) + " (must be >= 1)");
  int cx = aligned(x, text_width(s, scale), h);
  const int cy = aligned(y, 7 * scale, v);
  for (char32_t cp : decode_utf8(s)) {
    glyph(cx, cy, cp, c, scale, false);
    cx += 6 * scale;
  }
}

void Canvas::text_vertical(int x, int y, const std::string& s, Rgb c, int scale, Align along, Align across) {
  if (scale < 1) bad("text scale " + std::to_string(scale) + " (must be >= 1)");
  // `along` runs upwards: start = the bottom of the text is at y.
  int cy = y + (along == Align::start ? 0 : along == Align::centre ? text_width(s, scale) / 2 : text_width(s, scale));
  const int cx = aligned(x, 7 * scale, across);
  for (char32_t cp : decode_utf8(s)) {
    glyph(cx, cy, cp, c, scale, true);
    cy -= 6 * scale;
  }
}

// ---- PNG -----------------------------------------------------------------------------------------------------

namespace {
void put_u32(std::string& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<char>((v >> s) & 0xFF));
}

void put_chunk(std::string& out, const char type[4], const std::string& data) {
  put_u32(out, static_cast<std::uint32_t>(data.size()));
  const std::string body = std::string(type, 4) + data;
  out += body;
  put_u32(out, static_cast<std::uint32_t>(
                   crc32(0L, reinterpret_cast<const Bytef*>(body.data()), static_cast<uInt>(body.size()))));
}
}  // namespace

std::string Canvas::encode_png() const {
  // Scanlines with filter type 0 (none): plots are mostly flat colour, which deflate packs well anyway.
  const std::size_t row = 3 * static_cast<std::size_t>(w_);
  std::string raw;
  raw.reserve((row + 1) * h_);
  for (int y = 0; y < h_; ++y) {
    raw.push_back('\0');
    raw.append(reinterpret_cast<const char*>(px_.data()) + y * row, row);
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(packed_size, '\0');
  if (compress2(reinterpret_cast<Bytef*>(packed.data()), &packed_size, reinterpret_cast<const Bytef*>(raw.data()),
                static_cast<uLong>(raw.size()), Z_DEFAULT_COMPRESSION) != Z_OK)
    throw std::runtime_error("plot: zlib compression failed");
  packed.resize(packed_size);

  std::string png = "\x89PNG\r\n\x1a\n";
  std::string ihdr;
  put_u32(ihdr, static_cast<std::uint32_t>(w_));
  put_u32(ihdr, static_cast<std::uint32_t>(h_));
  ihdr += std::string("\x08\x02\x00\x00\x00", 5);  // 8 bit, RGB, deflate, adaptive filtering, no interlace
  put_chunk(png, "IHDR", ihdr);
  put_chunk(png, "IDAT", packed);
  put_chunk(png, "IEND", "");
  return png;
}

void Canvas::write_png(const std::string& path) const { write_file_atomically(path, encode_png()); }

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
constexpr int label_scale = 2;  // tick labels, axis labels, legend
constexpr int title_scale = 3;
constexpr int tick_len = 6;
constexpr Rgb grid_colour{228, 228, 228};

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

int y_tick_label_width(const Ticks& yt) {
  int w = 0;
  for (double v : yt.major) w = std::max(w, Canvas::text_width(tick_label(v, yt.step), label_scale));
  return w;
}

Rect axes_area(const Rect& panel, const Labels& l, int y_tick_w, bool log_x) {
  const int top = panel.y0 + (l.title.empty() ? 16 : 12 + 7 * title_scale + 14);
  const int below = tick_len + 6 + 7 * label_scale + (log_x ? 6 : 0) + (l.x.empty() ? 10 : 14 + 7 * label_scale + 10);
  const int left = panel.x0 + 10 + (l.y.empty() ? 0 : 7 * label_scale + 12) + y_tick_w + 6 + tick_len;
  const Rect a{left, top, panel.x1 - 28, panel.y1 - below};
  if (a.width() < 16 || a.height() < 16)
    bad("panel of " + std::to_string(panel.width()) + " x " + std::to_string(panel.height()) +
        " px leaves no room for the data area");
  return a;
}

/// Tick label of a log-axis decade: "10" with the exponent raised, centred on x with its top at y.
void decade_label(Canvas& c, int x, int y, int exponent) {
  const std::string e = std::to_string(exponent);
  const int wb = Canvas::text_width("10", label_scale), we = Canvas::text_width(e, label_scale - 1);
  const int x0 = x - (wb + 2 + we) / 2;
  c.text(x0, y + 6, "10", black, label_scale);
  c.text(x0 + wb + 2, y, e, black, label_scale - 1);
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
  const int label_top = a.y1 + 1 + tick_len + 6;
  for (double v : xt.major) {
    c.fill_rect({col(v), a.y1 + 1, col(v) + 1, a.y1 + 1 + tick_len}, black);
    if (m.log_x && is_decade(v)) decade_label(c, col(v), label_top, log_exponent(v));
    else c.text(col(v), label_top + (m.log_x ? 6 : 0), m.log_x ? tick_label(v, v) : tick_label(v, xt.step), black,
                label_scale, Align::centre);
  }
  for (double v : xt.minor) c.fill_rect({col(v), a.y1 + 1, col(v) + 1, a.y1 + 1 + tick_len / 2}, black);
  for (double v : yt.major) {
    c.fill_rect({a.x0 - 1 - tick_len, row(v), a.x0 - 1, row(v) + 1}, black);
    c.text(a.x0 - 1 - tick_len - 6, row(v), tick_label(v, yt.step), black, label_scale, Align::end, Align::centre);
  }
  const int mid_x = (a.x0 + a.x1) / 2, mid_y = (a.y0 + a.y1) / 2;
  if (!l.title.empty()) c.text(mid_x, panel.y0 + 12, l.title, black, title_scale, Align::centre);
  if (!l.x.empty())
    c.text(mid_x, label_top + 7 * label_scale + (m.log_x ? 6 : 0) + 14, l.x, black, label_scale, Align::centre);
  // The y label sits just left of the widest y tick label (the area may be narrower than its panel).
  const int y_label_x = std::max(panel.x0 + 10, a.x0 - 1 - tick_len - 6 - y_tick_label_width(yt) - 12 - 7 * label_scale);
  if (!l.y.empty()) c.text_vertical(y_label_x + 7 * label_scale / 2, mid_y, l.y, black, label_scale);
  c.reset_clip();
}

bool finite_point(double x, double y) { return !std::isnan(x) && !std::isnan(y); }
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
  return log_x_ ? log_ticks(lo, hi) : linear_ticks(lo, hi);
}

Ticks LinePlot::y_ticks() const {
  double lo, hi;
  const bool any = data_range(series_, false, false, lo, hi);
  if (fixed_y_) return linear_ticks(y_lo_, y_hi_, 7, false);
  return any ? linear_ticks(lo, hi) : linear_ticks(0.0, 1.0);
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
    for (std::size_t k = 0; k < s.x.size(); ++k) {
      if (!finite_point(s.x[k], s.y[k])) continue;
      if (s.line && k > 0 && finite_point(s.x[k - 1], s.y[k - 1]))
        c.line(m.px(s.x[k - 1]), m.py(s.y[k - 1]), m.px(s.x[k]), m.py(s.y[k]), colours[i], s.line_width);
      if (s.markers) c.marker(m.px(s.x[k]), m.py(s.y[k]), s.marker, s.marker_size, colours[i]);
    }
  }
  c.reset_clip();

  // Legend: in the corner that hides the fewest samples of the curves (automatic) or where asked.
  std::vector<std::size_t> entries;
  for (std::size_t i = 0; i < series_.size(); ++i)
    if (!series_[i].name.empty()) entries.push_back(i);
  if (legend_ == LegendPosition::none || entries.empty()) return;
  const int row_h = 7 * label_scale + 10, sample_w = 36;
  int text_w = 0;
  for (std::size_t i : entries) text_w = std::max(text_w, Canvas::text_width(series_[i].name, label_scale));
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
    c.text(xs + sample_w + 10, yc, s.name, black, label_scale, Align::start, Align::centre);
  }
  c.reset_clip();
}

Canvas LinePlot::render() const {
  Canvas c(width_, height_);
  render_into(c, {0, 0, width_, height_});
  return c;
}

void LinePlot::write_png(const std::string& path) const { render().write_png(path); }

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

void FigureGrid::write_png(const std::string& path) const { render().write_png(path); }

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
  const Rect a = axes_area(panel, {title_, x_label_, y_label_}, y_tick_label_width(linear_ticks(ylo, yhi, 6, false)), false);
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
  c.set_clip(m.a);
  for (const Seg& s : seg_) c.line(m.px(s.x0), m.py(s.y0), m.px(s.x1), m.py(s.y1), s.colour, s.width);
  c.reset_clip();
  return c;
}

void SegmentPlot::write_png(const std::string& path) const { render().write_png(path); }

}  // namespace grainlab::plot
