#pragma once
/// @file job.hpp
/// @brief What every job (lab-test protocol) receives from the CLI, and the jobs it can run.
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

/// The dense-box job: a packing in a box of six planar walls with prescribed inward speed
/// (bench/README.md). Returns the process exit code.
int run_box_job(ConfigReader& cfg, const JobOptions& options);

/// Specimen genesis in a cube (protocols/genesis.hpp) from a sand asset: writes the run directory's
/// manifest with void ratio, relative densities, stresses and grain count. Returns the exit code.
int run_genesis_job(ConfigReader& cfg, const JobOptions& options);

/// Triaxial test in a cubical cell (protocols/triaxial.hpp): specimen genesis (or a specimen file), shearing
/// to the target axial strain with lateral servos, summary and outputs. Returns the exit code.
int run_triaxial_job(ConfigReader& cfg, const JobOptions& options);

struct CompareOptions {
  std::vector<std::string> dirs;      ///< run directories, or sweep directories (standing for their runs/*)
  std::string out_dir;                ///< "": the first directory
  std::vector<std::string> measured;  ///< measured triaxial curves (eps_a q eps_v), drawn as markers
};

/// `grainlab compare DIR... [--out DIR] [--measured FILE]...`: several triaxial runs, or several simple shear
/// runs, on one set of plots with their summaries in one table.
int compare_runs_command(const CompareOptions& options);

/// Oedometer (protocols/oedometer.hpp): cylinder genesis at the target height, then the loading stages;
/// writes manifest.json, series.tsv and stages.tsv. Returns 0, or 4 when a stage does not converge.
int run_oedometer_job(ConfigReader& cfg, const JobOptions& options);

/// Run the job that `job.kind` names ("box" default, "genesis", "triaxial", "oedometer", "simple_shear"). Returns the process exit code.
int run_job(ConfigReader& cfg, const JobOptions& options);

/// Stacked-ring simple shear (protocols/simple_shear.hpp): specimen preparation in the ring cell, laminar shear
/// with the cap servo-held, records, full records and outputs. Returns the exit code.
int run_simple_shear_job(ConfigReader& cfg, const JobOptions& options);

}  // namespace grainlab
