#pragma once
/// @file calibration.hpp
/// @brief `grainlab calibrate PLAN.toml`: contact parameters (E*, kn/ks, μ, μr or any numeric config keys)
/// from one or more measured triaxial curves (ε_a q ε_v), by iterative design and refit: each iteration runs a
/// small batch of triaxials through the local pool in parallel around the current centre, fits a local linear
/// model of the simulated curves (q and ε_v at the measured ε_a) in the normalised parameters, and moves to the
/// minimiser of the misfit of the model's curves inside a trust region that shrinks when a step fails
/// (docs/physics-choices.md "Calibration"). Misfit of a parameter set (curve_terms, the one definition used for
/// the runs and for the model):
///   F = Σ_curves [ q_nrmse² + w ε_v_nrmse² + w_E · mean_f ln²(E_f,sim / E_f,measured) ]
/// with q_nrmse, ε_v_nrmse normalised as curve_misfit of protocols/triaxial.hpp (w = eps_v_weight) and E_f the
/// secant modulus f q_peak / ε_f at the deviator levels f = kStiffnessLevels of the measured peak
/// (w_E = stiffness_weight): the RMS of q alone hardly sees E*, which shapes only the first tenths of a percent
/// of the curve.
#include <cstdint>
#include <string>
#include <vector>

#include "protocols/triaxial.hpp"

namespace grainlab::calibration {

struct Parameter {
  std::string name;   ///< column name
  std::string key;    ///< config key (`--set key=value`)
  double min = 0, max = 0;
  bool log_scale = false;  ///< normalised coordinate u = ln(x/min)/ln(max/min) instead of (x−min)/(max−min)
  double start = 0;        ///< first centre (default: the middle of the normalised range)
};

struct Curve {
  std::string name;                    ///< run-name suffix and column suffix (default: the file stem)
  std::string file;                    ///< absolute path
  MeasuredCurve measured;
  std::vector<std::string> overrides;  ///< `key=value` of this test (confining stress, target void ratio, …)
};

/// Weights of the misfit terms besides q (which has weight 1).
struct MisfitWeights {
  double eps_v = 1.0;      ///< w (`calibration.eps_v_weight`)
  double stiffness = 1.0;  ///< w_E (`calibration.stiffness_weight`)
};

/// Deviator levels of the stiffness target, fractions of the measured peak q: E25 and the geotechnical E50.
inline constexpr double kStiffnessLevels[] = {0.25, 0.5};

struct Plan {
  std::string source, name;
  std::string base_config;             ///< triaxial config of every run (absolute)
  std::string out_dir;                 ///< calibration directory (absolute)
  std::vector<std::string> overrides;  ///< `key=value` for every run
  std::vector<Parameter> parameters;
  std::vector<Curve> curves;
  MisfitWeights weights;
  int jobs = 1, threads = 1;
  int batch = 0;            ///< parameter sets per iteration (after the first); 0: max(jobs / curves, 1) rounded so the pool stays full
  int max_runs = 60;        ///< triaxial runs in all (parameter sets × curves)
  int max_iterations = 15;
  double initial_radius = 0.25;  ///< trust-region half width in normalised units
  double min_radius = 0.01;      ///< stop when the radius falls below
  double target_misfit = 0.0;    ///< stop when the best F is at or below
};

/// Read and validate a plan (InputError naming the file and key).
Plan read_plan(const std::string& path);

double to_unit(const Parameter& p, double value);
double from_unit(const Parameter& p, double u);
/// d value / d u at u (for the uncertainty in physical units).
double unit_derivative(const Parameter& p, double u);

/// Axial strain at which the polyline through (ε_a, q) — preceded by the origin (0, 0) where ε_a starts above 0,
/// since a drained test starts shearing at q = 0 — first reaches q = level (linear interpolation); the last ε_a
/// where it never does (a curve too weak to reach the level counts as reaching it at the end: the largest
/// strain, the softest secant). NaN for an empty curve.
double strain_at_deviator(const std::vector<double>& eps_a, const std::vector<double>& q, double level);

/// The misfit of one curve from its simulated outputs at the measured ε_a (as CurveModel::a: q at the n measured
/// ε_a, then ε_v at them; NaN where the run did not get there, those points are left out):
///   Σ residuals² = q_nrmse² + w ε_v_nrmse² + w_E mean_f ln²(ε_f,measured / ε_f,sim)
/// with ε_f = strain_at_deviator(f q_peak,measured) of the measured curve and of the simulated points, so
/// ln(ε_f,measured / ε_f,sim) = ln(E_f,sim / E_f,measured). Every residual is 0 for identical outputs.
struct CurveTerms {
  std::vector<double> residuals;  ///< q per used point, ε_v per used point, then one per stiffness level
  CurveMisfit misfit;             ///< q_nrmse, eps_v_nrmse, points
  double stiffness_error = 0;     ///< RMS over the levels of ln(E_sim / E_measured) (NaN without points)
};
CurveTerms curve_terms(const std::vector<double>& outputs, const Curve& curve, const MisfitWeights& weights);

/// F of one simulated curve set: the sum over curves of the squared curve_terms residuals of its outputs at the
/// measured ε_a (curve_outputs).
struct Misfit {
  std::vector<CurveMisfit> curves;
  std::vector<double> stiffness_error;  ///< per curve
  std::size_t residuals = 0;            ///< residuals in F
  double total = 0;
};
Misfit total_misfit(const std::vector<std::vector<double>>& eps_a, const std::vector<std::vector<double>>& q,
                    const std::vector<std::vector<double>>& eps_v, const std::vector<Curve>& curves,
                    const MisfitWeights& weights);

/// Linear model of the simulated curves (q and ε_v at the measured ε_a of each curve) around a centre.
struct CurveModel {
  std::vector<double> centre;              ///< normalised
  std::vector<std::vector<double>> a;      ///< per curve: [q at the n measured ε_a …, ε_v at them …]
  std::vector<std::vector<std::vector<double>>> slope;  ///< per curve, per output, per parameter
  std::size_t runs = 0;                    ///< samples with non-zero weight used
};
/// One evaluated parameter set: normalised coordinates and its simulated outputs (as CurveModel::a; NaN where
/// the run did not reach a measured ε_a).
struct Sample {
  std::vector<double> u;
  std::vector<std::vector<double>> outputs;
};
/// Outputs of a simulated curve at the measured ε_a (linear interpolation; NaN outside the simulated range).
std::vector<double> curve_outputs(const std::vector<double>& sim_eps_a, const std::vector<double>& sim_q,
                                  const std::vector<double>& sim_eps_v, const MeasuredCurve& measured);
/// Weighted least squares (weight exp(−|u − centre|² / (2 (2 radius)²))) over the samples; outputs with a NaN in
/// any sample are taken from the nearest sample that has them, with zero slope. Throws std::runtime_error when
/// fewer than d + 1 affinely independent samples are available.
CurveModel fit_model(const std::vector<Sample>& samples, const std::vector<double>& centre, double radius);
/// The model's residuals at u (curve_terms of the predicted outputs, curve after curve).
std::vector<double> model_residuals(const CurveModel& m, const std::vector<double>& u, const std::vector<Curve>& curves,
                                    const MisfitWeights& weights);
/// The model's misfit at u (Σ model_residuals²).
double model_misfit(const CurveModel& m, const std::vector<double>& u, const std::vector<Curve>& curves,
                    const MisfitWeights& weights);
/// Gauss–Newton gradient 2Jᵀr and Hessian 2JᵀJ of the model's misfit at the centre, J = dr/du by central
/// differences. Exact for the q and ε_v residuals (linear in u, so that part of F is quadratic); the stiffness
/// residuals are linearised at the centre.
void model_quadratic(const CurveModel& m, const std::vector<Curve>& curves, const MisfitWeights& weights,
                     std::vector<double>& gradient, std::vector<std::vector<double>>& hessian, double& value);
/// Minimise the model's misfit over the box [max(0, c − r), min(1, c + r)]: Gauss–Newton steps (each a
/// box-constrained quadratic by projected coordinate descent), halved until the model's own misfit falls.
std::vector<double> minimise_model(const CurveModel& m, const std::vector<Curve>& curves, const MisfitWeights& weights,
                                   double radius);

struct CalibrateOptions {
  std::string plan_file;
  std::string out_dir;  ///< replaces the plan's calibration.out when not empty
  int jobs = 0;         ///< runs at once; 0: the plan's
  int threads = 0;      ///< threads per run; 0: the plan's
  bool quiet = false;
};

/// `grainlab calibrate PLAN.toml [--out DIR] [--jobs K] [--threads T] [--quiet]`: writes DIR/calibration.tsv,
/// DIR/result.json, DIR/fit_<curve>.png. 0: done; 3: a run of the best set failed; 75: stopped by a signal.
int calibrate_command(const CalibrateOptions& options);

}  // namespace grainlab::calibration
