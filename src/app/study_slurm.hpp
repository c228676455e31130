// The Slurm batch scripts of a study on a cluster: the job that makes its beds (`helica study
// CONFIG --beds`), a job array with one task per planned run (`--point $SLURM_ARRAY_TASK_ID
// --restart`, under srun when a run spans several ranks), and the merge job that writes the study's tables once every task is done.
#pragma once

#include <cstddef>
#include <string>

namespace helica {

struct SlurmOptions {
  std::string helica;           // the program, absolute
  std::string config;           // the study's config, absolute
  std::string output;           // the study folder, absolute
  std::size_t points = 0;       // planned runs
  int cpus_per_task = 1;        // OpenMP threads of each run (of each of its ranks)
  int ranks_per_run = 1;        // > 1: each array task's run is divided among this many MPI ranks (srun)
  std::string time = "24:00:00";  // each task's wall-time limit
  std::string partition;        // empty: the cluster's default
  std::string extra_args;       // passed on to every `helica study` (e.g. --rpm, --gravity)
  std::string beds_args;        // passed on to the beds job only (--rebuild-bed)
};

std::string study_beds_script(const SlurmOptions& o);
std::string study_array_script(const SlurmOptions& o);
std::string study_merge_script(const SlurmOptions& o);
// Submits the beds job, the array once it succeeded, then the merge to run after the array
// however its tasks ended.
std::string study_submit_script(const SlurmOptions& o);

}  // namespace helica
