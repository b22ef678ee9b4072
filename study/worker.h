// One run, resumable: builds the scene (or resumes from the newest intact checkpoint), steps
// to the end time recording observations, writes checkpoints at simulated-time and wall-clock
// intervals and at the end, and on SIGINT / SIGTERM finishes the current step, writes a
// checkpoint and returns 128 + signal number. The same code is the manager's worker process
// and a Slurm array task.
#pragma once

#include <filesystem>
#include <string>

#include "params.h"

namespace segwave {

struct WorkerOptions {
  std::filesystem::path run_dir;     // holds params.txt (canonical parameter text)
  double duration = 10.0;            // simulated time after rotation starts [s]
  double checkpoint_interval = 1.0;  // simulated seconds between checkpoints (0 = off)
  double checkpoint_wall = 600.0;    // wall-clock seconds between checkpoints (0 = off)
  double snapshot_interval = 0;      // simulated seconds between snapshots (0 = off), in snapshots/
  int keep = 3;                      // checkpoints kept
  int threads = 0;                   // OpenMP threads (0 = default)
  bool allow_version_change = false; // resume a checkpoint written by another engine version
};

// Exit code: 0 finished, 128 + signal when interrupted, throws on errors (BlowUpError,
// CheckpointMismatch, std::invalid_argument for bad parameters).
int run_worker(const WorkerOptions& options);

// File names inside a run directory.
inline constexpr const char* kParamsFile = "params.txt";
inline constexpr const char* kLogFile = "run.log";
inline constexpr const char* kProgressFile = "progress.txt";
inline constexpr const char* kSnapshotDir = "snapshots";  // snapshot-<step>.h5 and snapshots.xdmf

}  // namespace segwave
