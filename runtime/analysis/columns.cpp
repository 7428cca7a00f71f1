#include "runtime/analysis/columns.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "runtime/errors.hpp"

namespace grainlab {

ParticleColumns tag_columns(const GrainState& initial, const std::vector<ColumnLine>& lines, double radius) {
  if (lines.empty()) throw InputError("tag_columns: no column line given");
  if (!(radius > 0.0) || !std::isfinite(radius))
    throw InputError("tag_columns: radius " + std::to_string(radius) + " m, allowed range (0, inf)");
  ParticleColumns c;
  c.lines = lines;
  c.radius = radius;
  c.grains.resize(lines.size());
  for (std::size_t l = 0; l < lines.size(); ++l) {
    std::vector<std::uint32_t>& ids = c.grains[l];
    for (std::uint32_t k = 0; k < initial.size(); ++k) {
      const double dx = initial.position[k].x - lines[l].x, dy = initial.position[k].y - lines[l].y;
      if (dx * dx + dy * dy <= radius * radius) ids.push_back(k);
    }
    std::stable_sort(ids.begin(), ids.end(), [&](std::uint32_t a, std::uint32_t b) {
      return initial.position[a].z < initial.position[b].z;
    });
  }
  return c;
}

namespace {

void check_column(const GrainState& state, const ParticleColumns& columns, std::uint32_t column) {
  if (column >= columns.grains.size())
    throw InputError("column " + std::to_string(column) + " out of range [0, " + std::to_string(columns.grains.size()) + ")");
  for (std::uint32_t k : columns.grains[column])
    if (k >= state.size())
      throw InputError("column " + std::to_string(column) + " names grain " + std::to_string(k) +
                       ", state holds " + std::to_string(state.size()));
}

struct LineFit {
  bool valid = false;
  double a = 0.0, b = 0.0;
};

/// Least squares x = a + b z over points [begin, end).
LineFit fit_line(const std::vector<double>& z, const std::vector<double>& x, std::size_t begin, std::size_t end) {
  LineFit f;
  const std::size_t n = end - begin;
  if (n < 2) return f;
  double zm = 0.0, xm = 0.0;
  for (std::size_t k = begin; k < end; ++k) {
    zm += z[k];
    xm += x[k];
  }
  zm /= n;
  xm /= n;
  double szz = 0.0, szx = 0.0;
  for (std::size_t k = begin; k < end; ++k) {
    szz += (z[k] - zm) * (z[k] - zm);
    szx += (z[k] - zm) * (x[k] - xm);
  }
  if (!(szz > 0.0)) return f;
  f.valid = true;
  f.b = szx / szz;
  f.a = xm - f.b * zm;
  return f;
}

}  // namespace

std::vector<Vec3> column_positions(const GrainState& state, const ParticleColumns& columns, std::uint32_t column) {
  check_column(state, columns, column);
  std::vector<Vec3> out;
  out.reserve(columns.grains[column].size());
  for (std::uint32_t k : columns.grains[column]) out.push_back(state.position[k]);
  return out;
}

ColumnShape column_shape(const std::vector<double>& z_in, const std::vector<double>& x_in, double window) {
  if (z_in.size() != x_in.size())
    throw InputError("column_shape: " + std::to_string(z_in.size()) + " heights but " + std::to_string(x_in.size()) +
                     " abscissae");
  // sort by z (windows are contiguous then)
  std::vector<std::size_t> order(z_in.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return z_in[a] < z_in[b]; });
  std::vector<double> z(order.size()), x(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    z[k] = z_in[order[k]];
    x[k] = x_in[order[k]];
  }
  ColumnShape s;
  s.points = static_cast<std::uint32_t>(z.size());
  const LineFit f = fit_line(z, x, 0, z.size());
  if (!f.valid) return s;
  s.valid = true;
  s.slope = f.b;
  s.shear_angle = std::atan(-f.b);
  double sum2 = 0.0;
  for (std::size_t k = 0; k < z.size(); ++k) {
    const double r = std::fabs(x[k] - (f.a + f.b * z[k]));
    s.max_deviation = std::max(s.max_deviation, r);
    sum2 += r * r;
  }
  s.rms_deviation = std::sqrt(sum2 / z.size());
  if (window > 0.0) {
    std::size_t lo = 0, hi = 0;
    for (std::size_t k = 0; k < z.size(); ++k) {
      while (z[lo] < z[k] - 0.5 * window) ++lo;
      while (hi < z.size() && z[hi] <= z[k] + 0.5 * window) ++hi;
      const LineFit w = fit_line(z, x, lo, hi);
      if (w.valid) s.max_local_shear = std::max(s.max_local_shear, std::fabs(w.b));
    }
  }
  return s;
}

ColumnShape column_displacement_shape(const GrainState& initial, const GrainState& current,
                                      const ParticleColumns& columns, std::uint32_t column, double window) {
  check_column(initial, columns, column);
  check_column(current, columns, column);
  std::vector<double> z, u;
  for (std::uint32_t k : columns.grains[column]) {
    z.push_back(current.position[k].z);
    u.push_back(current.position[k].x - initial.position[k].x);
  }
  return column_shape(z, u, window);
}

}  // namespace grainlab
