#include "worker.h"

#include <unistd.h>

#include <chrono>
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

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path.string() + ": cannot read the run's parameter file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double unix_time() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string host_name() {
  char buf[256] = {};
  return gethostname(buf, sizeof buf - 1) == 0 ? std::string(buf) : std::string("?");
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

}  // namespace

int run_worker(const WorkerOptions& o) {
  if (!(o.duration > 0) || !std::isfinite(o.duration))
    throw std::invalid_argument("--duration = " + fmt("%g", o.duration) + ": must be > 0 [s]");
  if (o.checkpoint_interval < 0 || o.checkpoint_wall < 0)
    throw std::invalid_argument("checkpoint intervals must be >= 0 (0 = off)");
  if (o.keep < 1) throw std::invalid_argument("--keep = " + std::to_string(o.keep) + ": must be >= 1");
  if (!(o.snapshot_interval >= 0) || !std::isfinite(o.snapshot_interval))
    throw std::invalid_argument("--snapshot-interval = " + fmt("%g", o.snapshot_interval) +
                                ": must be >= 0 [s] (0 = off)");

  SimulationParams params = params_from_canonical_text(read_file(o.run_dir / kParamsFile));
  params.numerics.threads = o.threads;
  validate(params);
  const std::string hash = params_hash(params);
  // One worker per run at a time: a worker left over from a killed manager finishes its
  // checkpoint before a new one continues (the lock waits for it).
  const RunLock lock(o.run_dir);
  RunLog log(o.run_dir / kLogFile);
  CheckpointStore store(o.run_dir, o.keep);

  install_signal_handlers();

  const auto wall0 = std::chrono::steady_clock::now();
  const auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };

  std::vector<std::string> warnings;
  CheckpointInfo written_by;
  std::optional<SimulationState> resumed = store.load_newest(hash, warnings, &written_by);
  for (const auto& w : warnings) log.line("warning: " + w);
  if (resumed) check_same_build(hash, written_by, o.allow_version_change, log);
  std::optional<Simulation> sim;
  // Snapshot j at step llround(j * interval / dt), like the samples; each one refreshes the XDMF.
  // Written before a checkpoint of the same step, so a resumed run has every snapshot up to its step.
  int64_t next_snapshot = 0;
  const auto snapshot_step = [&](int64_t j) {
    return std::llround(static_cast<double>(j) * o.snapshot_interval / sim->constants().dt);
  };
  const auto snapshot = [&] {
    const std::filesystem::path file = write_snapshot(o.run_dir / kSnapshotDir, sim->state());
    std::vector<std::string> skipped;
    write_xdmf_series(o.run_dir / kSnapshotDir, &skipped);
    for (const auto& w : skipped) log.line("warning: " + w);
    log.line("snapshot " + file.filename().string() + " (t = " + fmt("%.6g", sim->state().time) + " s)");
    while (snapshot_step(next_snapshot) <= sim->state().step) ++next_snapshot;
  };
  if (resumed) {
    resumed->params.numerics.threads = o.threads;
    sim.emplace(std::move(*resumed));
    log.line("resumed from step " + std::to_string(sim->state().step) + " (t = " + fmt("%.6g", sim->state().time) +
             " s), engine " + engine_version() + " " + engine_git_commit() + ", pid " + std::to_string(getpid()));
  } else {
    log.line("new run " + hash + ", engine " + engine_version() + " " + engine_git_commit() + ", pid " +
             std::to_string(getpid()));
    sim.emplace(place_particles(params));
    const SettleReport rep = settle(*sim);
    log.line("settled " + std::to_string(sim->state().size()) + " particles in " + fmt("%.4g", rep.time) +
             " s simulated (" + std::to_string(rep.steps) + " steps)");
    record_sample(*sim);  // t = 0
    if (o.snapshot_interval > 0) snapshot();
    store.write(sim->state());
  }
  if (o.snapshot_interval > 0)
    while (snapshot_step(next_snapshot) <= sim->state().step) ++next_snapshot;
  for (const auto& w : sim->warnings()) log.line(w);

  const double dt = sim->constants().dt;
  const int64_t total_steps = std::llround(o.duration / dt);
  const int64_t ckpt_steps = o.checkpoint_interval > 0 ? std::max<int64_t>(1, std::llround(o.checkpoint_interval / dt)) : 0;
  const double sample_interval = params.observe.sample_interval;
  const auto sample_step = [&](std::size_t j) { return std::llround(static_cast<double>(j) * sample_interval / dt); };
  const double n = static_cast<double>(sim->state().size());

  Progress who;
  who.pid = getpid();
  who.host = host_name();
  if (const char* job = std::getenv("SLURM_ARRAY_JOB_ID"))
    if (const char* task = std::getenv("SLURM_ARRAY_TASK_ID")) who.slurm_task = std::string(job) + "_" + task;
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
    p.duration = o.duration;
    p.particle_steps_per_s = rate * n;
    p.eta_s = rate > 0 ? static_cast<double>(total_steps - s.step) / rate : Progress::kUnknown;
    p.samples = static_cast<int64_t>(s.observations.samples());
    p.updated = unix_time();
    write_progress(o.run_dir, p);
  };
  const auto checkpoint = [&](const char* why) {
    const std::filesystem::path file = store.write(sim->state());
    last_ckpt_wall = wall();
    log.line(std::string("checkpoint ") + file.filename().string() + " (" + why + ", t = " +
             fmt("%.6g", sim->state().time) + " s)");
  };

  if (sim->state().step >= total_steps) {
    progress(Phase::done);
    log.line("already done at step " + std::to_string(sim->state().step));
    return 0;
  }
  while (sim->state().step < total_steps) {
    if (g_signal != 0) {
      const int sig = g_signal;
      checkpoint((std::string("interrupted: ") + signal_label(sig)).c_str());
      progress(Phase::interrupted);
      return 128 + sig;
    }
    // Up to the next step something is due at, in one call (faster with several threads),
    // but at most kMaxChunk steps, so that signals and wall-clock intervals are seen soon.
    int64_t until = std::min(total_steps, sim->state().step + kMaxChunk);
    const int64_t next_sample = static_cast<int64_t>(sample_step(sim->state().observations.samples()));
    if (next_sample > sim->state().step) until = std::min(until, next_sample);
    if (o.snapshot_interval > 0) until = std::min(until, std::max<int64_t>(sim->state().step + 1, snapshot_step(next_snapshot)));
    if (ckpt_steps > 0) until = std::min(until, (sim->state().step / ckpt_steps + 1) * ckpt_steps);
    sim->run(until - sim->state().step);
    const SimulationState& s = sim->state();
    if (s.step == sample_step(s.observations.samples())) record_sample(*sim);
    if (o.snapshot_interval > 0 && s.step == snapshot_step(next_snapshot)) snapshot();
    const bool on_interval = ckpt_steps > 0 && s.step % ckpt_steps == 0;
    const bool on_wall = o.checkpoint_wall > 0 && wall() - last_ckpt_wall >= o.checkpoint_wall;
    if ((on_interval || on_wall) && s.step < total_steps) checkpoint(on_interval ? "interval" : "wall clock");
    if (wall() - last_progress_wall >= 2.0) {
      progress(Phase::running);
      last_progress_wall = wall();
    }
  }
  checkpoint("final");
  progress(Phase::done);
  log.line("done: " + std::to_string(total_steps) + " steps in " + format_duration(wall()));
  return 0;
}

}  // namespace segwave
