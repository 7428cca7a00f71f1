#pragma once
/// @file job.hpp
/// @brief What every job (lab-test protocol) receives from the CLI, and the entry points the CLI calls.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/config.hpp"

namespace grainlab {

struct JobOptions {
  std::string out_dir;       ///< run directory
  std::size_t threads = 0;   ///< worker threads in use
  bool progress = true;      ///< print progress lines on stderr
  bool check_only = false;   ///< read and validate every input, then return 0 without touching the run directory
  std::uint64_t max_memory = 0;  ///< `--max-memory`: the memory a job may use, bytes (0: what is available)
};

struct CompareOptions {
  std::vector<std::string> dirs;      ///< run directories, or sweep directories (standing for their runs/*)
  std::string out_dir;                ///< "": the first directory
  std::vector<std::string> measured;  ///< measured triaxial curves (eps_a q eps_v), drawn as markers
};

/// `grainlab compare DIR... [--out DIR] [--measured FILE]...`: several triaxial runs, or several simple shear
/// runs, on one set of plots with their summaries in one table.
int compare_runs_command(const CompareOptions& options);

/// Run the lab test that `job.kind` names (protocols/registry.cpp: "box" default, "genesis", "triaxial", "oedometer",
/// "simple_shear") through the protocol driver (protocols/driver.hpp). Returns the process exit code.
int run_job(ConfigReader& cfg, const JobOptions& options);

}  // namespace grainlab
