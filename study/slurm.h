// The Slurm executor: the unfinished runs of a sweep as one job array (`sbatch --array=...%N`),
// each task running the same `study worker` command as the local executor. docs/cluster.md.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "executor.h"

namespace segwave {

struct Sweep;

struct SlurmOptions {
  std::string partition;             // --partition ("" = the cluster's default)
  std::string time;                  // --time ("" = derived from the plan with a margin)
  std::string account;               // --account ("" = none)
  std::vector<std::string> extra;    // --slurm-arg, each passed to sbatch as is
  std::string signal = "B:USR1@120"; // --signal: the worker checkpoints and stops on USR1
  int jobs = 1;                      // tasks at once: the array's %N
  int threads = 1;                   // --cpus-per-task and the worker's --threads
  double poll_seconds = 30.0;        // --slurm-poll: squeue / sacct at most this often (--wait)
};

// The --time of an array whose longest task is estimated at `wall_s`: 1.5 x the estimate plus
// 10 minutes (and the signal's lead time), in whole minutes.
std::string slurm_time_limit(double wall_s, const std::string& signal);

// Checks before anything is touched: sbatch on PATH, and `sbatch --test-only` accepting the
// options (partition, account, time, extra arguments). std::invalid_argument (exit 2) naming
// what is wrong otherwise.
void check_slurm(const SlurmOptions& options);

// `wall_s`: the longest estimated task (for --time when options.time is "").
std::unique_ptr<Executor> make_slurm_executor(const Sweep& sweep, const SlurmOptions& options, double wall_s);

// The study's tasks in the Slurm queue ("<array>_<task>"); empty when it has never submitted any
// or squeue cannot be asked. The local executor refuses to run a study with tasks queued.
std::vector<std::string> slurm_queued_tasks(const Sweep& sweep);

// What Slurm says about the study's runs, for `study status`.
struct SlurmTask {
  std::string task;    // "<array job>_<task>"
  std::string state;   // squeue's state while queued, else sacct's (PENDING, RUNNING, COMPLETED, ...)
  std::string detail;  // squeue's reason while pending, sacct's exit code "code:signal" after
  bool queued = false; // still in the queue (pending, running, requeued, completing)
  std::string log;     // Slurm's output file of the task (task-<i>.out of its submission)
};
struct SlurmView {
  bool submitted = false;                  // the study has Slurm submissions
  std::map<std::string, SlurmTask> by_key; // the newest task of each run key
  std::vector<std::string> sacct_lines;    // the study's arrays as sacct prints them
  std::string unavailable;                 // why squeue or sacct could not be asked ("" = fine)
};
SlurmView slurm_view(const Sweep& sweep);

}  // namespace segwave
