// Grain size distributions: the Cuxhaven sand asset, sieve-table input checks, truncation, scaling and the
// seeded bin-by-bin sampler (docs/physics.md §5.1, §8.3).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "runtime/grain_size.hpp"
#include "tests/test_support.hpp"

using namespace grainlab;
using Catch::Matchers::Contains;

namespace {

const std::string kAsset = std::string(GRAINLAB_SOURCE_DIR) + "/assets/cuxhaven_sand.toml";
constexpr double kPiT = 3.14159265358979323846;

double vol(double d) { return kPiT / 6.0 * d * d * d; }

// Solid volume of the triaxial cube (5 mm) at e = 0.55.
const double kCubeSolid = solid_volume_at_void_ratio(125e-9, 0.55);

SieveTable cuxhaven() { return load_sand_asset(kAsset).gsd; }

ConfigReader reader(const std::string& text) { return ConfigReader(toml::parse(text), "user.toml"); }

// Mass CDF the sampler follows: within bin [a, b] diameters are uniform, so the volume finer than d grows
// as d⁴ − a⁴.
double model_passing(const SieveTable& t, double d) {
  if (d <= t.size.front()) return 0.0;
  if (d >= t.size.back()) return 1.0;
  std::size_t k = 1;
  while (t.size[k] < d) ++k;
  const double a = t.size[k - 1], b = t.size[k];
  const double w = (std::pow(d, 4) - std::pow(a, 4)) / (std::pow(b, 4) - std::pow(a, 4));
  return t.passing[k - 1] + w * (t.passing[k] - t.passing[k - 1]);
}

}  // namespace

TEST_CASE("Cuxhaven sand asset: properties, assumed curve, calibrated contact set", "[gsd]") {
  const SandAsset s = load_sand_asset(kAsset);
  CHECK(s.name == "Cuxhaven sand");
  CHECK(s.d50 == Approx(3.0e-4));
  CHECK(s.density == Approx(2650.0));
  CHECK(s.e_max == Approx(0.75));
  CHECK(s.e_min == Approx(0.48));
  CHECK(s.sim_e_min == Approx(0.48));
  CHECK(s.sim_e_max == Approx(0.79));
  CHECK(s.roundness == Approx(0.54));
  CHECK(s.sphericity == Approx(0.77));
  CHECK(s.gsd.assumed);
  CHECK_THAT(s.gsd.provenance, Contains("log-normal") && Contains("Cu 2.0"));
  CHECK(s.sampling.trunc_lo == Approx(0.02));
  CHECK(s.sampling.trunc_hi == Approx(0.98));
  CHECK(s.ball_ball.emod == Approx(700e6));
  CHECK(s.ball_ball.kratio == Approx(5.0));
  CHECK(s.ball_ball.friction == Approx(0.42));
  CHECK(s.ball_ball.rolling_friction == Approx(0.36));
  // The curve reproduces §8.3's characteristic sizes (log interpolation between the sieves).
  const Gradation g = table_gradation(s.gsd);
  CHECK(g.d10 == Approx(0.168e-3).epsilon(0.02));
  CHECK(g.d50 == Approx(0.300e-3).epsilon(0.02));
  CHECK(g.d60 == Approx(0.336e-3).epsilon(0.02));
  CHECK(g.cu == Approx(2.0).epsilon(0.02));
  CHECK(size_at_passing(s.gsd, 0.02) == Approx(0.119e-3).epsilon(0.03));
  CHECK(size_at_passing(s.gsd, 0.98) == Approx(0.758e-3).epsilon(0.03));
}

TEST_CASE("Sampled bin masses match the table within one grain", "[gsd]") {
  const SieveTable t = cuxhaven();
  const std::vector<double> d = sample_diameters(t, kCubeSolid, 1.0, 0.02, 0.98, 7);
  const SieveTable bins = truncate_sieve_table(t, 0.02, 0.98);
  std::vector<double> mass(bins.size.size() - 1, 0.0);
  for (double x : d) {
    std::size_t k = 0;
    while (k + 2 < bins.size.size() && x >= bins.size[k + 1]) ++k;
    REQUIRE(x >= bins.size[k]);
    REQUIRE(x <= bins.size[k + 1]);
    mass[k] += vol(x);
  }
  for (std::size_t k = 0; k < mass.size(); ++k) {
    const double target = (bins.passing[k + 1] - bins.passing[k]) * kCubeSolid;
    // The sampler stops a bin when the next grain would overshoot more than it undershoots: the error is at
    // most half the largest grain of that bin.
    INFO("bin " << k << " [" << bins.size[k] << ", " << bins.size[k + 1] << "] m");
    CHECK(std::abs(mass[k] - target) <= 0.5 * vol(bins.size[k + 1]) * (1.0 + 1e-12));
  }
  CHECK(solid_volume_of(d) == Approx(kCubeSolid).epsilon(1e-3));
}

TEST_CASE("Mass-weighted cumulative curve of a sample follows the table (Kolmogorov-Smirnov)", "[gsd]") {
  const SieveTable t = cuxhaven();
  const SieveTable tt = truncate_sieve_table(t, 0.02, 0.98);
  std::vector<double> d = sample_diameters(t, kCubeSolid, 1.0, 0.02, 0.98, 2024);
  REQUIRE(d.size() > 9000);
  std::sort(d.begin(), d.end());
  const double total = solid_volume_of(d);
  double acc = 0.0, ks_model = 0.0, ks_log = 0.0;
  for (double x : d) {
    // Both sides of the step at each grain.
    const double before = acc / total;
    acc += vol(x);
    const double after = acc / total;
    const double m = model_passing(tt, x);
    const double l = passing_at_size(tt, x);
    ks_model = std::max({ks_model, std::abs(before - m), std::abs(after - m)});
    ks_log = std::max({ks_log, std::abs(before - l), std::abs(after - l)});
  }
  // Sieve sizes: the table's own rows.
  double at_sieves = 0.0;
  for (std::size_t i = 0; i < tt.size.size(); ++i)
    at_sieves = std::max(at_sieves, std::abs(sample_passing_at_size(d, tt.size[i]) - tt.passing[i]));
  const Gradation g = sample_gradation(d);
  std::printf("[gsd] %zu grains; KS vs sampler model %.4f, vs log-interpolated curve %.4f, at sieves %.5f\n", d.size(),
              ks_model, ks_log, at_sieves);
  std::printf("[gsd] sample d10 %.4f d30 %.4f d50 %.4f d60 %.4f mm, Cu %.3f Cc %.3f\n", g.d10 * 1e3, g.d30 * 1e3,
              g.d50 * 1e3, g.d60 * 1e3, g.cu, g.cc);
  // Against the curve the sampler follows (the sieve rows joined by the uniform-diameter bin rule): the
  // stratified draw leaves only the within-bin scatter.
  CHECK(ks_model < 0.02);
  // At the sieve sizes the sample passes the table's fractions up to one grain per bin.
  CHECK(at_sieves < 0.005);
  // Between sieves, the log-interpolated sieve curve differs from the uniform-diameter bin rule itself
  // (wide bins: the rule puts more of a bin's mass near its coarse end); that model gap, not sampling
  // scatter, is what this bound covers (0.026 for the 2–98 % Cuxhaven table).
  CHECK(ks_log < 0.04);
  CHECK(ks_model < ks_log);
  // The truncated sample: d10 / d60 of the 2–98 % table, Cu close to 2.
  const Gradation gt = table_gradation(tt);
  CHECK(g.d10 == Approx(gt.d10).epsilon(0.03));
  CHECK(g.d50 == Approx(gt.d50).epsilon(0.03));
  CHECK(g.d60 == Approx(gt.d60).epsilon(0.03));
  CHECK(g.cu == Approx(2.0).epsilon(0.1));
}

TEST_CASE("Scale factor multiplies every diameter", "[gsd]") {
  const SieveTable t = cuxhaven();
  const double vs = 2e-8;
  const std::vector<double> d1 = sample_diameters(t, vs, 1.0, 0.02, 0.98, 11);
  const std::vector<double> d5 = sample_diameters(t, vs * 125.0, 5.0, 0.02, 0.98, 11);
  REQUIRE(d1.size() == d5.size());
  for (std::size_t i = 0; i < d1.size(); ++i) REQUIRE(d5[i] == Approx(5.0 * d1[i]).epsilon(1e-12));
  CHECK(expected_grain_count(t, vs * 125.0, 5.0) == Approx(expected_grain_count(t, vs, 1.0)).epsilon(1e-12));
  const SieveTable s = scale_sieve_table(t, 5.0);
  for (std::size_t i = 0; i < t.size.size(); ++i) CHECK(s.size[i] == Approx(5.0 * t.size[i]));
}

TEST_CASE("A curve stretched to another Cu keeps d50 and its shape; a sample follows the new width", "[gsd]") {
  const SieveTable t = cuxhaven();
  CHECK(uniformity_coefficient(t) == Approx(2.0).epsilon(0.02));  // the assumed log-normal (physics.md §8.3)
  for (double cu : {1.5, 2.5, 3.0}) {
    INFO("Cu " << cu);
    const SieveTable w = with_uniformity_coefficient(t, cu);
    CHECK(uniformity_coefficient(w) == Approx(cu).epsilon(1e-9));
    CHECK(size_at_passing(w, 0.5) == Approx(size_at_passing(t, 0.5)).epsilon(1e-12));
    CHECK(w.passing == t.passing);
    // log-normal stays log-normal: ln(d/d50) scales by one factor at every passing fraction
    const double k = std::log(cu) / std::log(uniformity_coefficient(t));
    for (double f : {0.05, 0.16, 0.30, 0.84, 0.95})
      CHECK(std::log(size_at_passing(w, f) / size_at_passing(w, 0.5)) ==
            Approx(k * std::log(size_at_passing(t, f) / size_at_passing(t, 0.5))).epsilon(1e-9));
    // a sample's d60/d10 (by mass) follows the table's (bins of uniform diameters: within a few percent)
    std::vector<double> d = sample_diameters(w, 2e-7, 1.0, 0.02, 0.98, 5);
    std::sort(d.begin(), d.end());
    auto size_at_mass = [&](double f) {
      const double total = solid_volume_of(d);
      double acc = 0.0;
      for (double x : d)
        if ((acc += vol(x)) >= f * total) return x;
      return d.back();
    };
    // measured 1.47 / 2.39 / 2.83 for Cu 1.5 / 2.5 / 3: inside a sieve bin the sampler draws diameters uniformly,
    // not log-uniformly as the table interpolates, which narrows a stretched curve's wide bins a little
    INFO("sample Cu " << size_at_mass(0.6) / size_at_mass(0.1));
    CHECK(size_at_mass(0.6) / size_at_mass(0.1) == Approx(cu).epsilon(0.08));
  }
  CHECK_THROWS_AS(with_uniformity_coefficient(t, 1.0), InputError);
  CHECK_THROWS_AS(with_uniformity_coefficient(t, NAN), InputError);
}

TEST_CASE("Truncation removes grains outside the cut sizes", "[gsd]") {
  const SieveTable t = cuxhaven();
  for (double lo : {0.02, 0.20}) {
    const double dlo = size_at_passing(t, lo), dhi = size_at_passing(t, 0.98);
    const std::vector<double> d = sample_diameters(t, 2e-8, 1.0, lo, 0.98, 5);
    REQUIRE(!d.empty());
    CHECK(d.back() >= dlo);
    CHECK(d.front() <= dhi);
    CHECK(d.back() < dlo * 1.05);  // the finest bin reaches down to the cut
    CHECK(d.front() > dhi * 0.95);
    CHECK(std::is_sorted(d.rbegin(), d.rend()));  // largest first
  }
  // Cutting the fine tail at d20 removes the many small grains: fewer grains for the same volume.
  CHECK(expected_grain_count(t, 2e-8, 1.0, 0.20, 0.98) < 0.75 * expected_grain_count(t, 2e-8, 1.0, 0.02, 0.98));
  const SieveTable tt = truncate_sieve_table(t, 0.20, 0.98);
  CHECK(tt.passing.front() == 0.0);
  CHECK(tt.passing.back() == 1.0);
  CHECK(tt.size.front() == Approx(size_at_passing(t, 0.20)));
  CHECK_THAT(tt.provenance, Contains("truncated at 20-98 %"));
  // Cut fractions beyond the table's range are clamped to it (nothing to extrapolate).
  const SieveTable all = truncate_sieve_table(t, 0.0, 1.0);
  CHECK(all.size.front() == t.size.front());
  CHECK(all.size.back() == t.size.back());
  CHECK_THROWS_AS(truncate_sieve_table(t, 0.5, 0.4), InputError);
}

TEST_CASE("Same seed gives the same diameters, another seed other diameters", "[gsd]") {
  const SieveTable t = cuxhaven();
  const auto a = sample_diameters(t, 1e-8, 1.0, 0.02, 0.98, 42);
  const auto b = sample_diameters(t, 1e-8, 1.0, 0.02, 0.98, 42);
  const auto c = sample_diameters(t, 1e-8, 1.0, 0.02, 0.98, 43);
  CHECK(a == b);
  CHECK(a != c);
  // Counter-based: a draw depends on its counter only.
  CHECK(counter_uniform(42, kPurposeDiameter, 3, 17) == counter_uniform(42, kPurposeDiameter, 3, 17));
  CHECK(counter_uniform(42, kPurposeDiameter, 3, 17) != counter_uniform(42, kPurposePosition, 3, 17));
  CHECK(counter_uniform(42, kPurposeDiameter, 3, 17) != counter_uniform(42, kPurposeDiameter, 17, 3));
  double mean = 0.0;
  for (std::uint64_t i = 0; i < 100000; ++i) {
    const double u = counter_uniform(1, kPurposeDiameter, 0, i);
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    mean += u;
  }
  CHECK(mean / 100000 == Approx(0.5).margin(0.005));
}

TEST_CASE("Grain counts of the paper's specimens (docs/physics.md 8.3)", "[gsd]") {
  const SieveTable t = cuxhaven();
  const double n_cube = expected_grain_count(t, kCubeSolid, 1.0, 0.02, 0.98);
  const auto d = sample_diameters(t, kCubeSolid, 1.0, 0.02, 0.98, 1);
  const double n_065 = expected_grain_count(t, solid_volume_at_void_ratio(125e-9, 0.65), 1.0, 0.02, 0.98);
  // Simple shear: D 70 mm, H 28.6 mm, e ~ 0.59, grains x5; with the fine tail cut at d20 (§10 Q12).
  const double v_ss = kPiT * 0.035 * 0.035 * 0.0286;
  const double n_ss = expected_grain_count(t, solid_volume_at_void_ratio(v_ss, 0.59), 5.0, 0.02, 0.98);
  const double n_ss20 = expected_grain_count(t, solid_volume_at_void_ratio(v_ss, 0.59), 5.0, 0.20, 0.98);
  std::printf("[gsd] 5 mm cube: e 0.55 -> %.0f expected, %zu sampled; e 0.65 -> %.0f; simple shear x5: %.0f, "
              "x5 cut at d20: %.0f\n", n_cube, d.size(), n_065, n_ss, n_ss20);
  CHECK(n_cube == Approx(11500).epsilon(0.10));
  CHECK(static_cast<double>(d.size()) == Approx(n_cube).epsilon(0.02));
  CHECK(n_065 == Approx(10800).epsilon(0.10));
  CHECK(n_ss == Approx(77000).epsilon(0.10));
  CHECK(n_ss20 == Approx(37500).epsilon(0.10));
}

TEST_CASE("A user's sieve table in a config: same keys, strict reading", "[gsd]") {
  SECTION("fractions, read and nothing left unknown") {
    ConfigReader cfg = reader("[specimen.gsd]\nsize = [1e-4, 2e-4, 4e-4]\npassing = [0.0, 0.5, 1.0]\n"
                              "provenance = \"lab sieving 2024\"\n");
    const SieveTable t = read_sieve_table(cfg, "specimen.gsd");
    CHECK(t.size == std::vector<double>{1e-4, 2e-4, 4e-4});
    CHECK(t.passing == std::vector<double>{0.0, 0.5, 1.0});
    CHECK_FALSE(t.assumed);
    CHECK(t.provenance == "lab sieving 2024");
    CHECK_NOTHROW(cfg.reject_unknown_keys());
    CHECK(passing_at_size(t, std::sqrt(1e-4 * 2e-4)) == Approx(0.25));
  }
  SECTION("percent") {
    ConfigReader cfg = reader("[gsd]\nsize = [1e-4, 2e-4]\npassing_percent = [10, 90]\n");
    const SieveTable t = read_sieve_table(cfg, "gsd");
    CHECK(t.passing[0] == Approx(0.1));
    CHECK(t.passing[1] == Approx(0.9));
    CHECK_NOTHROW(cfg.reject_unknown_keys());
  }
  auto bad = [](const std::string& text) {
    ConfigReader cfg = reader(text);
    (void)read_sieve_table(cfg, "gsd");
  };
  SECTION("non-monotonic passing") {
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, 2e-4, 3e-4]\npassing_percent = [10, 60, 40]\n"),
                      Contains("user.toml") && Contains("'gsd.passing_percent' row 3") && Contains("must not decrease"));
  }
  SECTION("decreasing sizes") {
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, 3e-4, 2e-4]\npassing = [0.1, 0.5, 0.9]\n"),
                      Contains("'gsd.size' row 3") && Contains("strictly increasing"));
  }
  SECTION("one row") {
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4]\npassing = [0.5]\n"),
                      Contains("'gsd.size'") && Contains("at least 2 rows"));
  }
  SECTION("passing above 1 / above 100 %") {
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, 2e-4]\npassing = [0.5, 1.2]\n"),
                      Contains("'gsd.passing' row 2") && Contains("allowed [0, 1]"));
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, 2e-4]\npassing_percent = [50, 120]\n"),
                      Contains("'gsd.passing_percent' row 2") && Contains("allowed [0, 100]"));
  }
  SECTION("other mistakes") {
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [0.0, 2e-4]\npassing = [0.5, 1.0]\n"),
                      Contains("'gsd.size' row 1") && Contains("positive"));
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, 2e-4]\npassing = [0.5, 0.5]\n"), Contains("same fraction"));
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, 2e-4, 3e-4]\npassing = [0.1, 0.9]\n"),
                      Contains("'gsd.passing'") && Contains("one passing value per sieve size"));
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, 2e-4]\npassing = [0.1, 0.9]\npassing_percent = [10, 90]\n"),
                      Contains("not both"));
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, 2e-4]\n"), Contains("'gsd.passing_percent'") && Contains("required"));
    CHECK_THROWS_WITH(bad("[gsd]\nsize = 1e-4\npassing = [0.1, 0.9]\n"), Contains("expected an array"));
    CHECK_THROWS_WITH(bad("[gsd]\nsize = [1e-4, \"0.2 mm\"]\npassing = [0.1, 0.9]\n"),
                      Contains("gsd.size") && Contains("element 2") && Contains("finite number in m"));
  }
  SECTION("sampling options") {
    ConfigReader cfg = reader("[gsd]\nscale = 5.0\ntruncate_low = 0.2\n");
    const GsdSampling s = read_gsd_sampling(cfg, "gsd");
    CHECK(s.scale == 5.0);
    CHECK(s.trunc_lo == 0.2);
    CHECK(s.trunc_hi == 0.98);
    ConfigReader inverted = reader("[gsd]\ntruncate_low = 0.9\ntruncate_high = 0.5\n");
    CHECK_THROWS_WITH(read_gsd_sampling(inverted, "gsd"), Contains("gsd.truncate_low"));
  }
}
