#include "runtime/batch/emit.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "runtime/run_directory.hpp"

namespace grainlab::batch {

namespace fs = std::filesystem;

namespace {

std::string in_dir(const SweepPlan& plan, const std::string& name) { return (fs::path(plan.out_dir) / name).string(); }

void write_script(const std::string& path, const std::string& text) {
  write_file_atomically(path, text);
  ::chmod(path.c_str(), 0755);
}

int max_threads(const RunTable& t) {
  int m = 1;
  for (const auto& r : t.runs) m = std::max(m, r.threads);
  for (const auto& r : t.specimens) m = std::max(m, r.threads);
  return m;
}

/// The array-task body shared by sweep.slurm and specimens.slurm.
std::string array_script(const SweepPlan& plan, const std::string& job, const std::string& list, std::size_t count,
                         int throttle, int cpus) {
  const std::string q = shell_command({in_dir(plan, list)});
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "#SBATCH --job-name=" << job << "\n"
    << "#SBATCH --array=0-" << (count == 0 ? 0 : count - 1) << "%" << throttle << "\n"
    << "#SBATCH --cpus-per-task=" << cpus << "\n"
    << "#SBATCH --ntasks=1\n"
    << "#SBATCH --output=" << in_dir(plan, "slurm") << "/%x_%a.out\n"
    << "#SBATCH --signal=B:TERM@120\n"
    << "#SBATCH --requeue\n"
    << "# Emitted by grainlab sweep " << plan.source << ": array task i runs line i+1 of " << list << ".\n"
    << "# grainlab run skips a finished run and resumes one with a checkpoint; exit code 75 (interrupted after\n"
    << "# a checkpoint) requeues the task.\n"
    << "set -u\n"
    << "line=$(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" " << q << ")\n"
    << "if [ -z \"$line\" ]; then echo \"no line $((SLURM_ARRAY_TASK_ID + 1)) in " << list << "\" >&2; exit 2; fi\n"
    << "bash -c \"exec $line\" &\n"
    << "child=$!\n"
    << "trap 'kill -TERM \"$child\" 2>/dev/null' TERM INT\n"
    << "wait \"$child\"; rc=$?\n"
    << "if [ \"$rc\" -gt 128 ] && kill -0 \"$child\" 2>/dev/null; then wait \"$child\"; rc=$?; fi\n"
    << "if [ \"$rc\" -eq 75 ] && command -v scontrol >/dev/null 2>&1; then\n"
    << "  scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"\n"
    << "fi\n"
    << "exit \"$rc\"\n";
  return s.str();
}

}  // namespace

std::vector<std::string> write_command_lists(const SweepPlan& plan, const RunTable& table, const std::string& binary) {
  fs::create_directories(plan.out_dir);
  std::vector<std::string> files;
  const auto write_list = [&](const std::vector<RunSpec>& runs, const std::string& name) {
    std::string text;
    for (const auto& r : runs) text += shell_command(run_argv(r, binary)) + "\n";
    write_file_atomically(in_dir(plan, name), text);
    files.push_back(in_dir(plan, name));
  };
  write_list(table.runs, "commands.txt");
  if (!table.specimens.empty()) write_list(table.specimens, "specimen_commands.txt");
  return files;
}

std::vector<std::string> emit_slurm(const SweepPlan& plan, const RunTable& table, const std::string& binary, int throttle) {
  std::vector<std::string> files = write_command_lists(plan, table, binary);
  fs::create_directories(in_dir(plan, "slurm"));
  const int cpus = max_threads(table);
  write_script(in_dir(plan, "sweep.slurm"), array_script(plan, plan.name, "commands.txt", table.runs.size(), throttle, cpus));
  files.push_back(in_dir(plan, "sweep.slurm"));
  if (!table.specimens.empty()) {
    write_script(in_dir(plan, "specimens.slurm"),
                 array_script(plan, plan.name + "_specimens", "specimen_commands.txt", table.specimens.size(), throttle, cpus));
    files.push_back(in_dir(plan, "specimens.slurm"));
  }
  std::ostringstream c;
  c << "#!/bin/bash\n#SBATCH --job-name=" << plan.name << "_collect\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n"
    << "#SBATCH --output=" << in_dir(plan, "slurm") << "/%x.out\n"
    << "# Emitted by grainlab sweep: gathers every run of the sweep into collect.tsv.\n"
    << "exec " << shell_command({binary, "collect", plan.out_dir}) << "\n";
  write_script(in_dir(plan, "collect.slurm"), c.str());
  files.push_back(in_dir(plan, "collect.slurm"));
  std::ostringstream s;
  s << "#!/bin/bash\n# Submits the sweep " << plan.name << " (" << table.runs.size() << " runs): "
    << (table.specimens.empty() ? "" : "specimens, then ") << "the run array, then collect.\nset -eu\n"
    << "dep=\"\"\n";
  if (!table.specimens.empty())
    s << "sid=$(sbatch --parsable " << shell_command({in_dir(plan, "specimens.slurm")}) << ")\n"
      << "dep=\"--dependency=afterok:${sid%%;*}\"\n";
  s << "aid=$(sbatch --parsable $dep " << shell_command({in_dir(plan, "sweep.slurm")}) << ")\n"
    << "sbatch --parsable --dependency=afterany:${aid%%;*} " << shell_command({in_dir(plan, "collect.slurm")}) << "\n";
  write_script(in_dir(plan, "submit.sh"), s.str());
  files.push_back(in_dir(plan, "submit.sh"));
  return files;
}

std::vector<std::string> emit_parallel(const SweepPlan& plan, const RunTable& table, const std::string& binary) {
  std::vector<std::string> files = write_command_lists(plan, table, binary);
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# GNU parallel job file of the sweep " << plan.name << " (" << table.runs.size() << " runs, " << plan.jobs
    << " at once), emitted by grainlab sweep " << plan.source << ".\n"
    << "# Rerun it to resume: --resume-failed skips the lines the job log records as done and reruns the failed\n"
    << "# ones (grainlab run itself skips finished runs and resumes from checkpoints). Output of\n# each run: grouped on stdout.\n"
    << "set -u\n"
    << "cd " << shell_command({plan.out_dir}) << "\n"
    << "status=0\n";
  if (!table.specimens.empty())
    s << "parallel --jobs " << plan.jobs << " --joblog parallel_specimens.joblog --resume-failed"
      << " < specimen_commands.txt || status=$?\n"
      << "if [ \"$status\" -ne 0 ]; then echo \"specimen runs failed ($status)\" >&2; exit 3; fi\n";
  s << "parallel --jobs " << plan.jobs << " --joblog parallel.joblog --resume-failed"
    << " < commands.txt || status=$?\n"
    << shell_command({binary, "collect", plan.out_dir}) << "\n"
    << "exit \"$status\"\n";
  write_script(in_dir(plan, "sweep.parallel.sh"), s.str());
  files.push_back(in_dir(plan, "sweep.parallel.sh"));
  return files;
}

}  // namespace grainlab::batch
