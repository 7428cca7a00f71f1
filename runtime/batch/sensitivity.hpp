#pragma once
/// @file sensitivity.hpp
/// @brief `grainlab sensitivity DIR`: the effect of each swept parameter on each summary metric of the
/// finished runs of a sweep (a one-at-a-time design around a base point, or a grid / LHS / Sobol design),
/// from a least-squares linear model y = b0 + Σ b_j x_j over the finished runs.
#include <string>
#include <vector>

#include "runtime/batch/collect.hpp"

namespace grainlab::batch {

struct SensitivityRow {
  std::string metric, parameter;
  double slope = 0.0;         ///< b_j, metric unit per parameter unit
  double elasticity = 0.0;    ///< b_j x̄_j / ȳ: relative change of the metric per relative change of x_j
  double standardized = 0.0;  ///< b_j σ_xj / σ_y (standardized regression coefficient)
  double r_squared = 0.0;     ///< of the metric's whole linear model
  std::size_t runs = 0;       ///< finished runs with a finite value of the metric
};

/// One row per (metric, parameter). InputError names a parameter or metric that is not a column of the
/// table, and a metric with fewer finite values than parameters + 1 (the model would be underdetermined).
std::vector<SensitivityRow> linear_sensitivity(const CollectTable& table, const std::vector<std::string>& parameters,
                                               const std::vector<std::string>& metrics);

/// One PNG per metric, `DIR/sensitivity_<metric>.png`: a panel per parameter, the metric against it. For a
/// one-at-a-time design (every finished run differs from the first row, the base, in at most one parameter)
/// a panel shows the base run and the runs varying that parameter, as a line in parameter order; for any
/// other design every finished run is a marker. Returns the files written.
std::vector<std::string> write_sensitivity_plots(const CollectTable& table, const std::vector<std::string>& parameters,
                                                 const std::vector<std::string>& metrics, const std::string& dir);

std::string format_sensitivity_tsv(const std::vector<SensitivityRow>& rows);

struct SensitivityOptions {
  std::string dir;                   ///< sweep directory
  std::vector<std::string> metrics;  ///< none: e50_pa, phi_peak_deg, phi_cs_deg, dilatancy_angle_deg, e0, those present
};

/// `grainlab sensitivity DIR`: DIR/sensitivity.tsv and the plots.
int sensitivity_command(const SensitivityOptions& options);

}  // namespace grainlab::batch
