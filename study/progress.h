// progress.txt: what the worker of a run is doing now. The worker rewrites it atomically about
// every 2 s (placing, settling, running) and at the end; the manager's display and `study
// status` read it. Format: "key = value" lines (docs/file-formats.md); one struct, one writer,
// one parser, so no reader parses keys of its own.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

namespace segwave {

enum class Phase { placing, settling, running, interrupted, done, failed };
const char* phase_name(Phase p);

struct Progress {
  static constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();
  Phase phase = Phase::placing;
  int64_t step = 0;                      // steps done since the rotation started
  int64_t total_steps = 0;               // steps of the whole run
  double time = 0;                       // simulated time since the rotation started [s]
  double duration = 0;                   // simulated time of the whole run [s]
  double particle_steps_per_s = kUnknown;
  double eta_s = kUnknown;               // wall seconds to the end of the run
  int64_t samples = 0;                   // observation samples recorded
  // While settling: simulated settling time so far, the settling criterion's current value and
  // the threshold it must fall below (scene.h, settle()).
  double settle_time = kUnknown;         // [s]
  double settle_value = kUnknown;
  double settle_threshold = kUnknown;
  // Who writes it: process id, host, wall-clock time of writing (Unix seconds), and the Slurm
  // array task ("<array job>_<task>", empty outside Slurm).
  int64_t pid = 0;
  std::string host;
  double updated = kUnknown;
  std::string slurm_task;
};

std::string format_progress(const Progress& p);

// Never throws. A text that is not a progress file (a line without " = ", a known key with a
// value that is not a finite number in range, an unknown phase, more than kMaxProgressBytes)
// gives nullopt and, in `error`, the first problem with its line number. Unknown keys are
// ignored (a newer worker may write more).
inline constexpr std::size_t kMaxProgressBytes = 64 * 1024;
std::optional<Progress> parse_progress(std::string_view text, std::string* error = nullptr);

// <run_dir>/progress.txt: nullopt when absent (no error) or unusable (`error` names the file).
std::optional<Progress> read_progress(const std::filesystem::path& run_dir, std::string* error = nullptr);
// Written atomically (write_file_atomic: unique temporary name, checked writes, fsync, rename).
void write_progress(const std::filesystem::path& run_dir, const Progress& p);

}  // namespace segwave
