// Checkpoints: a SimulationState written to HDF5, nothing more, nothing less, so that a
// resumed run is bit-identical to one that never stopped. Layout in docs/file-formats.md.
// hdf5.h stays inside checkpoint.cpp.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "state.h"

namespace segwave {

inline constexpr int kCheckpointFormatVersion = 3;  // 2: the observable registry's /observables; 3: the run's cost

// A file that is not a readable, intact segwave checkpoint: missing, truncated, not HDF5,
// a checksum mismatch, a missing dataset. The message names the file and what is wrong.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An intact checkpoint that belongs to another run (parameter hash differs) or was written
// in another format version. Never silently used.
class CheckpointMismatch : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Writes `state` to `path` atomically: a temporary file in the same directory, flushed and
// fsynced, renamed into place, then the directory fsynced. A crash at any moment leaves
// either the old file or the complete new one. Throws CheckpointError on I/O failure.
// Who wrote a checkpoint and what the run had cost when it was written. Not part of the state:
// nothing of the physics depends on it, so a resumed run keeps its bits whatever it holds.
struct RunCost {
  std::string host;                 // host name of the process that wrote the checkpoint
  int64_t threads = 0;              // its OpenMP threads (0 = not recorded)
  double wall_seconds = 0;          // wall-clock seconds of every worker process of the run so far,
                                    // placement and settling included (waiting for the run lock not)
  double settle_wall_seconds = 0;   // of which placement and settling
};

void write_checkpoint(const std::filesystem::path& path, const SimulationState& state, const RunCost& cost = {});

// What a checkpoint records about the engine that wrote it, and the run's cost up to it.
struct CheckpointInfo {
  std::string engine_version, git_commit, build_flags, params_hash;
  RunCost cost;
};

// Reads and verifies (format version, checksum over the restart data). If
// `expected_params_hash` is given, a checkpoint of other parameters throws CheckpointMismatch.
// `info`, if given, receives the writer's engine version and build.
SimulationState read_checkpoint(const std::filesystem::path& path,
                                const std::optional<std::string>& expected_params_hash = std::nullopt,
                                CheckpointInfo* info = nullptr);

// How many times this process has read a checkpoint file (read_checkpoint): lets tests see that
// an unchanged checkpoint is not read again.
uint64_t checkpoint_files_read();

// The checkpoints of one run directory: files named checkpoint-<step, 12 digits>.h5.
class CheckpointStore {
 public:
  explicit CheckpointStore(std::filesystem::path dir, int keep = 3);

  // Writes checkpoint-<step>.h5 for the state, then deletes all but the newest `keep`.
  std::filesystem::path write(const SimulationState& state, const RunCost& cost = {});

  // The newest checkpoint that reads and verifies; damaged newer ones are reported in
  // `warnings` (name and reason) and skipped; a mismatching one (another run) throws
  // CheckpointMismatch. nullopt when none is usable.
  std::optional<SimulationState> load_newest(const std::string& expected_params_hash,
                                             std::vector<std::string>& warnings,
                                             CheckpointInfo* info = nullptr) const;

  // Existing checkpoint files, oldest first (leftover temporary files are not listed).
  std::vector<std::filesystem::path> list() const;

  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  int keep_;
};

}  // namespace segwave
