#pragma once
/// @file commands.hpp
/// @brief The batch sub-commands of the grainlab CLI; each takes the words after its name and returns the
/// process exit code (InputError propagates: the CLI maps it to 2).
#include <string>
#include <vector>

namespace grainlab::batch {

/// `grainlab sweep PLAN.toml [--out DIR] [--jobs K] [--threads T] [--emit slurm|parallel] [--throttle N]
/// [--dry-run] [--quiet]`: expand the plan into DIR/runs.tsv and DIR/commands.txt, then run it with the
/// local pool (skipping finished runs), then write DIR/collect.tsv. 0: all runs finished; 3: some failed;
/// 75: stopped by SIGTERM/SIGINT (forwarded to the runs; rerun the same command to resume).
int sweep_command(const std::vector<std::string>& args);

/// `grainlab collect DIR [--sim COL,COL,…] [--sim-dir D]`: DIR/collect.tsv; with --sim also the
/// GrainLearning `<description>_sim.txt` / `_param.txt` files (in D, default DIR/grainlearning).
int collect_command(const std::vector<std::string>& args);

extern const char* const kBatchUsage;

}  // namespace grainlab::batch
