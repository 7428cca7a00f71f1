#pragma once
/// @file calibration.hpp
/// @brief `grainlab calibrate PLAN.toml`: contact parameters (E*, kn/ks, μ, μr or any numeric config keys)
/// from one or more measured triaxial curves (ε_a q ε_v), by iterative design and refit: each iteration runs a
/// small batch of triaxials through the local pool in parallel around the current centre, fits a local linear
/// model of the simulated curves (q and ε_v at the measured ε_a) in the normalised parameters, and moves to the
/// minimiser of the misfit of the model's curves inside a trust region that shrinks when a step fails
/// (docs/physics-choices.md "Calibration"). Misfit of a parameter set:
///   F = Σ_curves [ q_nrmse² + w ε_v_nrmse² ]   (curve_misfit of protocols/triaxial.hpp, w = eps_v_weight).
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

struct Plan {
  std::string source, name;
  std::string base_config;             ///< triaxial config of every run (absolute)
  std::string out_dir;                 ///< calibration directory (absolute)
  std::vector<std::string> overrides;  ///< `key=value` for every run
  std::vector<Parameter> parameters;
  std::vector<Curve> curves;
  double eps_v_weight = 1.0;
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

/// F of one simulated curve set: per curve q_nrmse² + w eps_v_nrmse² (curve_misfit), summed.
struct Misfit {
  std::vector<CurveMisfit> curves;
  double total = 0;
};
Misfit total_misfit(const std::vector<std::vector<double>>& eps_a, const std::vector<std::vector<double>>& q,
                    const std::vector<std::vector<double>>& eps_v, const std::vector<Curve>& curves, double eps_v_weight);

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
/// The model's misfit at u (curve_misfit of the predicted curves against the measured ones).
double model_misfit(const CurveModel& m, const std::vector<double>& u, const std::vector<Curve>& curves, double eps_v_weight);
/// The model's misfit is quadratic in u: its gradient and Hessian at the centre (exact by central differences).
void model_quadratic(const CurveModel& m, const std::vector<Curve>& curves, double eps_v_weight, std::vector<double>& gradient,
                     std::vector<std::vector<double>>& hessian, double& value);
/// Minimise the model's misfit over the box [max(0, c − r), min(1, c + r)] (projected coordinate descent).
std::vector<double> minimise_model(const CurveModel& m, const std::vector<Curve>& curves, double eps_v_weight, double radius);

/// `grainlab calibrate PLAN.toml [--out DIR] [--jobs K] [--threads T] [--quiet]`: writes DIR/calibration.tsv,
/// DIR/result.json, DIR/fit_<curve>.png. 0: done; 3: a run of the best set failed; 75: stopped by a signal.
int calibrate_command(const std::vector<std::string>& args);

}  // namespace grainlab::calibration
