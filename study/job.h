// One job: what the manager asks of a worker and what `study worker` takes on its command line,
// described once. Every executor (local processes, Slurm array tasks) runs the command line
// worker_command() builds; cmd_worker parses it with add_worker_options(); the defaults are
// JobSettings' (also the sweep file's [run] defaults), so the two sides cannot drift apart.
#pragma once

#include <boost/program_options.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace segwave {

struct Sweep;

// How a run is driven; NOT part of the run key (extending `duration` continues runs).
// Simulated seconds count from the start of the rotation (t = 0 after settling).
struct JobSettings {
  double duration = 60.0;            // simulated seconds after rotation starts [s]
  double checkpoint_interval = 1.0;  // simulated seconds between checkpoints (0 = off) [s]
  double checkpoint_wall = 600.0;    // wall-clock seconds between checkpoints (0 = off) [s]
  int keep = 3;                      // checkpoints kept per run
  double snapshot_interval = 0;      // simulated seconds between snapshots (0 = off) [s]
  std::vector<double> snapshot_times;  // snapshots at these simulated times too [s], ascending
};

struct JobSpec {
  std::filesystem::path run_dir;     // holds params.txt (canonical parameter text)
  JobSettings settings;
  int threads = 0;                   // OpenMP threads (0 = default)
  bool allow_version_change = false; // resume a checkpoint written by another build
};

// The job of run `run` of the sweep: its directory, the sweep's [run] settings (snapshots only
// where [run] snapshot_ratios selects the run's density ratio).
JobSpec job_of(const Sweep& sweep, std::size_t run, int threads, bool allow_version_change);

// `study worker RUN_DIR --duration ... --threads T ...` after the executable's name.
std::vector<std::string> worker_arguments(const JobSpec& job);

// The options worker_arguments() writes, bound to `job`, with JobSpec's defaults; RUN_DIR is the
// positional "run-dir" bound to `run_dir`. Checks ranges with check_job().
void add_worker_options(boost::program_options::options_description& desc, JobSpec& job, std::string& run_dir);

// Throws std::invalid_argument naming the option, its value and what is allowed.
void check_job(const JobSpec& job);

// "1.3,10.3,30.5" <-> {1.3, 10.3, 30.5} (17 significant digits: exact round trip).
std::string format_times(const std::vector<double>& times);
std::vector<double> parse_times(const std::string& text);  // std::invalid_argument on bad text

}  // namespace segwave
