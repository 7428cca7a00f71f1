#include "protocols/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <limits>
#include <optional>
#include <sstream>

#include <Eigen/Dense>
#include <toml++/toml.h>

#include "runtime/batch/collect.hpp"
#include "runtime/batch/plan.hpp"
#include "runtime/batch/pool.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/config.hpp"
#include "runtime/errors.hpp"
#include "runtime/json.hpp"
#include "runtime/output/plot.hpp"
#include "runtime/run_directory.hpp"

namespace grainlab::calibration {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string absolute_from(const std::string& base_dir, const std::string& p) {
  fs::path path(p);
  if (path.is_relative() && !base_dir.empty()) path = fs::path(base_dir) / path;
  return fs::absolute(path).lexically_normal().string();
}

bool safe_name(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
  });
}

std::string num(double v) { return table_number(v); }  // calibration.tsv is an output table (run_directory.hpp)

std::size_t model_dims(const CurveModel& m) { return m.centre.size(); }

}  // namespace

// ---- plan

Plan read_plan(const std::string& path) {
  (void)ConfigReader::from_file(path);  // file checks and syntax errors with line and column
  const toml::table raw = toml::parse_file(path);
  toml::table rest = raw;
  if (auto* c = rest["calibration"].as_table()) c->erase("curves");
  ConfigReader cfg(std::move(rest), path);
  const std::string base = cfg.base_directory();
  const auto fail = [&](const std::string& key, const std::string& what) {
    return InputError(path + ": key '" + key + "': " + what);
  };
  Plan plan;
  plan.source = path;
  plan.name = cfg.string("calibration.name", fs::path(path).stem().string());
  if (!safe_name(plan.name)) throw fail("calibration.name", "'" + plan.name + "' must be letters, digits, '_', '-', '.'");
  const std::string config = cfg.string("calibration.config", "");
  if (config.empty()) throw fail("calibration.config", "is required (the triaxial config of every run)");
  plan.base_config = absolute_from(base, config);
  if (!fs::is_regular_file(plan.base_config)) throw fail("calibration.config", "file '" + plan.base_config + "' not found");
  plan.out_dir = absolute_from(base, cfg.string("calibration.out", "calibrations/" + plan.name));
  plan.overrides = cfg.strings("calibration.set");
  for (const auto& s : plan.overrides)
    if (s.find('=') == std::string::npos || s.front() == '=') throw fail("calibration.set", "'" + s + "': expected \"key=value\"");
  plan.weights.eps_v = cfg.number("calibration.eps_v_weight", 1.0, Range::non_negative(), "-");
  plan.weights.stiffness = cfg.number("calibration.stiffness_weight", 1.0, Range::non_negative(), "-");
  plan.jobs = static_cast<int>(cfg.integer("calibration.jobs", 1, 1, 4096));
  plan.threads = static_cast<int>(cfg.integer("calibration.threads", 1, 1, 4096));
  plan.batch = static_cast<int>(cfg.integer("calibration.batch", 0, 0, 4096));
  plan.max_runs = static_cast<int>(cfg.integer("calibration.max_runs", 60, 1, 100000));
  plan.max_iterations = static_cast<int>(cfg.integer("calibration.max_iterations", 15, 1, 10000));
  plan.initial_radius = cfg.number("calibration.initial_radius", 0.25, Range{0.0, 1.0, false, true}, "(normalised)");
  plan.min_radius = cfg.number("calibration.min_radius", 0.01, Range{0.0, 1.0, false, true}, "(normalised)");
  plan.target_misfit = cfg.number("calibration.target_misfit", 0.0, Range::non_negative(), "-");
  const toml::table* params = raw.at_path("calibration.parameters").as_table();
  if (!params || params->empty()) throw fail("calibration.parameters", "at least one [calibration.parameters.NAME] table is required");
  for (const auto& [k, node] : *params) {
    Parameter p;
    p.name = std::string(k.str());
    const std::string pre = "calibration.parameters." + p.name + ".";
    if (!node.is_table()) throw fail("calibration.parameters." + p.name, "expected a table with key, min, max");
    if (!safe_name(p.name)) throw fail("calibration.parameters." + p.name, "names must be letters, digits, '_', '-', '.'");
    p.key = cfg.string(pre + "key", "");
    if (p.key.empty()) throw fail(pre + "key", "is required (the config key, e.g. \"contact.ball_ball.friction\")");
    p.min = cfg.required_number(pre + "min", Range{}, "(the key's unit)");
    p.max = cfg.required_number(pre + "max", Range{}, "(the key's unit)");
    if (!(p.min < p.max)) throw fail(pre + "max", "must be larger than min = " + num(p.min));
    p.log_scale = cfg.string(pre + "scale", "linear", {"linear", "log"}) == "log";
    if (p.log_scale && p.min <= 0.0) throw fail(pre + "min", "must be > 0 with scale = \"log\"");
    const double mid = from_unit(p, 0.5);
    p.start = cfg.number(pre + "start", mid, Range::closed(p.min, p.max), "(the key's unit)");
    plan.parameters.push_back(p);
  }
  const toml::node* curves = raw.at_path("calibration.curves").node();
  const toml::array* arr = curves ? curves->as_array() : nullptr;
  if (!arr || arr->empty()) throw fail("calibration.curves", "at least one [[calibration.curves]] table with file = \"...\" is required");
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const std::string key = "calibration.curves[" + std::to_string(i) + "]";
    const toml::table* t = (*arr)[i].as_table();
    if (!t) throw fail(key, "expected a table with file, name, set");
    for (const auto& [ck, cv] : *t) {
      const std::string n(ck.str());
      if (n != "file" && n != "name" && n != "set") throw fail(key + "." + n, "unknown key (allowed: file, name, set)");
    }
    Curve c;
    const auto file = (*t)["file"].value<std::string>();
    if (!file) throw fail(key + ".file", "is required: a string (TSV of ε_a q ε_v)");
    c.file = absolute_from(base, *file);
    if (!fs::is_regular_file(c.file)) throw fail(key + ".file", "file '" + c.file + "' not found");
    c.measured = read_measured_curve(c.file);
    c.name = (*t)["name"].value<std::string>().value_or(fs::path(c.file).stem().string());
    if (!safe_name(c.name)) throw fail(key + ".name", "'" + c.name + "' must be letters, digits, '_', '-', '.'");
    for (const auto& o : plan.curves)
      if (o.name == c.name) throw fail(key + ".name", "'" + c.name + "' is used by two curves");
    if (const toml::node* s = t->get("set")) {
      const toml::array* sa = s->as_array();
      if (!sa) throw fail(key + ".set", "expected an array of strings \"key=value\"");
      for (std::size_t j = 0; j < sa->size(); ++j) {
        const auto v = (*sa)[j].value<std::string>();
        if (!v || v->find('=') == std::string::npos || v->front() == '=')
          throw fail(key + ".set", "element " + std::to_string(j + 1) + ": expected a string \"key=value\"");
        c.overrides.push_back(*v);
      }
    }
    plan.curves.push_back(std::move(c));
  }
  cfg.reject_unknown_keys();
  return plan;
}

double to_unit(const Parameter& p, double v) {
  return p.log_scale ? std::log(v / p.min) / std::log(p.max / p.min) : (v - p.min) / (p.max - p.min);
}
double from_unit(const Parameter& p, double u) {
  return p.log_scale ? p.min * std::exp(u * std::log(p.max / p.min)) : p.min + u * (p.max - p.min);
}
double unit_derivative(const Parameter& p, double u) {
  return p.log_scale ? from_unit(p, u) * std::log(p.max / p.min) : p.max - p.min;
}

// ---- misfit and model

double strain_at_deviator(const std::vector<double>& ea, const std::vector<double>& q, double level) {
  const std::size_t n = std::min(ea.size(), q.size());
  if (n == 0) return kNaN;
  double e0 = 0.0, q0 = 0.0;  // the start of shearing, where the curve starts later
  std::size_t k = 0;
  if (!(ea[0] > 0.0)) e0 = ea[0], q0 = q[0], k = 1;
  if (q0 >= level) return e0;
  for (; k < n; ++k) {
    if (q[k] >= level) return e0 + (level - q0) / (q[k] - q0) * (ea[k] - e0);
    e0 = ea[k], q0 = q[k];
  }
  return ea[n - 1];
}

CurveTerms curve_terms(const std::vector<double>& out, const Curve& curve, const MisfitWeights& w) {
  const MeasuredCurve& m = curve.measured;
  const std::size_t n = m.eps_a.size();
  const MisfitScales scale = misfit_scales(m);
  CurveTerms t;
  std::vector<std::size_t> used;
  std::vector<double> ea, q;  // the simulated points used, for the stiffness target
  for (std::size_t i = 0; i < n; ++i)
    if (std::isfinite(out[i]) && std::isfinite(out[n + i])) {
      used.push_back(i);
      ea.push_back(m.eps_a[i]);
      q.push_back(out[i]);
    }
  if (used.empty()) {
    t.misfit = CurveMisfit{kNaN, kNaN, 0};
    t.stiffness_error = kNaN;
    return t;
  }
  // Per point (x − x_measured) / (scale √points): their squares sum to the normalised mean squares.
  const double per_point = 1.0 / std::sqrt(static_cast<double>(used.size()));
  double sq = 0.0, sv = 0.0;
  std::vector<double> dv;
  for (std::size_t i : used) {
    const double dq = (out[i] - m.q[i]) / scale.q;
    dv.push_back((out[n + i] - m.eps_v[i]) / scale.eps_v);
    t.residuals.push_back(dq * per_point);
    sq += dq * dq;
  }
  for (double v : dv) {
    t.residuals.push_back(std::sqrt(w.eps_v) * v * per_point);
    sv += v * v;
  }
  t.misfit = CurveMisfit{std::sqrt(sq) * per_point, std::sqrt(sv) * per_point, used.size()};
  // Secant moduli at fixed fractions of the measured peak: the strain to reach the same deviator, in log, so the
  // residual is the relative stiffness error and does not depend on the unit or size of q.
  const double q_peak = *std::max_element(m.q.begin(), m.q.end());
  const double level_weight = std::sqrt(w.stiffness / static_cast<double>(std::size(kStiffnessLevels)));
  double se = 0.0;
  for (double f : kStiffnessLevels) {
    double r = 0.0;
    if (q_peak > 0.0) {
      const double em = strain_at_deviator(m.eps_a, m.q, f * q_peak), es = strain_at_deviator(ea, q, f * q_peak);
      if (em > 0.0 && es > 0.0) r = std::log(em / es);
    }
    se += r * r;
    t.residuals.push_back(level_weight * r);
  }
  t.stiffness_error = std::sqrt(se / static_cast<double>(std::size(kStiffnessLevels)));
  return t;
}

Misfit total_misfit(const std::vector<std::vector<double>>& eps_a, const std::vector<std::vector<double>>& q,
                    const std::vector<std::vector<double>>& eps_v, const std::vector<Curve>& curves, const MisfitWeights& w) {
  Misfit m;
  for (std::size_t c = 0; c < curves.size(); ++c) {
    const CurveTerms t = curve_terms(curve_outputs(eps_a[c], q[c], eps_v[c], curves[c].measured), curves[c], w);
    m.curves.push_back(t.misfit);
    m.stiffness_error.push_back(t.stiffness_error);
    if (t.residuals.empty()) m.total = kNaN;
    m.residuals += t.residuals.size();
    for (double r : t.residuals) m.total += r * r;
  }
  return m;
}

std::vector<double> curve_outputs(const std::vector<double>& ea, const std::vector<double>& q, const std::vector<double>& ev,
                                  const MeasuredCurve& measured) {
  const std::size_t n = measured.eps_a.size();
  std::vector<double> out(2 * n, kNaN);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = measured.eps_a[i];
    if (ea.empty() || x < ea.front() || x > ea.back()) continue;
    // At a simulated strain itself the value is taken as it is (no rounding), so identical curves give 0 misfit.
    const auto k = static_cast<std::size_t>(std::lower_bound(ea.begin(), ea.end(), x) - ea.begin());
    if (ea[k] == x || k == 0) {
      out[i] = q[k], out[n + i] = ev[k];
      continue;
    }
    const double t = (x - ea[k - 1]) / (ea[k] - ea[k - 1]);
    out[i] = q[k - 1] + t * (q[k] - q[k - 1]);
    out[n + i] = ev[k - 1] + t * (ev[k] - ev[k - 1]);
  }
  return out;
}

CurveModel fit_model(const std::vector<Sample>& samples, const std::vector<double>& centre, double radius) {
  const std::size_t d = centre.size();
  std::vector<const Sample*> use;
  for (const auto& s : samples) {
    bool ok = true;
    for (const auto& o : s.outputs)
      for (double v : o) ok = ok && std::isfinite(v);
    if (ok) use.push_back(&s);
  }
  if (use.size() < d + 1)
    throw std::runtime_error("calibration: " + std::to_string(use.size()) + " complete sample(s), need " + std::to_string(d + 1) +
                             " for a linear model in " + std::to_string(d) + " parameters");
  const auto n = static_cast<Eigen::Index>(use.size());
  Eigen::MatrixXd a(n, static_cast<Eigen::Index>(d + 1));
  Eigen::VectorXd sw(n);
  const double scale = 2.0 * radius;
  for (Eigen::Index i = 0; i < n; ++i) {
    double r2 = 0.0;
    for (std::size_t j = 0; j < d; ++j) r2 += (use[i]->u[j] - centre[j]) * (use[i]->u[j] - centre[j]);
    sw(i) = std::sqrt(std::max(std::exp(-r2 / (2.0 * scale * scale)), 1e-3));
    a(i, 0) = sw(i);
    for (std::size_t j = 0; j < d; ++j) a(i, static_cast<Eigen::Index>(j + 1)) = sw(i) * (use[i]->u[j] - centre[j]);
  }
  const auto qr = a.colPivHouseholderQr();
  if (qr.rank() < static_cast<Eigen::Index>(d + 1))
    throw std::runtime_error("calibration: the samples do not span every parameter (linear model rank " +
                             std::to_string(qr.rank()) + " < " + std::to_string(d + 1) + ")");
  CurveModel m;
  m.centre = centre;
  m.runs = use.size();
  const std::size_t nc = use.front()->outputs.size();
  for (std::size_t c = 0; c < nc; ++c) {
    const std::size_t no = use.front()->outputs[c].size();
    Eigen::MatrixXd b(n, static_cast<Eigen::Index>(no));
    for (Eigen::Index i = 0; i < n; ++i)
      for (std::size_t o = 0; o < no; ++o) b(i, static_cast<Eigen::Index>(o)) = sw(i) * use[i]->outputs[c][o];
    const Eigen::MatrixXd coef = qr.solve(b);
    m.a.emplace_back(no);
    m.slope.emplace_back(no, std::vector<double>(d));
    for (std::size_t o = 0; o < no; ++o) {
      m.a[c][o] = coef(0, static_cast<Eigen::Index>(o));
      for (std::size_t j = 0; j < d; ++j) m.slope[c][o][j] = coef(static_cast<Eigen::Index>(j + 1), static_cast<Eigen::Index>(o));
    }
  }
  return m;
}

std::vector<double> model_residuals(const CurveModel& m, const std::vector<double>& u, const std::vector<Curve>& curves,
                                    const MisfitWeights& w) {
  std::vector<double> r;
  for (std::size_t c = 0; c < curves.size(); ++c) {
    std::vector<double> out(m.a[c].size());
    for (std::size_t o = 0; o < out.size(); ++o) {
      out[o] = m.a[c][o];
      for (std::size_t j = 0; j < u.size(); ++j) out[o] += m.slope[c][o][j] * (u[j] - m.centre[j]);
    }
    const CurveTerms t = curve_terms(out, curves[c], w);
    r.insert(r.end(), t.residuals.begin(), t.residuals.end());
  }
  return r;
}

double model_misfit(const CurveModel& m, const std::vector<double>& u, const std::vector<Curve>& curves, const MisfitWeights& w) {
  double f = 0.0;
  for (double r : model_residuals(m, u, curves, w)) f += r * r;
  return f;
}

namespace {

/// Residuals r and Jacobian J = dr/du at u (central differences; exact up to rounding for the residuals that are
/// linear in u, a local derivative for the stiffness residuals).
void residual_jacobian(const CurveModel& m, const std::vector<double>& u, const std::vector<Curve>& curves,
                       const MisfitWeights& w, std::vector<double>& r, std::vector<std::vector<double>>& jac) {
  constexpr double h = 1e-6;  // normalised units: far below any trust radius, far above rounding
  r = model_residuals(m, u, curves, w);
  jac.assign(u.size(), {});
  for (std::size_t j = 0; j < u.size(); ++j) {
    std::vector<double> up = u, um = u;
    up[j] += h;
    um[j] -= h;
    const auto rp = model_residuals(m, up, curves, w), rm = model_residuals(m, um, curves, w);
    jac[j].resize(r.size());
    for (std::size_t i = 0; i < r.size(); ++i) jac[j][i] = (rp[i] - rm[i]) / (2.0 * h);
  }
}

/// Gauss–Newton gradient 2Jᵀr and Hessian 2JᵀJ from residuals and Jacobian (jac[j] = dr/du_j).
void gauss_newton(const std::vector<double>& r, const std::vector<std::vector<double>>& jac, std::vector<double>& g,
                  std::vector<std::vector<double>>& h) {
  const std::size_t d = jac.size();
  g.assign(d, 0.0);
  h.assign(d, std::vector<double>(d, 0.0));
  for (std::size_t j = 0; j < d; ++j) {
    for (std::size_t i = 0; i < r.size(); ++i) g[j] += 2.0 * jac[j][i] * r[i];
    for (std::size_t k = 0; k < d; ++k)
      for (std::size_t i = 0; i < r.size(); ++i) h[j][k] += 2.0 * jac[j][i] * jac[k][i];
  }
}

/// Minimise gᵀs + ½ sᵀHs over lo ≤ s ≤ hi by projected coordinate descent (H positive semi-definite: JᵀJ).
std::vector<double> box_quadratic_minimum(const std::vector<double>& g, const std::vector<std::vector<double>>& h,
                                          const std::vector<double>& lo, const std::vector<double>& hi) {
  const std::size_t d = g.size();
  std::vector<double> s(d, 0.0);
  for (std::size_t j = 0; j < d; ++j) s[j] = std::clamp(0.0, lo[j], hi[j]);
  for (int sweep = 0; sweep < 500; ++sweep) {
    double change = 0.0;
    for (std::size_t j = 0; j < d; ++j) {
      double r = g[j];
      for (std::size_t k = 0; k < d; ++k) r += h[j][k] * s[k];
      // a parameter the model does not see goes to the bound its gradient points to
      const double t = h[j][j] > 0.0 ? std::clamp(s[j] - r / h[j][j], lo[j], hi[j]) : r > 0 ? lo[j] : r < 0 ? hi[j] : s[j];
      change = std::max(change, std::fabs(t - s[j]));
      s[j] = t;
    }
    if (change < 1e-12) break;
  }
  return s;
}

}  // namespace

void model_quadratic(const CurveModel& m, const std::vector<Curve>& curves, const MisfitWeights& w, std::vector<double>& g,
                     std::vector<std::vector<double>>& h, double& value) {
  std::vector<double> r;
  std::vector<std::vector<double>> jac;
  residual_jacobian(m, m.centre, curves, w, r, jac);
  gauss_newton(r, jac, g, h);
  value = 0.0;
  for (double x : r) value += x * x;
}

std::vector<double> minimise_model(const CurveModel& m, const std::vector<Curve>& curves, const MisfitWeights& w, double radius) {
  const std::size_t d = model_dims(m);
  std::vector<double> lo(d), hi(d), x = m.centre;
  for (std::size_t j = 0; j < d; ++j) {
    lo[j] = std::max(0.0, m.centre[j] - radius);
    hi[j] = std::min(1.0, m.centre[j] + radius);
  }
  double f = model_misfit(m, x, curves, w);
  // With only the (quadratic) q and ε_v terms the first step is the exact minimiser; the stiffness residuals are
  // not linear in u, hence the repeated linearisation and the step halving on the model's own misfit.
  for (int iteration = 0; iteration < 30; ++iteration) {
    std::vector<double> r, g, lo_s(d), hi_s(d);
    std::vector<std::vector<double>> jac, h;
    residual_jacobian(m, x, curves, w, r, jac);
    gauss_newton(r, jac, g, h);
    for (std::size_t j = 0; j < d; ++j) lo_s[j] = lo[j] - x[j], hi_s[j] = hi[j] - x[j];
    const std::vector<double> s = box_quadratic_minimum(g, h, lo_s, hi_s);
    double t = 1.0, step = 0.0;
    for (int halving = 0; halving < 30; ++halving, t *= 0.5) {
      std::vector<double> y = x;
      for (std::size_t j = 0; j < d; ++j) y[j] = std::clamp(x[j] + t * s[j], lo[j], hi[j]);
      const double fy = model_misfit(m, y, curves, w);
      if (fy < f) {
        for (std::size_t j = 0; j < d; ++j) step = std::max(step, std::fabs(y[j] - x[j]));
        x = y, f = fy;
        break;
      }
    }
    if (step < 1e-10) break;
  }
  return x;
}

// ---- the command

namespace {

struct Point {
  int id = 0, iteration = 0;
  std::string role;  ///< initial, step, refresh
  std::vector<double> u, values;
  std::vector<std::string> run_dirs;  ///< per curve
  std::string status;                 ///< finished, failed, short (did not reach the measured strains)
  Misfit misfit;
  Sample sample;
  std::vector<std::vector<double>> ea, q, ev;  ///< simulated curves, per curve
};

std::string set_name(int id) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "s%03d", id);
  return buf;
}

void evaluate(Point& p, const Plan& plan) {
  const std::size_t nc = plan.curves.size();
  p.ea.assign(nc, {});
  p.q.assign(nc, {});
  p.ev.assign(nc, {});
  p.sample.u = p.u;
  p.sample.outputs.assign(nc, {});
  p.status = "finished";
  for (std::size_t c = 0; c < nc; ++c) {
    if (batch::manifest_status(p.run_dirs[c]) != "finished" || !fs::is_regular_file(p.run_dirs[c] + "/series.tsv")) {
      p.status = "failed";
      continue;
    }
    const auto series = batch::read_series_file(p.run_dirs[c] + "/series.tsv");
    for (const char* col : {"eps_a", "q", "eps_v"})
      if (!series.count(col)) throw InputError(p.run_dirs[c] + "/series.tsv: no column '" + col + "'");
    p.ea[c] = series.at("eps_a");
    p.q[c] = series.at("q");
    p.ev[c] = series.at("eps_v");
    p.sample.outputs[c] = curve_outputs(p.ea[c], p.q[c], p.ev[c], plan.curves[c].measured);
    for (double v : p.sample.outputs[c])
      if (!std::isfinite(v) && p.status == "finished") p.status = "short";
  }
  if (p.status == "failed") {
    p.misfit = Misfit{};
    p.misfit.total = kNaN;
    p.misfit.curves.assign(nc, CurveMisfit{kNaN, kNaN, 0});
    p.misfit.stiffness_error.assign(nc, kNaN);
  } else {
    p.misfit = total_misfit(p.ea, p.q, p.ev, plan.curves, plan.weights);
  }
}

std::string format_table(const Plan& plan, const std::vector<Point>& pts) {
  std::ostringstream s;
  s << "set\titeration\trole\tstatus";
  for (const auto& p : plan.parameters) s << "\t" << p.name;
  s << "\tmisfit";
  for (const auto& c : plan.curves) s << "\tq_nrmse_" << c.name << "\teps_v_nrmse_" << c.name << "\tstiffness_error_" << c.name;
  s << "\n";
  for (const auto& p : pts) {
    s << set_name(p.id) << "\t" << p.iteration << "\t" << p.role << "\t" << p.status;
    for (double v : p.values) s << "\t" << num(v);
    s << "\t" << num(p.misfit.total);
    for (std::size_t c = 0; c < p.misfit.curves.size(); ++c)
      s << "\t" << num(p.misfit.curves[c].q_nrmse) << "\t" << num(p.misfit.curves[c].eps_v_nrmse) << "\t"
        << num(p.misfit.stiffness_error[c]);
    s << "\n";
  }
  return s.str();
}

void write_fit_plots(const Plan& plan, const Point& best, std::vector<std::string>& files) {
  for (std::size_t c = 0; c < plan.curves.size(); ++c) {
    const MeasuredCurve& m = plan.curves[c].measured;
    plot::FigureGrid fig(1, 2, 640, 480);
    const auto pct = [](std::vector<double> v) {
      for (double& x : v) x *= 100.0;
      return v;
    };
    const auto kpa = [](std::vector<double> v) {
      for (double& x : v) x *= 1e-3;
      return v;
    };
    plot::LinePlot& a = fig.panel(0, 0);
    a.title("q – ε_{a}: " + plan.curves[c].name).x_label("ε_{a}", "%").y_label("q", "kPa").grid();
    a.add_markers("measured", pct(m.eps_a), kpa(m.q));
    a.add_line("best fit", pct(best.ea[c]), kpa(best.q[c]));
    plot::LinePlot& b = fig.panel(0, 1);
    b.title("ε_{v} – ε_{a}: " + plan.curves[c].name).x_label("ε_{a}", "%").y_label("ε_{v}", "%").grid();
    b.add_markers("measured", pct(m.eps_a), pct(m.eps_v));
    b.add_line("best fit", pct(best.ea[c]), pct(best.ev[c]));
    const std::string file = (fs::path(plan.out_dir) / ("fit_" + plan.curves[c].name + ".png")).string();
    fig.save(file);
    files.push_back(file);
  }
}

std::string misfit_definition(const MisfitWeights& w) {
  std::string levels;
  for (double f : kStiffnessLevels) levels += (levels.empty() ? "" : ", ") + num(f);
  return "sum over curves of q_nrmse^2 + " + num(w.eps_v) + " * eps_v_nrmse^2 + " + num(w.stiffness) +
         " * mean over f in {" + levels + "} of ln^2(E_f,sim / E_f,measured), E_f the secant modulus at f * measured peak q";
}

}  // namespace

namespace {

/// A point `r` from `c` along axis j (towards `sign`, or the other way where that leaves the unit box).
std::vector<double> axis_point(const std::vector<double>& c, std::size_t j, double r, int sign) {
  std::vector<double> u = c;
  double t = c[j] + sign * r;
  if (t > 1.0 || t < 0.0) t = c[j] - sign * r;
  u[j] = std::clamp(t, 0.0, 1.0);
  return u;
}

/// Iteration 0: the start and one point per parameter at ±radius (inside the box), more axis points to fill the pool.
std::vector<Point> initial_sets(const Plan& plan, const std::vector<double>& start, double radius) {
  const std::size_t d = plan.parameters.size(), nc = plan.curves.size();
  std::size_t n0 = d + 1;
  while ((n0 * nc) % static_cast<std::size_t>(plan.jobs) != 0 && n0 < 2 * d + 1) ++n0;
  std::vector<Point> sets;
  for (std::size_t i = 0; i < n0; ++i) {
    Point p;
    p.role = "initial";
    p.u = i == 0 ? start : axis_point(start, (i - 1) % d, radius, (i - 1) / d == 0 ? +1 : -1);
    sets.push_back(p);
  }
  return sets;
}

/// Uncertainty of the best set: Gauss–Newton covariance of the model there, σ² (JᵀJ)⁻¹ = σ² 2 H⁻¹ with
/// σ² = F_min / (residuals − parameters); NaN where it is not defined.
std::vector<double> standard_deviations(const Plan& plan, const std::vector<Point>& pts, const Point& best,
                                        double radius) {
  const std::size_t d = plan.parameters.size();
  std::vector<double> sd(d, kNaN);
  const std::size_t residuals = best.misfit.residuals;
  std::vector<std::vector<double>> hess;
  try {
    std::vector<Sample> samples;
    for (const auto& p : pts)
      if (p.status == "finished") samples.push_back(p.sample);
    const CurveModel model = fit_model(samples, best.u, std::max(radius, plan.min_radius));
    std::vector<double> g;
    double f0 = 0;
    model_quadratic(model, plan.curves, plan.weights, g, hess, f0);
    Eigen::MatrixXd h(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(d));
    for (std::size_t j = 0; j < d; ++j)
      for (std::size_t k = 0; k < d; ++k) h(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(k)) = hess[j][k];
    const auto lu = h.fullPivLu();
    if (lu.isInvertible() && residuals > d) {
      const Eigen::MatrixXd cov = 2.0 * best.misfit.total / static_cast<double>(residuals - d) * lu.inverse();
      for (std::size_t j = 0; j < d; ++j) {
        const double v = cov(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(j));
        if (v >= 0) sd[j] = std::sqrt(v) * unit_derivative(plan.parameters[j], best.u[j]);
      }
    }
  } catch (const std::runtime_error&) {}
  return sd;
}

/// result.json of a calibration: the best set, its misfit per curve, uncertainties and how the search ended.
Json result_json(const Plan& plan, const Point& best, const std::vector<double>& sd, std::size_t sets, int runs_used,
                 int iteration, double radius, const std::string& stop_reason) {
  Json js;
  js["best_set"] = set_name(best.id);
  js["misfit"] = best.misfit.total;
  js["misfit_definition"] = misfit_definition(plan.weights);
  Json values = Json::object(), keys = Json::object(), deviations = Json::object();
  for (std::size_t j = 0; j < plan.parameters.size(); ++j) {
    values[plan.parameters[j].name] = best.values[j];
    keys[plan.parameters[j].name] = plan.parameters[j].key;
    deviations[plan.parameters[j].name] = sd[j];
  }
  js["parameters"] = values;
  js["keys"] = keys;
  js["standard_deviation"] = deviations;
  js["uncertainty_method"] =
      "Gauss-Newton covariance of the local linear curve model at the best set: sigma^2 * 2 H^-1, sigma^2 = misfit / "
      "(residuals - parameters)";
  Json curves = Json::object();
  for (std::size_t c = 0; c < plan.curves.size(); ++c)
    curves[plan.curves[c].name] = {{"q_nrmse", best.misfit.curves[c].q_nrmse},
                                   {"eps_v_nrmse", best.misfit.curves[c].eps_v_nrmse},
                                   {"stiffness_error", best.misfit.stiffness_error[c]},
                                   {"points", best.misfit.curves[c].points}};
  js["curves"] = curves;
  js["parameter_sets"] = sets;
  js["runs"] = runs_used;
  js["iterations"] = iteration;
  js["final_radius"] = radius;
  js["stop_reason"] = stop_reason;
  return js;
}

/// The trust-region search of one calibration: the parameter sets run so far, the runs used, the radius.
class Search {
 public:
  Search(const Plan& plan, bool quiet)
      : plan_(plan), quiet_(quiet), binary_(batch::self_executable()), d_(plan.parameters.size()),
        nc_(plan.curves.size()), radius_(plan.initial_radius) {
    // Parameter sets per iteration: keep the pool full (a multiple of jobs runs), at least 2 (step + refresh).
    batch_sets_ = plan.batch;
    if (batch_sets_ == 0) batch_sets_ = std::max(2, (plan.jobs + static_cast<int>(nc_) - 1) / static_cast<int>(nc_));
  }

  bool stopped() const { return stopped_; }

  /// Iteration 0: the sets around the start.
  void start() {
    std::vector<double> start(d_);
    for (std::size_t j = 0; j < d_; ++j) start[j] = to_unit(plan_.parameters[j], plan_.parameters[j].start);
    std::vector<Point> sets = initial_sets(plan_, start, radius_);
    log("iteration 0: " + std::to_string(sets.size()) + " parameter set(s) x " + std::to_string(nc_) + " curve(s)");
    run_sets(sets);
  }

  /// One iteration: fit the curve model around the best set, run its step and the refresh sets, adapt the
  /// radius. Empty to go on, else why the search ends.
  std::optional<std::string> iterate() {
    const std::size_t b = best_index();
    if (b == pts_.size()) return "no run finished";
    log("best so far " + set_name(pts_[b].id) + " misfit " + num(pts_[b].misfit.total) + ", radius " + num(radius_) +
        ", runs " + std::to_string(runs_used_));
    if (pts_[b].misfit.total <= plan_.target_misfit) return "target_misfit";
    if (radius_ < plan_.min_radius) return "min_radius";
    if (runs_used_ + static_cast<int>(nc_) > plan_.max_runs) return "max_runs";
    if (++iteration_ > plan_.max_iterations) return "max_iterations";
    std::vector<Sample> samples;
    for (const auto& p : pts_)
      if (p.status == "finished") samples.push_back(p.sample);
    CurveModel model;
    try {
      model = fit_model(samples, pts_[b].u, radius_);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    const double best_f = pts_[b].misfit.total;
    const std::vector<double> step = minimise_model(model, plan_.curves, plan_.weights, radius_);
    const double predicted = model_misfit(model, step, plan_.curves, plan_.weights);
    double step_len = 0.0;
    for (std::size_t j = 0; j < d_; ++j) step_len = std::max(step_len, std::fabs(step[j] - pts_[b].u[j]));
    const std::size_t first = pts_.size();
    if (run_sets(next_sets(pts_[b].u, step, step_len)) == 0) return "max_runs";
    const double actual = pts_[first].role == "step" ? pts_[first].misfit.total : kNaN;
    const double expected_gain = best_f - predicted;
    const double ratio = std::isfinite(actual) && expected_gain > 0 ? (best_f - actual) / expected_gain : -1.0;
    log("iteration " + std::to_string(iteration_) + ": step predicted " + num(predicted) + ", got " + num(actual) +
        " (ratio " + num(ratio) + ")");
    if (ratio > 0.75 && step_len > 0.9 * radius_) radius_ = std::min(2.0 * radius_, 0.5);
    else if (ratio < 0.25) radius_ *= 0.5;
    return std::nullopt;
  }

  /// calibration.tsv, result.json and the fit plots of the best set; the exit code.
  int finish(const std::string& stop_reason) {
    const std::size_t b = best_index();
    write_file_atomically(table_file(), format_table(plan_, pts_));
    if (b == pts_.size()) {
      std::fprintf(stderr, "[calibrate] no parameter set finished every run (see %s/runs/*/log.txt)\n",
                   plan_.out_dir.c_str());
      return stopped_ ? kExitInterrupted : 3;
    }
    const Point& best = pts_[b];
    const std::vector<double> sd = standard_deviations(plan_, pts_, best, radius_);
    const std::string result = (fs::path(plan_.out_dir) / "result.json").string();
    write_json_file(result, result_json(plan_, best, sd, pts_.size(), runs_used_, iteration_, radius_, stop_reason));
    std::vector<std::string> files = {table_file(), result};
    if (best.status != "failed") write_fit_plots(plan_, best, files);
    for (const auto& f : files) std::printf("%s\n", f.c_str());
    log("best " + set_name(best.id) + " misfit " + num(best.misfit.total) + " after " + std::to_string(runs_used_) +
        " runs (" + stop_reason + ")");
    return stopped_ ? kExitInterrupted : 0;
  }

 private:
  void log(const std::string& s) const {
    if (!quiet_) std::fprintf(stderr, "[calibrate] %s\n", s.c_str());
  }
  std::string table_file() const { return (fs::path(plan_.out_dir) / "calibration.tsv").string(); }

  std::size_t best_index() const {
    std::size_t b = pts_.size();
    for (std::size_t i = 0; i < pts_.size(); ++i)
      if (pts_[i].status != "failed" && std::isfinite(pts_[i].misfit.total) &&
          (b == pts_.size() || pts_[i].misfit.total < pts_[b].misfit.total))
        b = i;
    return b;
  }

  /// The model's step (unless it stays at the best set `best_u`) and refresh sets along the axes around it.
  std::vector<Point> next_sets(const std::vector<double>& best_u, const std::vector<double>& step, double step_len) {
    std::vector<Point> sets;
    if (step_len > 1e-9) {
      Point p;
      p.role = "step";
      p.iteration = iteration_;
      p.u = step;
      sets.push_back(p);
    }
    const std::vector<double> around = sets.empty() ? best_u : step;
    const double refresh_r = std::max(0.5 * radius_, plan_.min_radius);
    while (static_cast<int>(sets.size()) < batch_sets_) {
      Point p;
      p.role = "refresh";
      p.iteration = iteration_;
      const std::size_t j = axis_cursor_ % d_;
      p.u = axis_point(around, j, refresh_r, (axis_cursor_ / d_) % 2 == 0 ? -1 : +1);
      ++axis_cursor_;
      sets.push_back(p);
    }
    return sets;
  }

  /// Run every curve of `sets` (as many sets as the run budget leaves) in the pool, evaluate them and rewrite
  /// calibration.tsv; the number of sets run.
  std::size_t run_sets(std::vector<Point> sets) {
    const int room = (plan_.max_runs - runs_used_) / static_cast<int>(nc_);
    if (static_cast<int>(sets.size()) > room) sets.resize(static_cast<std::size_t>(std::max(room, 0)));
    std::vector<batch::PoolJob> jobs_list;
    for (auto& p : sets) {
      p.id = static_cast<int>(pts_.size() + (&p - sets.data()));
      p.values.clear();
      for (std::size_t j = 0; j < d_; ++j) p.values.push_back(from_unit(plan_.parameters[j], p.u[j]));
      for (std::size_t c = 0; c < nc_; ++c) {
        const batch::RunSpec r = run_spec(p, c);
        p.run_dirs.push_back(r.out_dir);
        jobs_list.push_back(
            {r.description, batch::run_argv(r, binary_), r.out_dir, r.out_dir + "/log.txt", r.threads, {}});
      }
    }
    if (sets.empty()) return 0;
    const batch::PoolReport rep = batch::run_pool(jobs_list, plan_.jobs, true);
    stopped_ = rep.stopped;
    runs_used_ += static_cast<int>(jobs_list.size());
    for (auto& p : sets) {
      evaluate(p, plan_);
      pts_.push_back(std::move(p));
    }
    write_file_atomically(table_file(), format_table(plan_, pts_));
    return sets.size();
  }

  /// The run of set `p` on curve `c`: the plan's overrides, the curve's, then the set's values.
  batch::RunSpec run_spec(const Point& p, std::size_t c) const {
    batch::RunSpec r;
    r.description = set_name(p.id) + "_" + plan_.curves[c].name;
    r.threads = plan_.threads;
    r.config = plan_.base_config;
    r.out_dir = (fs::path(plan_.out_dir) / "runs" / r.description).string();
    r.overrides = plan_.overrides;
    r.overrides.insert(r.overrides.end(), plan_.curves[c].overrides.begin(), plan_.curves[c].overrides.end());
    for (std::size_t j = 0; j < d_; ++j)
      r.overrides.push_back(plan_.parameters[j].key + "=" + batch::toml_number(p.values[j]));
    return r;
  }

  const Plan& plan_;
  bool quiet_;
  std::string binary_;
  std::size_t d_, nc_;
  int batch_sets_ = 2;
  std::vector<Point> pts_;
  int runs_used_ = 0;
  bool stopped_ = false;
  double radius_;
  int iteration_ = 0;
  std::size_t axis_cursor_ = 0;
};

}  // namespace

int calibrate_command(const CalibrateOptions& o) {
  Plan plan = read_plan(o.plan_file);
  if (!o.out_dir.empty()) plan.out_dir = fs::absolute(o.out_dir).lexically_normal().string();
  if (o.jobs > 0) plan.jobs = o.jobs;
  if (o.threads > 0) plan.threads = o.threads;
  fs::create_directories(plan.out_dir);
  Search search(plan, o.quiet);
  search.start();
  std::string stop_reason = "max_iterations";
  while (!search.stopped()) {
    if (std::optional<std::string> why = search.iterate()) {
      stop_reason = *why;
      break;
    }
  }
  return search.finish(stop_reason);
}

}  // namespace grainlab::calibration
