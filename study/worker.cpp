#include "worker.h"

#include <unistd.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "checkpoint.h"
#include "cli_util.h"
#include "observations.h"
#include "progress.h"
#include "run_dir.h"
#include "run_loop.h"
#include "scene.h"
#include "simulation.h"
#include "snapshot.h"
#include "version.h"

namespace segwave {

namespace {

volatile std::sig_atomic_t g_signal = 0;      // the first stop signal received (0 = none)
volatile std::sig_atomic_t g_interrupts = 0;  // SIGINTs received

// The most steps the run loop hands to the engine at once (about 0.2 s of the paper scene on
// two cores): a signal is answered, and a wall-clock checkpoint written, that much later at most.
constexpr int64_t kMaxChunk = 512;

// SIGTERM (any number of them: a process group or a whole cgroup may be signalled, and the
// manager forwards its own), SIGUSR1 (Slurm's warning before a time limit) and a first SIGINT
// ask for a checkpoint and a clean exit. A second SIGINT (^C ^C) ends the process at once;
// SIGQUIT keeps its default action. Checkpoints are written atomically, so nothing is damaged.
extern "C" void on_signal(int sig) {
  if (sig == SIGINT) g_interrupts = g_interrupts + 1;
  if (sig == SIGINT && g_interrupts > 1) {
    std::signal(SIGINT, SIG_DFL);
    std::raise(SIGINT);
    return;
  }
  if (g_signal == 0) g_signal = sig;
}

void install_signal_handlers() {
  g_signal = 0;
  g_interrupts = 0;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  for (int sig : {SIGINT, SIGTERM, SIGUSR1}) sigaction(sig, &sa, nullptr);
}

const char* signal_label(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGUSR1: return "SIGUSR1";
  }
  return "a signal";
}

class RunLog {
 public:
  explicit RunLog(const std::filesystem::path& path) : out_(path, std::ios::app) {
    if (!out_) throw std::runtime_error(path.string() + ": cannot open the run log for writing");
  }
  void line(const std::string& text) {
    out_ << text << '\n';
    out_.flush();
  }

 private:
  std::ofstream out_;
};

double unix_time() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// A resumed run continues under the build that wrote its checkpoint only: the same version, git
// commit and build flags (another build may round differently: "same inputs, same bits" would no
// longer hold across the resume), unless --allow-version-change.
void check_same_build(const std::string& hash, const CheckpointInfo& written_by, bool allow, RunLog& log);

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

void check_same_build(const std::string& hash, const CheckpointInfo& w, bool allow, RunLog& log) {
  std::vector<std::string> differ;
  if (w.engine_version != engine_version()) differ.push_back("version " + w.engine_version + " / " + engine_version());
  if (w.git_commit != engine_git_commit()) differ.push_back("git commit " + w.git_commit + " / " + engine_git_commit());
  if (w.build_flags != engine_build_flags())
    differ.push_back("build flags \"" + w.build_flags + "\" / \"" + engine_build_flags() + "\"");
  if (differ.empty()) return;
  std::string what;
  for (const auto& d : differ) what += (what.empty() ? "" : ", ") + d;
  const std::string msg = "run " + hash + " was checkpointed by another build of segwave (checkpoint / this worker: " +
                          what + ")";
  if (!allow)
    throw std::invalid_argument(msg + ": resuming under another build is refused, so that a run never mixes builds "
                                "(--allow-version-change to resume anyway; the results may then differ in the last bits "
                                "from a run under one build)");
  log.line("warning: " + msg + "; resuming anyway (--allow-version-change)");
}

// The steps snapshots are due at: j * interval (like the samples) and the requested times.
class SnapshotSchedule {
 public:
  SnapshotSchedule(const JobSettings& s, double dt) : interval_(s.snapshot_interval), dt_(dt) {
    for (double t : s.snapshot_times) at_.push_back(std::llround(t / dt));
    std::sort(at_.begin(), at_.end());
  }
  bool any() const { return interval_ > 0 || !at_.empty(); }
  bool due(int64_t step) const {
    if (std::binary_search(at_.begin(), at_.end(), step)) return true;
    return interval_ > 0 && interval_step(first_interval_at_or_after(step)) == step;
  }
  // The first due step after `step` (INT64_MAX when none).
  int64_t next_after(int64_t step) const {
    int64_t best = std::numeric_limits<int64_t>::max();
    const auto it = std::upper_bound(at_.begin(), at_.end(), step);
    if (it != at_.end()) best = *it;
    if (interval_ > 0) best = std::min(best, interval_step(first_interval_at_or_after(step + 1)));
    return best;
  }
  // Requested times whose step lies before `step` (already passed when the run resumes there).
  std::vector<int64_t> before(int64_t step) const {
    std::vector<int64_t> out;
    for (int64_t a : at_)
      if (a < step) out.push_back(a);
    return out;
  }

 private:
  int64_t interval_step(int64_t j) const { return std::llround(static_cast<double>(j) * interval_ / dt_); }
  int64_t first_interval_at_or_after(int64_t step) const {
    int64_t j = std::max<int64_t>(0, static_cast<int64_t>(std::floor(static_cast<double>(step) * dt_ / interval_)) - 2);
    while (interval_step(j) < step) ++j;
    return j;
  }
  double interval_, dt_;
  std::vector<int64_t> at_;
};

}  // namespace

int run_worker(const JobSpec& job) {
  check_job(job);
  const JobSettings& o = job.settings;
  const RunDir dir(job.run_dir);
  SimulationParams params = read_params_file(dir.params());
  params.numerics.threads = job.threads;
  validate(params);
  const std::string hash = params_hash(params);
  // Signals are answered from here on, also while waiting for the run lock.
  install_signal_handlers();
  // One worker per run at a time: a worker left over from a killed manager finishes its
  // checkpoint before a new one continues (the lock waits for it).
  const RunLock lock(dir.path(), [] { return g_signal != 0; });
  if (!lock.acquired()) return 128 + g_signal;
  RunLog log(dir.run_log());
  CheckpointStore store(dir.path(), o.keep);
  std::filesystem::remove(dir.failed());  // an older attempt's; this one decides anew

  const auto wall0 = std::chrono::steady_clock::now();
  const auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };
  Progress who;
  who.pid = getpid();
  who.host = host_name();
  if (const char* array = std::getenv("SLURM_ARRAY_JOB_ID"))
    if (const char* task = std::getenv("SLURM_ARRAY_TASK_ID")) who.slurm_task = std::string(array) + "_" + task;
  who.duration = o.duration;

  std::vector<std::string> warnings;
  CheckpointInfo written_by;
  std::optional<SimulationState> resumed = store.load_newest(hash, warnings, &written_by);
  for (const auto& w : warnings) log.line("warning: " + w);
  if (resumed) check_same_build(hash, written_by, job.allow_version_change, log);
  // The run's cost: this process's wall time added to what its checkpoint recorded.
  const RunCost cost_before = resumed ? written_by.cost : RunCost{};
  double settle_wall = 0;  // this process's placement and settling
  const auto cost_now = [&] {
    RunCost c;
    c.host = who.host;
    c.threads = job.threads > 0 ? job.threads : omp_get_max_threads();
    c.wall_seconds = cost_before.wall_seconds + wall();
    c.settle_wall_seconds = cost_before.settle_wall_seconds + settle_wall;
    return c;
  };
  std::optional<Simulation> sim;
  std::optional<SnapshotSchedule> snapshots;
  // Each snapshot refreshes the XDMF (reading only the snapshots it has not read before).
  // Written before a checkpoint of the same step, so a resumed run has every snapshot up to its step.
  XdmfSeriesCache xdmf;
  const auto snapshot = [&] {
    const std::filesystem::path file = write_snapshot(dir.snapshots(), sim->state());
    std::vector<std::string> skipped;
    write_xdmf_series(dir.snapshots(), &skipped, &xdmf);
    for (const auto& w : skipped) log.line("warning: " + w);
    log.line("snapshot " + file.filename().string() + " (t = " + fmt("%.6g", sim->state().time) + " s)");
  };
  if (resumed) {
    resumed->params.numerics.threads = job.threads;
    sim.emplace(std::move(*resumed));
    snapshots.emplace(o, sim->constants().dt);
    log.line("resumed from step " + std::to_string(sim->state().step) + " (t = " + fmt("%.6g", sim->state().time) +
             " s), engine " + engine_version() + " " + engine_git_commit() + ", pid " + std::to_string(getpid()));
    for (int64_t step : snapshots->before(sim->state().step)) {
      char name[64];
      std::snprintf(name, sizeof name, "snapshot-%012lld.h5", static_cast<long long>(step));
      if (!std::filesystem::exists(dir.snapshots() / name))
        log.line("warning: the snapshot at step " + std::to_string(step) + " (t = " +
                 fmt("%.6g", static_cast<double>(step) * sim->constants().dt) +
                 " s) was requested after the run had passed it; it is not written");
    }
  } else {
    log.line("new run " + hash + ", engine " + engine_version() + " " + engine_git_commit() + ", pid " +
             std::to_string(getpid()));
    Progress placing = who;
    placing.phase = Phase::placing;
    placing.updated = unix_time();
    write_progress(dir.path(), placing);
    sim.emplace(place_particles(params));
    // Settling answers signals at each of its checks (every 200 steps) and reports its progress.
    double last_settle_progress = -1e9;
    const SettleReport rep = settle(
        *sim,
        [&](const SettleReport& r) {
          if (wall() - last_settle_progress < 2.0) return;
          last_settle_progress = wall();
          Progress p = who;
          p.phase = Phase::settling;
          p.settle_time = r.time;
          p.settle_value = r.rms_speed;
          p.settle_threshold = r.speed_threshold;
          p.updated = unix_time();
          write_progress(dir.path(), p);
        },
        [] { return g_signal != 0; });
    if (rep.stopped) {
      const int sig = g_signal;
      log.line(std::string("interrupted while settling: ") + signal_label(sig) + " (at " + fmt("%.4g", rep.time) +
               " s simulated; no checkpoint: settling starts again from the placement, with the same bits)");
      Progress p = who;
      p.phase = Phase::interrupted;
      p.updated = unix_time();
      write_progress(dir.path(), p);
      return 128 + sig;
    }
    log.line("settled " + std::to_string(sim->state().size()) + " particles in " + fmt("%.4g", rep.time) +
             " s simulated (" + std::to_string(rep.steps) + " steps)");
    snapshots.emplace(o, sim->constants().dt);
    settle_wall = wall();
    record_sample(*sim);  // t = 0
    if (snapshots->due(0)) snapshot();
    store.write(sim->state(), cost_now());
  }
  for (const auto& w : sim->warnings()) log.line(w);

  const double dt = sim->constants().dt;
  const int64_t total_steps = std::llround(o.duration / dt);
  const int64_t ckpt_steps = o.checkpoint_interval > 0 ? std::max<int64_t>(1, std::llround(o.checkpoint_interval / dt)) : 0;
  // An interval or wall-clock checkpoint this close to the end is not written: the final one
  // follows within a step or two (or 1 % of an interval), and in a store that keeps `keep`
  // checkpoints it would only push out an older one, e.g. when the duration is one step longer
  // than a multiple of the interval.
  const int64_t near_end = std::max<int64_t>(2, ckpt_steps / 100);
  const double sample_interval = params.observe.sample_interval;
  const double n = static_cast<double>(sim->state().size());

  const int64_t start_step = sim->state().step;
  const double run_wall0 = wall();
  double last_ckpt_wall = run_wall0;
  double last_progress_wall = -1e9;
  const auto progress = [&](Phase phase) {
    const SimulationState& s = sim->state();
    const double elapsed = wall() - run_wall0;
    const double rate = elapsed > 0 ? static_cast<double>(s.step - start_step) / elapsed : 0.0;
    Progress p = who;
    p.phase = phase;
    p.step = s.step;
    p.total_steps = total_steps;
    p.time = s.time;
    p.particle_steps_per_s = rate * n;
    p.eta_s = rate > 0 ? static_cast<double>(total_steps - s.step) / rate : Progress::kUnknown;
    p.samples = static_cast<int64_t>(s.observations.samples());
    p.updated = unix_time();
    write_progress(dir.path(), p);
  };
  const auto checkpoint = [&](const char* why) {
    const std::filesystem::path file = store.write(sim->state(), cost_now());
    last_ckpt_wall = wall();
    log.line(std::string("checkpoint ") + file.filename().string() + " (" + why + ", t = " +
             fmt("%.6g", sim->state().time) + " s)");
  };

  if (sim->state().step >= total_steps) {
    progress(Phase::done);
    log.line("already done at step " + std::to_string(sim->state().step));
    return 0;
  }
  RunLoopHooks hooks;
  hooks.next_event = [&](int64_t step) {
    int64_t next = snapshots->next_after(step);
    if (ckpt_steps > 0) next = std::min(next, (step / ckpt_steps + 1) * ckpt_steps);
    return next;
  };
  hooks.stop = [] { return g_signal != 0; };
  hooks.after = [&](bool) {
    const SimulationState& s = sim->state();
    if (snapshots->due(s.step)) snapshot();
    const bool on_interval = ckpt_steps > 0 && s.step % ckpt_steps == 0;
    const bool on_wall = o.checkpoint_wall > 0 && wall() - last_ckpt_wall >= o.checkpoint_wall;
    if ((on_interval || on_wall) && total_steps - s.step > near_end) checkpoint(on_interval ? "interval" : "wall clock");
    if (wall() - last_progress_wall >= 2.0) {
      progress(Phase::running);
      last_progress_wall = wall();
    }
  };
  // Up to the next step something is due at, in one call (faster with several threads), but at
  // most kMaxChunk steps, so that signals and wall-clock intervals are seen soon.
  if (!run_sampled(*sim, total_steps, sample_interval, kMaxChunk, hooks)) {
    const int sig = g_signal;
    checkpoint((std::string("interrupted: ") + signal_label(sig)).c_str());
    progress(Phase::interrupted);
    return 128 + sig;
  }
  checkpoint("final");
  progress(Phase::done);
  log.line("done: " + std::to_string(total_steps) + " steps in " + format_duration(wall()));
  return 0;
}

}  // namespace segwave
