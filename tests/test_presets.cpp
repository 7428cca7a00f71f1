// Every preset shipped in assets/ reads and validates (`grainlab run PRESET --check`): a renamed key or a range
// change cannot silently break what users run first.
#include <catch2/catch.hpp>

#include <filesystem>

#include "tests/test_files.hpp"

using namespace grainlab::testing;

TEST_CASE("every run preset in assets/ passes grainlab run --check", "[input][presets]") {
  namespace fs = std::filesystem;
  TempDir dir("presets");
  std::size_t checked = 0, plans = 0;
  for (const char* folder : {"triaxial", "oedometer", "simple_shear", "genesis", "bench"})
    for (const auto& e : fs::directory_iterator(fs::path(GRAINLAB_SOURCE_DIR) / "assets" / folder)) {
      if (e.path().extension() != ".toml") continue;
      if (contains(read_text(e.path().string()), "\n[sweep]\n")) {  // a sweep plan: it must expand
        INFO(e.path().string() << ": " << read_text(dir.file("err.txt")));
        CHECK(run_grainlab("sweep " + quoted(e.path().string()) + " --dry-run --out " + quoted(dir.file("plans")),
                           dir.file("err.txt")) == 0);
        fs::remove_all(dir.file("plans"));
        ++plans;
        continue;
      }
      INFO(e.path().string() << ": " << read_text(dir.file("err.txt")));
      CHECK(run_grainlab("run " + quoted(e.path().string()) + " --check --out " + quoted(dir.file("never")),
                         dir.file("err.txt")) == 0);
      ++checked;
    }
  CHECK(checked >= 12);
  CHECK(plans >= 4);  // paper cases, preparation sensitivity, the two critical-state plans
  CHECK(!fs::exists(dir.file("never")));  // --check writes nothing
  // The sweep plan of the paper's four cases expands into its four runs.
  const std::string plan = std::string(GRAINLAB_SOURCE_DIR) + "/assets/triaxial/paper_cases.toml";
  REQUIRE(run_grainlab("sweep " + quoted(plan) + " --dry-run --out " + quoted(dir.file("sweep")), dir.file("err.txt")) == 0);
  const std::string commands = read_text(dir.file("sweep") + "/commands.txt");
  for (const char* run : {"dense_300", "dense_150", "loose_300", "loose_150"}) CHECK(contains(commands, run));
}
