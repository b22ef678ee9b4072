// A run directory, <output>/runs/<run key>/: the truth about one run. The worker writes
// params.txt (once), checkpoints, progress.txt and run.log; the manager adds failed.txt when a
// run fails and worker.log (the worker's own output).
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "params.h"
#include "state.h"

namespace segwave {

inline constexpr const char* kFailedFile = "failed.txt";
inline constexpr const char* kWorkerLogFile = "worker.log";

// Exclusive lock on <run_dir>/worker.lock held by the worker running the run, so that two
// workers never advance the same run at once; blocks until the previous holder is gone (the
// kernel drops the lock when a process dies, so it cannot go stale).
class RunLock {
 public:
  explicit RunLock(const std::filesystem::path& run_dir);
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  int fd_ = -1;
};

// Writes `text` to `path` atomically (temporary file in the same directory, fsync, rename).
void write_file_atomic(const std::filesystem::path& path, const std::string& text);
std::string read_text_file(const std::filesystem::path& path);

// "key = value" lines of progress.txt; empty when absent or unreadable.
std::map<std::string, std::string> read_progress(const std::filesystem::path& run_dir);

// Creates the directory with its params.txt, or checks that an existing one holds exactly
// these parameters (std::runtime_error naming the file otherwise).
void prepare_run_dir(const std::filesystem::path& run_dir, const SimulationParams& params);

// What the run directory says: its newest intact checkpoint (if any), whether it reached
// `duration`, and the failure message recorded by the manager (if any).
struct RunDirStatus {
  std::optional<SimulationState> newest;
  bool done = false;
  std::string failure;
  int64_t total_steps = 0;
};
RunDirStatus inspect_run_dir(const std::filesystem::path& run_dir, const SimulationParams& params, double duration);

}  // namespace segwave
