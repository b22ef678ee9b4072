// A run directory, <output>/runs/<run key>/: the truth about one run. The manager writes
// params.txt (once); the worker writes checkpoints, progress.txt (progress.h), run.log and, when
// it fails with an error, failed.txt; the executor appends the worker's own output to
// worker.log. For a worker that died without writing failed.txt, the manager writes it (local
// executor) or the Slurm task script does (slurm executor).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "params.h"
#include "worker.h"
#include "checkpoint.h"
#include "state.h"

namespace segwave {

inline constexpr const char* kFailedFile = "failed.txt";
inline constexpr const char* kWorkerLogFile = "worker.log";

// The file names of one run directory, in one place.
class RunDir {
 public:
  explicit RunDir(std::filesystem::path dir) : dir_(std::move(dir)) {}
  const std::filesystem::path& path() const { return dir_; }
  std::filesystem::path params() const { return dir_ / kParamsFile; }
  std::filesystem::path run_log() const { return dir_ / kLogFile; }
  std::filesystem::path worker_log() const { return dir_ / kWorkerLogFile; }
  std::filesystem::path progress() const { return dir_ / kProgressFile; }
  std::filesystem::path failed() const { return dir_ / kFailedFile; }
  std::filesystem::path snapshots() const { return dir_ / kSnapshotDir; }
  std::filesystem::path lock() const { return dir_ / "worker.lock"; }

 private:
  std::filesystem::path dir_;
};

// Exclusive lock on <run_dir>/worker.lock held by the worker running the run, so that two
// workers never advance the same run at once; blocks until the previous holder is gone (the
// kernel drops the lock when a process dies, so it cannot go stale). The file says who holds
// it ("<pid> on <host>"), for a person looking. With `give_up`, waits by
// polling (every 50 ms) and stops waiting when it returns true: acquired() is then false.
class RunLock {
 public:
  explicit RunLock(const std::filesystem::path& run_dir, const std::function<bool()>& give_up = nullptr);
  ~RunLock();
  bool acquired() const { return fd_ >= 0; }
  // Whether a live process holds the run lock of `run_dir` now (a worker runs the run).
  static bool held(const std::filesystem::path& run_dir);
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  int fd_ = -1;
};

// Writes `text` to `path` atomically (temporary file in the same directory, fsync, rename).
void write_file_atomic(const std::filesystem::path& path, const std::string& text);
std::string read_text_file(const std::filesystem::path& path);

// Reads a run's params.txt: at most kMaxParamsFileBytes of canonical parameter text
// (params_from_canonical_text: every key once, each value of its type and range) of valid
// parameters (validate()). Throws std::invalid_argument naming the file and the problem.
inline constexpr std::size_t kMaxParamsFileBytes = 64 * 1024;
SimulationParams read_params_file(const std::filesystem::path& path);

// Creates the directory with its params.txt, or checks that an existing one holds exactly
// these parameters (std::runtime_error naming the file otherwise).
void prepare_run_dir(const std::filesystem::path& run_dir, const SimulationParams& params);

// What the run directory says: its newest intact checkpoint (if any), whether it reached
// `duration`, and the failure message recorded by the manager (if any).
struct RunDirStatus {
  std::optional<SimulationState> newest;
  CheckpointInfo newest_info;  // who wrote the newest checkpoint, the run's cost up to it
  bool done = false;
  std::string failure;
  int64_t total_steps = 0;
  // The checkpoints found damaged on the way to the newest intact one (newest first), each with
  // its file, what is wrong and what was used instead.
  std::vector<std::string> warnings;
};
// The steps of a run of `duration` simulated seconds after rotation starts.
int64_t run_total_steps(const SimulationParams& params, double duration);
RunDirStatus inspect_run_dir(const std::filesystem::path& run_dir, const SimulationParams& params, double duration);

}  // namespace segwave
