// `study worker RUN_DIR`: runs (or resumes) the run whose parameters are in RUN_DIR/params.txt.
#include <filesystem>

#include "cli_util.h"
#include "job.h"
#include "progress.h"
#include "run_dir.h"
#include "worker.h"

namespace po = boost::program_options;

namespace segwave {

int cmd_worker(const std::vector<std::string>& args) {
  JobSpec job;
  std::string dir;
  po::options_description desc("worker options");
  add_worker_options(desc, job, dir);
  po::positional_options_description pos;
  pos.add("run-dir", 1);
  po::variables_map vm;
  try {
    if (!parse_options("worker", args, desc, vm, &pos)) return 0;
  } catch (const std::invalid_argument& e) {  // a bad --snapshot-times
    throw UsageError(e.what());
  }
  job.run_dir = dir;
  try {
    return run_worker(job);
  } catch (const std::exception& e) {
    // The run directory records the failure itself, so that whoever started the worker (the
    // manager, a Slurm task, a person) and `study status` see the same reason.
    const RunDir run(job.run_dir);
    std::error_code ec;
    if (std::filesystem::is_regular_file(run.params(), ec)) {
      try {
        write_file_atomic(run.failed(), "study worker: " + std::string(e.what()) + "\n");
      } catch (const std::exception&) {
      }
    }
    throw;
  }
}

}  // namespace segwave
