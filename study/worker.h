// One run, resumable: builds the scene (or resumes from the newest intact checkpoint), steps
// to the end time recording observations, writes checkpoints at simulated-time and wall-clock
// intervals and at the end, snapshots at the requested times, and on SIGTERM, SIGUSR1 or a first
// SIGINT (in any phase: waiting for the run lock, placing, settling, running) stops within about
// a second: while running it writes a checkpoint first; while settling it writes none (settling
// starts again from the placement, with the same bits). Returns 128 + signal number then. The
// same code is the manager's worker process and a Slurm array task (job.h: the job).
#pragma once

#include <filesystem>
#include <string>

#include "job.h"
#include "params.h"

namespace segwave {

// Exit code: 0 finished, 128 + signal when stopped; throws on errors (BlowUpError,
// CheckpointMismatch, std::invalid_argument for bad parameters or a checkpoint of another build).
int run_worker(const JobSpec& job);

// File names inside a run directory (run_dir.h: RunDir).
inline constexpr const char* kParamsFile = "params.txt";
inline constexpr const char* kLogFile = "run.log";
inline constexpr const char* kProgressFile = "progress.txt";
inline constexpr const char* kSnapshotDir = "snapshots";  // snapshot-<step>.h5 and snapshots.xdmf

}  // namespace segwave
