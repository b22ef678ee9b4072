// The study manager: `study run SWEEP`. Runs every run of a sweep in worker processes, at most
// `jobs` at a time, resumes what was interrupted, records everything in <output>/results.sqlite.
#pragma once

#include <filesystem>
#include <string>

#include "slurm.h"

namespace segwave {

struct ManagerOptions {
  std::filesystem::path sweep_file;
  int jobs = 0;                      // 0 = the sweep file's [study] jobs
  int threads = 0;                   // 0 = the sweep file's [study] threads
  bool allow_version_change = false;
  int max_retries = 3;               // restarts of a worker that died without an answer
  double stop_timeout = 0;           // after a stop request, kill the workers after this many s (0 = never)
  // The tail: when nothing is queued and threads of the budget (jobs x threads) idle, the
  // running run with the longest estimated time to go, if more than this [s], checkpoints and
  // resumes on them (local executor only; inf = never).
  double widen_min_seconds = 600;
  std::string executor = "local";    // "local" or "slurm"
  SlurmOptions slurm;                // with executor "slurm" (jobs and threads are set from above)
  bool wait = false;                 // slurm: watch the tasks and ingest until they have ended
  bool take_over = false;            // output on a network file system used from another host (check_study_host)
};

// Exit code: 0 all runs done (slurm without --wait: submitted), 1 some failed or stopped from
// outside, 128 + signal after a SIGINT / SIGTERM / SIGQUIT to the manager. Throws
// SweepError / std::invalid_argument / DatabaseError for bad input (exit 2, nothing touched).
int run_study(const ManagerOptions& options);

// `study status`, `study reindex`, `study query ...`: see the command's --help.
// `take_over`: see check_study_host (study_lock.h).
int study_status(const std::filesystem::path& sweep_file, bool take_over = false);
int study_reindex(const std::filesystem::path& sweep_file, bool take_over = false);
int study_query(const std::filesystem::path& sweep_file, const std::string& what, double ratio,
                const std::string& format, bool take_over = false);

}  // namespace segwave
