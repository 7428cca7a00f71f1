/// grainlab command line: `grainlab run [CONFIG.toml] [--set key=value]... [--out DIR] [--threads N]`.
/// Exit codes: 0 success (or already finished), 1 internal error, 2 bad input, 3 simulation error
/// (numerical fault), 4 protocol criterion not reached, 75 interrupted by SIGTERM/SIGINT after a checkpoint
/// was written (rerun to resume; EX_TEMPFAIL, the usual requeue code).
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "grainlab/build_info.hpp"
#include "protocols/calibration.hpp"
#include "protocols/job.hpp"
#include "runtime/batch/commands.hpp"
#include "runtime/batch/sensitivity.hpp"
#include "runtime/checkpoint.hpp"
#include "runtime/config.hpp"
#include "runtime/errors.hpp"
#include "runtime/parallel.hpp"

namespace {

constexpr const char* kUsage =
    "usage: grainlab run [CONFIG.toml] [--set key=value]... [--out DIR] [--threads N] [--quiet] [--check]\n"
    "       grainlab compare RUN_OR_SWEEP_DIR... [--out DIR] [--measured FILE]...   (triaxial or simple shear curves together)\n"
    "       grainlab --version\n"
    "Without CONFIG, runs the built-in default job: the paper's dense triaxial test at 300 kPa\n"
    "(assets/triaxial/dense_300kPa.toml, ~10,000 grains).\n"
    "A run directory with checkpoint.bin and an unfinished run resumes from the checkpoint.\n"
    "--check: read and validate every input (config, packing, sand, measured curves), exit 0 or 2; runs nothing.\n"
    "SIGTERM/SIGINT: write DIR/checkpoint.bin, mark the manifest \"interrupted\" and exit with code 75.\n"
    "Exit codes: 0 done, 1 internal error, 2 bad input, 3 simulation error (numerical fault),\n"
    "            4 protocol criterion not reached (stage did not converge),\n"
    "            75 interrupted after a checkpoint (rerun the same command to resume).\n";

std::string default_config() {
  const std::filesystem::path p = std::filesystem::path(GRAINLAB_SOURCE_DIR) / "assets" / "triaxial" / "dense_300kPa.toml";
  return p.string();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace grainlab;
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::fputs(kUsage, args.empty() ? stderr : stdout);
    std::fputs(batch::kBatchUsage, args.empty() ? stderr : stdout);
    return args.empty() ? 2 : 0;
  }
  if (args[0] == "--version") {
    std::printf("grainlab %s (%s, %s)\n", build_info::version, build_info::build_type, build_info::compiler);
    return 0;
  }
  try {
    const std::vector<std::string> rest(args.begin() + 1, args.end());
    if (args[0] == "sweep") return batch::sweep_command(rest);
    if (args[0] == "collect") return batch::collect_command(rest);
    if (args[0] == "sensitivity") return batch::sensitivity_command(rest);
    if (args[0] == "compare") return compare_runs_command(rest);
    if (args[0] == "calibrate") return calibration::calibrate_command(rest);
    if (args[0] != "run") throw InputError("unknown command '" + args[0] + "'\n" + kUsage);
    std::string config_path, out_dir;
    std::vector<std::string> overrides;
    long threads = 0;
    bool quiet = false, check_only = false;
    for (std::size_t k = 1; k < args.size(); ++k) {
      const std::string& a = args[k];
      auto value = [&]() -> const std::string& {
        if (k + 1 >= args.size()) throw InputError("option " + a + " needs a value\n" + kUsage);
        return args[++k];
      };
      if (a == "--set") overrides.push_back(value());
      else if (a == "--out") out_dir = value();
      else if (a == "--threads") {
        const std::string& v = value();
        char* end = nullptr;
        threads = std::strtol(v.c_str(), &end, 10);
        if (*end != '\0' || threads < 1 || threads > 4096)
          throw InputError("--threads '" + v + "': expected an integer in [1, 4096]");
      } else if (a == "--quiet") quiet = true;
      else if (a == "--check") check_only = true;
      else if (!a.empty() && a[0] == '-') throw InputError("unknown option '" + a + "'\n" + kUsage);
      else if (config_path.empty()) config_path = a;
      else throw InputError("more than one config file given ('" + config_path + "', '" + a + "')");
    }
    if (config_path.empty()) config_path = default_config();
    ConfigReader cfg = ConfigReader::from_file(config_path);
    for (const auto& o : overrides) cfg.apply_override(o);
    if (out_dir.empty()) out_dir = "runs/" + std::filesystem::path(config_path).stem().string();
    std::unique_ptr<ThreadLimit> limit;
    if (threads > 0) limit = std::make_unique<ThreadLimit>(static_cast<std::size_t>(threads));
    JobOptions opt{out_dir, available_threads(), !quiet, check_only};
    const int rc = run_job(cfg, opt);
    if (check_only && rc == 0) std::fprintf(stderr, "grainlab: %s: every input is valid\n", config_path.c_str());
    return rc;
  } catch (const InputError& e) {
    std::fprintf(stderr, "grainlab: input error: %s\n", e.what());
    return 2;
  } catch (const SimulationError& e) {
    std::fprintf(stderr, "grainlab: simulation error: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "grainlab: internal error: %s\n", e.what());
    return 1;
  }
}
