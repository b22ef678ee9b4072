// `study run`, `study status`, `study query`, `study reindex`: the study manager's commands.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "catalogue.h"
#include "cli_util.h"
#include "database.h"
#include "manager.h"
#include "plan.h"
#include "study_lock.h"

namespace po = boost::program_options;

namespace segwave {

namespace {
po::positional_options_description positional(const char* first, const char* second = nullptr) {
  po::positional_options_description pos;
  pos.add(first, 1);
  if (second) pos.add(second, 1);
  return pos;
}
}  // namespace

int cmd_run(const std::vector<std::string>& args) {
  ManagerOptions o;
  std::string sweep;
  po::options_description desc("run options");
  desc.add_options()
      ("sweep", po::value(&sweep)->required(), "sweep file (positional)")
      ("jobs,j", po::value(&o.jobs)->default_value(0), "runs at a time (0 = the sweep's [study] jobs)")
      ("threads,t", po::value(&o.threads)->default_value(0), "OpenMP threads per run (0 = the sweep's [study] threads)")
      ("max-retries", po::value(&o.max_retries)->default_value(o.max_retries),
       "restarts of a worker that died without an answer")
      ("stop-timeout", po::value(&o.stop_timeout)->default_value(o.stop_timeout),
       "after SIGINT / SIGTERM, kill the workers that have not checkpointed within this many seconds "
       "(0 = wait for them; a second ^C or SIGQUIT kills them at once)")
      ("widen-min", po::value(&o.widen_min_seconds)->default_value(o.widen_min_seconds),
       "at the tail, when nothing is queued and threads idle: the running run with the longest way to go, "
       "if more than this many seconds, checkpoints and resumes on them too (inf = never)")
      ("allow-version-change", po::bool_switch(&o.allow_version_change),
       "resume runs checkpointed by another build (version, git commit or build flags)")
      ("executor", po::value(&o.executor)->default_value(o.executor),
       "local (worker processes on this machine) | slurm (one job array; docs/cluster.md)")
      ("partition", po::value(&o.slurm.partition), "slurm: sbatch --partition")
      ("time", po::value(&o.slurm.time),
       "slurm: sbatch --time of each task (default: 1.5 x the longest estimated run + 10 min)")
      ("account", po::value(&o.slurm.account), "slurm: sbatch --account")
      ("slurm-arg", po::value(&o.slurm.extra)->composing(), "slurm: one more sbatch argument, as is (repeatable)")
      ("signal", po::value(&o.slurm.signal)->default_value(o.slurm.signal),
       "slurm: sbatch --signal; the worker checkpoints and stops on USR1, and the task requeues itself")
      ("wait", po::bool_switch(&o.wait), "slurm: watch the tasks, ingest their results, return when all have ended")
      ("slurm-poll", po::value(&o.slurm.poll_seconds)->default_value(o.slurm.poll_seconds),
       "slurm: with --wait, ask squeue / sacct at most every this many seconds");
  add_take_over_option(desc, &o.take_over);
  po::variables_map vm;
  const auto pos = positional("sweep");
  if (!parse_options("run", args, desc, vm, &pos)) return 0;
  if (o.executor != "slurm")
    for (const char* k : {"partition", "time", "account", "slurm-arg", "wait", "slurm-poll"})
      if (vm.count(k) && !vm[k].defaulted() && (std::string(k) != "wait" || o.wait))
        throw UsageError(std::string("--") + k + ": only with --executor slurm");
  if (!(o.slurm.poll_seconds >= 0.1) || !std::isfinite(o.slurm.poll_seconds))
    throw UsageError("--slurm-poll = " + std::to_string(o.slurm.poll_seconds) + ": must be >= 0.1 [s]");
  if (o.jobs < 0) throw UsageError("--jobs = " + std::to_string(o.jobs) + ": must be >= 0");
  if (o.threads < 0) throw UsageError("--threads = " + std::to_string(o.threads) + ": must be >= 0");
  o.sweep_file = sweep;
  return run_study(o);
}

int cmd_plan(const std::vector<std::string>& args) {
  std::string sweep;
  int jobs = 0, threads = 0;
  bool take_over = false;
  po::options_description desc("plan options");
  desc.add_options()
      ("sweep", po::value(&sweep)->required(), "sweep file (positional)")
      ("jobs,j", po::value(&jobs)->default_value(0), "runs at a time (0 = the sweep's [study] jobs)")
      ("threads,t", po::value(&threads)->default_value(0), "OpenMP threads per run (0 = the sweep's [study] threads)");
  add_take_over_option(desc, &take_over);
  po::variables_map vm;
  const auto pos = positional("sweep");
  if (!parse_options("plan", args, desc, vm, &pos)) return 0;
  if (jobs < 0) throw UsageError("--jobs = " + std::to_string(jobs) + ": must be >= 0");
  if (threads < 0) throw UsageError("--threads = " + std::to_string(threads) + ": must be >= 0");
  return study_plan(sweep, threads, jobs, take_over);
}

int cmd_status(const std::vector<std::string>& args) {
  std::string sweep;
  bool take_over = false;
  po::options_description desc("status options");
  desc.add_options()("sweep", po::value(&sweep)->required(), "sweep file (positional)");
  add_take_over_option(desc, &take_over);
  po::variables_map vm;
  const auto pos = positional("sweep");
  if (!parse_options("status", args, desc, vm, &pos)) return 0;
  return study_status(sweep, take_over);
}

int cmd_reindex(const std::vector<std::string>& args) {
  std::string sweep;
  bool take_over = false;
  po::options_description desc("reindex options");
  desc.add_options()("sweep", po::value(&sweep)->required(), "sweep file (positional)");
  add_take_over_option(desc, &take_over);
  po::variables_map vm;
  const auto pos = positional("sweep");
  if (!parse_options("reindex", args, desc, vm, &pos)) return 0;
  return study_reindex(sweep, take_over);
}

int cmd_query(const std::vector<std::string>& args) {
  std::string what, sweep, format = "table";
  double ratio = 0;
  bool take_over = false;
  po::options_description desc("query options");
  desc.add_options()
      ("what", po::value(&what)->required(), "fig2 | status | front | profile | samples (positional)")
      ("sweep", po::value(&sweep)->required(),
       "sweep file, or a results database: a *.sqlite file or a directory holding results.sqlite (positional)")
      ("ratio", po::value(&ratio), "density ratio (front, profile, samples)")
      ("format", po::value(&format)->default_value(format), "table | csv | json");
  add_take_over_option(desc, &take_over);
  po::variables_map vm;
  const auto pos = positional("what", "sweep");
  if (!parse_options("query", args, desc, vm, &pos)) return 0;
  if (what != "fig2" && what != "status" && what != "front" && what != "profile" && what != "samples")
    throw UsageError("query \"" + what + "\": allowed: fig2, status, front, profile, samples");
  if (format != "table" && format != "csv" && format != "json")
    throw UsageError("--format = \"" + format + "\": allowed: table, csv, json");
  if (what != "fig2" && what != "status" && !vm.count("ratio")) throw UsageError("query " + what + " needs --ratio R");
  // A results database instead of a sweep file (a copied study such as results/paper/): every
  // run in it is queried, since the sweep that says which runs belong is not at hand.
  const std::filesystem::path path(sweep);
  if (std::filesystem::is_directory(path) || path.extension() == ".sqlite") {
    const auto file = std::filesystem::is_directory(path) ? db::Database::file_in(path) : path;
    std::fputs(check_study_host(file.parent_path().empty() ? "." : file.parent_path(), /*writes=*/false, take_over).c_str(),
               stderr);
    std::fputs(Catalogue::query_file(file, what, ratio, format).c_str(), stdout);
    return 0;
  }
  return study_query(sweep, what, ratio, format, take_over);
}

}  // namespace segwave
