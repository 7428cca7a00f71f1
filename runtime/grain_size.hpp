#pragma once
/// @file grain_size.hpp
/// @brief Grain size distributions (docs/physics.md §5.1, §8.3): a sieve table read from a config or the sand
/// asset, truncation at passing fractions, a particle scale factor, and a seeded sampler that fills each
/// sieve bin with its mass fraction of the solid volume. The sampler draws from a counter-based generator
/// keyed by (seed, purpose, bin, index), so its result depends on nothing but its arguments.
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/contact_stiffness.hpp"
#include "runtime/config.hpp"

namespace grainlab {

/// A cumulative grain size curve: `passing[i]` is the mass (= solid volume) fraction finer than `size[i]`.
struct SieveTable {
  std::vector<double> size;     ///< sieve sizes (grain diameters), m, strictly increasing, > 0
  std::vector<double> passing;  ///< mass fraction passing, 0..1, non-decreasing, last > first
  bool assumed = false;         ///< true when the curve is an assumption, not measured data
  std::string provenance;       ///< where the curve comes from (and what was done to it)
};

/// Read a sieve table from `[prefix]`:
///   size            = [...]   sieve sizes in m, ascending (at least 2 rows)
///   passing_percent = [...]   percent passing, 0..100, non-decreasing   (or)
///   passing         = [...]   fraction passing, 0..1, non-decreasing    (exactly one of the two)
///   assumed         = bool    (default false)
///   provenance      = "..."   (default "")
/// Every failure is an InputError naming the file, the key, the row (1-based) and what is allowed.
SieveTable read_sieve_table(ConfigReader& cfg, const std::string& prefix);

/// Check a table built in code by the same rules as `read_sieve_table` (`source` names it in messages).
void validate_sieve_table(const SieveTable& table, const std::string& source);

/// Size at a passing fraction, interpolated linearly in log(size) between rows; `fraction` must lie in
/// [passing.front(), passing.back()] (InputError otherwise). Flat stretches give their smallest size.
double size_at_passing(const SieveTable& table, double fraction);

/// Passing fraction at a size, interpolated linearly in log(size) between rows; passing.front() below the
/// first size, passing.back() above the last.
double passing_at_size(const SieveTable& table, double size);

/// The table between the passing fractions `lo` < `hi` (clamped to the table's own range): end rows at
/// the interpolated sizes, inner rows kept, passing renormalised to 0..1. Default 2–98 % (docs/physics.md §8.3);
/// a fine-tail cut (e.g. at d20 for simple shear, §10 Q12) is `lo = 0.20`.
SieveTable truncate_sieve_table(const SieveTable& table, double lo = 0.02, double hi = 0.98);

/// Every size multiplied by `factor` (> 0): the particle scale factor (×5 for simple shear, §10 Q12).
SieveTable scale_sieve_table(const SieveTable& table, double factor);

/// Uniformity coefficient Cu = d60/d10 of a table (sizes at 60 % and 10 % passing, log-interpolated).
double uniformity_coefficient(const SieveTable& table);

/// The table stretched in log(size) about its d50 so that its Cu becomes `cu` (> 1): every size
/// d → d50 (d/d50)^w with w = ln(cu)/ln(Cu of the table); the passing column, d50 and the curve's shape in
/// log size are kept. For a log-normal curve this is the log-normal of the same median and the new Cu. The
/// study's curve is known only as a figure, so its width is an input (docs/physics.md §8.3).
SieveTable with_uniformity_coefficient(const SieveTable& table, double cu);

/// How a specimen draws from a sieve table: scale factor and truncation (passing fractions).
struct GsdSampling {
  double scale = 1.0;      ///< particle scale factor
  double trunc_lo = 0.02;  ///< finest passing fraction kept (0.20: fine tail cut at d20)
  double trunc_hi = 0.98;  ///< coarsest passing fraction kept
};

/// Read `[prefix]`: scale (> 0, default 1), truncate_low / truncate_high (fractions, 0 <= low < high <= 1,
/// defaults 0.02 / 0.98).
GsdSampling read_gsd_sampling(ConfigReader& cfg, const std::string& prefix);

/// Draw grain diameters (m) for a solid volume `solid_volume_m3`: the table is truncated to
/// [trunc_lo, trunc_hi] and scaled by `scale`; then bin k = [d_k, d_k+1] (mass fraction f_k) receives
/// grains with diameters uniform in the bin until its volume is f_k V_s within half of one grain (a grain
/// is kept while it brings the bin's volume closer to its target). Grain (bin k, index i) uses the
/// counter-based draw (seed, kPurposeDiameter, k, i): the result is a function of the arguments only.
/// Returned largest first (docs/physics.md §5.1), ties impossible to tell apart, so the order is deterministic.
std::vector<double> sample_diameters(const SieveTable& table, double solid_volume_m3, double scale,
                                     double trunc_lo, double trunc_hi, std::uint64_t seed);

/// Expected grain count of `sample_diameters` with the same arguments: Σ_k f_k V_s / E[π d³/6], d uniform
/// in bin k.
double expected_grain_count(const SieveTable& table, double solid_volume_m3, double scale = 1.0,
                            double trunc_lo = 0.02, double trunc_hi = 0.98);

/// Solid volume of a vessel at void ratio e: V_s = V / (1 + e).
inline double solid_volume_at_void_ratio(double vessel_volume_m3, double void_ratio) {
  return vessel_volume_m3 / (1.0 + void_ratio);
}

/// Mass-weighted characteristic sizes (m) of a curve or a sample.
struct Gradation {
  double d10 = 0.0, d30 = 0.0, d50 = 0.0, d60 = 0.0;
  double cu = 0.0;  ///< d60 / d10
  double cc = 0.0;  ///< d30² / (d10 d60)
};

/// d10 … Cc of a sample (mass = volume weighted): the size where the cumulative volume of the grains sorted
/// by size reaches p, interpolated in log(size) between grain midpoints of the cumulative curve.
Gradation sample_gradation(const std::vector<double>& diameters);
/// d10 … Cc of a table (fractions must lie in its passing range).
Gradation table_gradation(const SieveTable& table);

/// Mass-weighted cumulative fraction of a sample finer than or equal to `size`.
double sample_passing_at_size(const std::vector<double>& sorted_ascending, double size);

/// Sum of π d³ / 6 (m³).
double solid_volume_of(const std::vector<double>& diameters);

// ---- counter-based random numbers (splitmix64 finaliser chained over the counter words) ----

/// Purposes keep the streams of different uses apart; add new ones at the end.
enum : std::uint64_t { kPurposeDiameter = 1, kPurposePosition = 2, kPurposeShuffle = 3 };

/// 64 random bits for the counter (seed, purpose, stream, index): no state, any call order, any thread.
std::uint64_t counter_random_bits(std::uint64_t seed, std::uint64_t purpose, std::uint64_t stream,
                                  std::uint64_t index);
/// Uniform double in [0, 1) from the top 53 bits of `counter_random_bits`.
double counter_uniform(std::uint64_t seed, std::uint64_t purpose, std::uint64_t stream, std::uint64_t index);

// ---- the sand asset (assets/cuxhaven_sand.toml) ----

/// A sand: its index properties, its grain size curve, and its calibrated ball–ball contact set.
struct SandAsset {
  std::string name;
  double d50 = 0.0;               ///< m (as stated by the source)
  double specific_gravity = 0.0;  ///< Gs
  double density = 0.0;           ///< grain density, kg/m³
  double e_max = 0.0, e_min = 0.0;                      ///< laboratory void-ratio limits
  double roundness = 0.0, sphericity = 0.0;             ///< Krumbein & Sloss
  double sim_e_max = 0.0, sim_e_min = 0.0;              ///< simulated limits (Table 2: μ_pack 0.5 / 0)
  SieveTable gsd;                                       ///< untruncated sieve table
  GsdSampling sampling;                                 ///< default truncation (scale stays 1 here)
  MaterialPair ball_ball;                               ///< calibrated rrlinear set
};

/// Read a sand from `cfg` (tables [sand], [sand.simulated_limits], [gsd], [calibrated.ball_ball]).
SandAsset read_sand_asset(ConfigReader& cfg);
/// Load a sand asset file; unknown keys are rejected.
SandAsset load_sand_asset(const std::string& path);

}  // namespace grainlab
