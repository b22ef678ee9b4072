#include "job.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "cli_util.h"
#include "sweep.h"

namespace po = boost::program_options;

namespace segwave {

JobSpec job_of(const Sweep& sweep, std::size_t run, int threads, bool allow_version_change) {
  const RunSpec& r = sweep.runs.at(run);
  JobSpec job;
  job.run_dir = sweep.output_dir / "runs" / r.key;
  job.settings = sweep.run;  // the JobSettings part of [run]
  const std::vector<double>& only = sweep.run.snapshot_ratios;
  const bool selected = only.empty() || std::any_of(only.begin(), only.end(), [&](double x) {
                          return std::abs(x - r.density_ratio) <= 1e-9 * std::abs(x);
                        });
  if (!selected) {
    job.settings.snapshot_interval = 0;
    job.settings.snapshot_times.clear();
  }
  job.threads = threads;
  job.allow_version_change = allow_version_change;
  return job;
}

std::vector<std::string> worker_arguments(const JobSpec& job) {
  const JobSettings& s = job.settings;
  std::vector<std::string> args = {"worker",
                                   job.run_dir.string(),
                                   "--duration",
                                   format_double(s.duration),
                                   "--checkpoint-interval",
                                   format_double(s.checkpoint_interval),
                                   "--checkpoint-wall",
                                   format_double(s.checkpoint_wall),
                                   "--keep",
                                   std::to_string(s.keep),
                                   "--threads",
                                   std::to_string(job.threads)};
  if (s.snapshot_interval > 0) args.insert(args.end(), {"--snapshot-interval", format_double(s.snapshot_interval)});
  if (!s.snapshot_times.empty()) args.insert(args.end(), {"--snapshot-times", format_times(s.snapshot_times)});
  if (job.allow_version_change) args.push_back("--allow-version-change");
  return args;
}

void add_worker_options(po::options_description& desc, JobSpec& job, std::string& run_dir) {
  JobSettings& s = job.settings;
  const auto times = [&s](const std::string& text) { s.snapshot_times = parse_times(text); };
  desc.add_options()
      ("run-dir", po::value(&run_dir)->required(), "run directory holding params.txt (positional)")
      ("duration", po::value(&s.duration)->default_value(s.duration), "simulated time after rotation starts [s]")
      ("checkpoint-interval", po::value(&s.checkpoint_interval)->default_value(s.checkpoint_interval),
       "simulated seconds between checkpoints (0 = off)")
      ("checkpoint-wall", po::value(&s.checkpoint_wall)->default_value(s.checkpoint_wall),
       "wall-clock seconds between checkpoints (0 = off)")
      ("snapshot-interval", po::value(&s.snapshot_interval)->default_value(s.snapshot_interval),
       "simulated seconds between snapshots in RUN_DIR/snapshots/, with snapshots.xdmf for ParaView (0 = off)")
      ("snapshot-times", po::value<std::string>()->notifier(times),
       "snapshots at these simulated times too, comma-separated [s] (e.g. 1.3,10.3,30.5)")
      ("keep", po::value(&s.keep)->default_value(s.keep), "checkpoints kept")
      ("threads", po::value(&job.threads)->default_value(job.threads), "OpenMP threads (0 = default)")
      ("allow-version-change", po::bool_switch(&job.allow_version_change),
       "resume a checkpoint written by another build (version, git commit or build flags)");
}

void check_job(const JobSpec& job) {
  const JobSettings& s = job.settings;
  if (!(s.duration > 0) || !std::isfinite(s.duration))
    throw std::invalid_argument("--duration = " + format_g(s.duration) + ": must be > 0 [s]");
  if (!(s.checkpoint_interval >= 0) || !std::isfinite(s.checkpoint_interval))
    throw std::invalid_argument("--checkpoint-interval = " + format_g(s.checkpoint_interval) + ": must be >= 0 [s] (0 = off)");
  if (!(s.checkpoint_wall >= 0) || !std::isfinite(s.checkpoint_wall))
    throw std::invalid_argument("--checkpoint-wall = " + format_g(s.checkpoint_wall) + ": must be >= 0 [s] (0 = off)");
  if (s.keep < 1) throw std::invalid_argument("--keep = " + std::to_string(s.keep) + ": must be >= 1");
  if (!(s.snapshot_interval >= 0) || !std::isfinite(s.snapshot_interval))
    throw std::invalid_argument("--snapshot-interval = " + format_g(s.snapshot_interval) + ": must be >= 0 [s] (0 = off)");
  if (job.threads < 0) throw std::invalid_argument("--threads = " + std::to_string(job.threads) + ": must be >= 0");
  for (double t : s.snapshot_times)
    if (!(t >= 0) || !(t <= s.duration))
      throw std::invalid_argument("--snapshot-times: " + format_g(t) + " is outside [0, --duration = " + format_g(s.duration) +
                                  "] [s]");
}

std::string format_times(const std::vector<double>& times) {
  std::string out;
  for (double t : times) out += (out.empty() ? "" : ",") + format_double(t);
  return out;
}

std::vector<double> parse_times(const std::string& text) {
  std::vector<double> out;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    const std::string item = text.substr(at, comma - at);
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v) || v < 0)
      throw std::invalid_argument("--snapshot-times = \"" + text + "\": \"" + item +
                                  "\" is not a time; allowed: comma-separated numbers >= 0 [s], e.g. 1.3,10.3,30.5");
    out.push_back(v);
    at = comma + 1;
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace segwave
