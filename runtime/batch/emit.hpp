#pragma once
/// @file emit.hpp
/// @brief `grainlab sweep PLAN --emit slurm|parallel`: the same runs as the local pool, as files for other
/// runners (emitted, never submitted). Every runner reads one command list, `commands.txt` (one
/// `grainlab run …` line per run, in runs.tsv order; `specimen_commands.txt` for shared specimens).
#include <string>
#include <vector>

#include "runtime/batch/plan.hpp"

namespace grainlab::batch {

/// commands.txt (+ specimen_commands.txt) in the sweep directory; returns the files written.
std::vector<std::string> write_command_lists(const SweepPlan& plan, const RunTable& table, const std::string& binary);

/// sweep.slurm (array job, `%throttle` at once, task i runs line i+1 of commands.txt, SIGTERM 120 s before
/// the time limit reaches grainlab, exit 75 requeues the task), specimens.slurm, collect.slurm and submit.sh
/// (sbatch chain with afterok / afterany dependencies). Returns the files written.
std::vector<std::string> emit_slurm(const SweepPlan& plan, const RunTable& table, const std::string& binary, int throttle);

/// sweep.parallel.sh: GNU parallel over commands.txt with `--jobs`, `--joblog` and `--resume-failed`
/// (rerunning the script resumes), then `grainlab collect`. Returns the files written.
std::vector<std::string> emit_parallel(const SweepPlan& plan, const RunTable& table, const std::string& binary);

}  // namespace grainlab::batch
