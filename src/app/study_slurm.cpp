#include "app/study_slurm.hpp"

#include <fmt/format.h>

namespace helica {

namespace {

// A path or argument for a bash line, in single quotes.
std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "'\\''";
    else out += c;
  }
  return out + "'";
}

std::string header(const SlurmOptions& o, const std::string& name, const std::string& log) {
  std::string h = fmt::format(
      "#!/bin/bash\n"
      "#SBATCH --job-name={}\n"
      "#SBATCH --ntasks=1\n"
      "#SBATCH --cpus-per-task={}\n"
      "#SBATCH --time={}\n"
      "#SBATCH --output={}\n",
      name, o.cpus_per_task, o.time, log);
  if (!o.partition.empty()) h += fmt::format("#SBATCH --partition={}\n", o.partition);
  return h + "set -euo pipefail\nexport OMP_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n";
}

}  // namespace

std::string study_beds_script(const SlurmOptions& o) {
  std::string s = header(o, "helica-study-beds", o.output + "/slurm/beds.log");
  std::string args = o.extra_args;
  if (!o.beds_args.empty()) args += (args.empty() ? "" : " ") + o.beds_args;
  s += fmt::format(
      "# Every bed the study's points run on, settled once each (or checked for reuse), before the\n"
      "# array starts: no two tasks settle one bed, on any file system.\n"
      "{} study {} --output {} --beds --threads \"$OMP_NUM_THREADS\" --quiet{}\n",
      quoted(o.helica), quoted(o.config), quoted(o.output), args.empty() ? "" : " " + args);
  return s;
}

std::string study_array_script(const SlurmOptions& o) {
  std::string s = header(o, "helica-study", o.output + "/slurm/point_%a.log");
  s.insert(s.find("#SBATCH --ntasks"), fmt::format("#SBATCH --array=0-{}\n", o.points - 1));
  if (o.ranks_per_run > 1) {
    s.replace(s.find("#SBATCH --ntasks=1"), 18, fmt::format("#SBATCH --ntasks={}", o.ranks_per_run));
    s += fmt::format("# Each point's run divided among {} MPI ranks (srun starts them; helica cuts the bed\n"
                     "# into as many bricks), each with $OMP_NUM_THREADS OpenMP threads.\n",
                     o.ranks_per_run);
  }
  s += fmt::format(
      "# One run of the study per task: point $SLURM_ARRAY_TASK_ID of {} (`helica study --dry-run` lists\n"
      "# them). --restart continues a task that was requeued or cut short from its checkpoint; a finished\n"
      "# point is only summarised again. The beds job made the beds; a point whose bed is missing\n"
      "# settles it, and points that share it wait for the first (a lock beside the bed file).\n"
      "{}{} study {} --output {} --point \"$SLURM_ARRAY_TASK_ID\" --restart --threads \"$OMP_NUM_THREADS\" --quiet{}\n",
      o.points, o.ranks_per_run > 1 ? "srun " : "", quoted(o.helica), quoted(o.config), quoted(o.output), o.extra_args.empty() ? "" : " " + o.extra_args);
  return s;
}

std::string study_merge_script(const SlurmOptions& o) {
  std::string s = header(o, "helica-study-merge", o.output + "/slurm/merge.log");
  const auto at = s.find("#SBATCH --cpus-per-task=");
  const auto end = s.find('\n', at);
  s.replace(at, end - at, "#SBATCH --cpus-per-task=1");
  s += fmt::format(
      "# The study's tables, comparisons and figures from every point's result (each run's\n"
      "# study_point.json); a point that did not finish is listed as failed with the reason.\n"
      "{} study {} --output {} --merge{}\n",
      quoted(o.helica), quoted(o.config), quoted(o.output), o.extra_args.empty() ? "" : " " + o.extra_args);
  return s;
}

std::string study_submit_script(const SlurmOptions& o) {
  return fmt::format(
      "#!/bin/bash\n"
      "# Submits the study's beds job, its job array once the beds are made, and after the array\n"
      "# the merge (which runs however the tasks ended).\n"
      "set -euo pipefail\n"
      "cd {}\n"
      "mkdir -p slurm\n"
      "beds=$(sbatch --parsable study_beds.slurm)\n"
      "array=$(sbatch --parsable --dependency=afterok:\"${{beds%%;*}}\" study_array.slurm)\n"
      "sbatch --dependency=afterany:\"${{array%%;*}}\" study_merge.slurm\n"
      "echo \"beds job ${{beds%%;*}}, array ${{array%%;*}}\"\n",
      quoted(o.output));
}

}  // namespace helica
