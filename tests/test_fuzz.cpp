// Bounded, deterministic mutation fuzzing of the input readers (issue 9): seeded byte flips, replacements,
// insertions of troublesome tokens, deletions, duplications and truncations of valid seed inputs (the
// assets and the test packing). Every input must parse or throw InputError — never crash, never throw
// anything else. The same harness (fuzz/fuzz_harness.hpp) drives the libFuzzer targets (GRAINLAB_FUZZ).
#include <chrono>
#include <cstdint>
#include <functional>
#include <random>
#include <typeinfo>
#include <string>
#include <vector>

#include "fuzz/fuzz_harness.hpp"
#include "tests/test_files.hpp"

using namespace grainlab;
using namespace grainlab::testing;

namespace {

/// Applies 1..4 random edits to a seed; a function of (seed text, rng state) only.
class Mutator {
 public:
  explicit Mutator(std::uint64_t seed) : rng_(seed) {}

  std::string mutate(std::string s) {
    const int edits = 1 + static_cast<int>(below(4));
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = s.empty() ? 0 : below(s.size());
      switch (below(8)) {
        case 0:  // flip one bit
          if (!s.empty()) s[at] = static_cast<char>(s[at] ^ (1u << below(8)));
          break;
        case 1:  // replace a byte with a troublesome one
          if (!s.empty()) s[at] = kBytes[below(sizeof kBytes - 1)];
          break;
        case 2:  // insert a troublesome token
          s.insert(at, kTokens[below(kTokens.size())]);
          break;
        case 3: {  // delete a range
          const std::size_t n = std::min(s.size() - std::min(at, s.size()), below(16) + 1);
          s.erase(std::min(at, s.size()), n);
          break;
        }
        case 4: {  // duplicate a range
          const std::size_t n = std::min(s.size() - std::min(at, s.size()), below(64) + 1);
          s.insert(std::min(at, s.size()), s.substr(std::min(at, s.size()), n));
          break;
        }
        case 5:  // truncate
          s.resize(at);
          break;
        case 6: {  // change a digit (keeps numbers numbers, moves them across limits)
          const std::size_t d = s.find_first_of("0123456789", at);
          if (d != std::string::npos) s[d] = static_cast<char>('0' + below(10));
          break;
        }
        default: {  // replace a number by a token
          const std::size_t d = s.find_first_of("0123456789", at);
          if (d != std::string::npos) {
            const std::size_t end = s.find_first_not_of("0123456789.e-+", d);
            s.replace(d, (end == std::string::npos ? s.size() : end) - d, kTokens[below(kTokens.size())]);
          }
        }
      }
    }
    return s;
  }

 private:
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng_() % n); }
  static constexpr char kBytes[] = "09-+.eE\n\r\t =[]{}\",#'\\x\x7f\xff";
  const std::vector<std::string> kTokens{
      "nan", "inf", "-inf", "-1", "0", "1e308", "1e-308", "-0.0", "99999999999999999999", "9223372036854775807",
      "[", "]", "]]", "[[", "\"\"", "''", "= ", "\n[job]\n", "\n[job]\nkind = \"genesis\"\n", "0x10", "true", "[1, 2]",
      "[1, \"a\"]", "{a = 1}", "\n", "#", "\t", "\xef\xbb\xbf", "\"\\u0000\"", "1979-05-27", "a.b.c = 1\n",
      "\nx = 1\n", " 1 2 3 4\n", "# 3 0.01\n", "1e400", "1.0.0", "--set"};
  std::mt19937_64 rng_;
};
constexpr char Mutator::kBytes[];

struct FuzzCount {
  int inputs = 0, accepted = 0, rejected = 0;
};

/// Runs `iterations` mutants of `seeds` through `target` (or stops at `budget`), checking the contract.
FuzzCount run_fuzz(const std::string& name, const std::vector<std::string>& seeds, int iterations, double budget_s,
               std::uint64_t seed, const std::function<bool(const std::string&)>& target) {
  Mutator m(seed);
  FuzzCount c;
  const auto t0 = std::chrono::steady_clock::now();
  for (const std::string& s : seeds) REQUIRE(target(s));  // the seeds themselves are valid
  for (int k = 0; k < iterations; ++k) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > budget_s) break;
    const std::string input = m.mutate(seeds[static_cast<std::size_t>(k) % seeds.size()]);
    ++c.inputs;
    try {
      (target(input) ? c.accepted : c.rejected)++;
    } catch (const std::exception& e) {
      FAIL(name << " input " << k << ": " << typeid(e).name() << " instead of InputError: " << e.what()
                << "\ninput (" << input.size() << " bytes):\n" << input.substr(0, 600));
    }
  }
  WARN(name << ": " << c.inputs << " inputs, " << c.accepted << " accepted, " << c.rejected << " rejected with InputError");
  return c;
}

std::string asset(const std::string& rel) { return read_text(std::string(GRAINLAB_SOURCE_DIR) + "/assets/" + rel); }

/// An asset config made to run in the scratch folder: the sand file next to it, a small specimen.
std::string local_config(std::string text) {
  const auto replace = [&](const std::string& a, const std::string& b) {
    const auto at = text.find(a);
    REQUIRE(at != std::string::npos);
    text.replace(at, a.size(), b);
  };
  replace("\"../cuxhaven_sand.toml\"", "\"cuxhaven_sand.toml\"");
  replace("final_edge = 5.0e-3", "final_edge = 1.5e-3");
  return text;
}

}  // namespace

TEST_CASE("fuzz: config, sand asset, packing and measured-curve readers accept or throw InputError only",
          "[fuzz][input]") {
  TempDir dir("fuzz");
  const std::string d = dir.path().string();
  write_small_packing(dir.file("packing.txt"));
  write_text(dir.file("cuxhaven_sand.toml"), asset("cuxhaven_sand.toml"));
  const std::string curve = "# eps_a q eps_v\n0 0 0\n0.01 4e5 0.001\n0.02 6e5 -0.002\n";
  write_text(dir.file("curve.tsv"), curve);

  const std::vector<std::string> configs{
      small_box_config(50, "checkpoint_interval = 10\n[health]\ncheck_interval = 10\n"),
      local_config(asset("triaxial/dense_300kPa.toml")) + "[measured]\nfiles = [\"curve.tsv\"]\n[output]\nhdf5 = false\n",
      local_config(asset("genesis/table2_mu0.23.toml"))};
  const FuzzCount c = run_fuzz("config", configs, 2000, 3.5, 1, [&](const std::string& t) { return fuzz::config_text(t, d); });
  const FuzzCount s = run_fuzz("sand asset", {asset("cuxhaven_sand.toml")}, 800, 1.5, 2,
                           [&](const std::string& t) { return fuzz::sand_asset_text(t, d); });
  std::string small_packing = "# 3 0.01\n0.001 0.001 0.001 0.0005\n0.005 0.005 0.005 0.001\n0.009 0.002 0.003 0.0007\n";
  const FuzzCount p = run_fuzz("packing", {small_packing, read_text(dir.file("packing.txt"))}, 2000, 1.5, 3,
                           [&](const std::string& t) { return fuzz::packing_text(t, d); });
  const FuzzCount m = run_fuzz("measured curve", {curve}, 1500, 1.5, 4,
                           [&](const std::string& t) { return fuzz::measured_curve_text(t, d); });
  for (const FuzzCount* f : {&c, &s, &p, &m}) {
    CHECK(f->inputs >= 100);  // ran, even under a sanitizer on a loaded machine
    CHECK(f->accepted > 0);
    CHECK(f->rejected > 0);
  }
  CHECK_FALSE(std::filesystem::exists(dir.file("never_written")));
}
