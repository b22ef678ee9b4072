#include "worker.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "checkpoint.h"
#include "cli_util.h"
#include "observations.h"
#include "run_dir.h"
#include "scene.h"
#include "simulation.h"
#include "snapshot.h"
#include "version.h"

namespace segwave {

namespace {

volatile std::sig_atomic_t g_signal = 0;

// The most steps the run loop hands to the engine at once (about 0.2 s of the paper scene on
// two cores): a signal is answered, and a wall-clock checkpoint written, that much later at most.
constexpr int64_t kMaxChunk = 512;

// First SIGINT / SIGTERM: remember it, the run loop checkpoints and returns. A second one
// ends the process at once: checkpoints are written atomically, so nothing is damaged.
extern "C" void on_signal(int sig) {
  if (g_signal != 0) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  g_signal = sig;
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

// Small text file replaced atomically (temporary + rename), so readers never see half of it.
void write_progress(const std::filesystem::path& path, const std::string& text) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << text;
  }
  std::filesystem::rename(tmp, path);
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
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

  g_signal = 0;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  const auto wall0 = std::chrono::steady_clock::now();
  const auto wall = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };

  std::vector<std::string> warnings;
  CheckpointInfo written_by;
  std::optional<SimulationState> resumed = store.load_newest(hash, warnings, &written_by);
  for (const auto& w : warnings) log.line("warning: " + w);
  if (resumed && written_by.engine_version != engine_version()) {
    const std::string msg = "run " + hash + " was checkpointed by segwave " + written_by.engine_version + " (" +
                            written_by.git_commit + "), this is segwave " + engine_version() + " (" +
                            engine_git_commit() + ")";
    if (!o.allow_version_change)
      throw std::invalid_argument(msg + ": resuming under another engine version is refused "
                                  "(--allow-version-change to resume anyway; results may then differ in the last bits)");
    log.line("warning: " + msg + "; resuming anyway (--allow-version-change)");
  }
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

  const int64_t start_step = sim->state().step;
  const double run_wall0 = wall();
  double last_ckpt_wall = run_wall0;
  double last_progress_wall = -1e9;
  const auto progress = [&](const char* status) {
    const SimulationState& s = sim->state();
    const double elapsed = wall() - run_wall0;
    const double rate = elapsed > 0 ? static_cast<double>(s.step - start_step) / elapsed : 0.0;
    std::ostringstream p;
    p << "status = " << status << "\nstep = " << s.step << "\ntotal_steps = " << total_steps << "\ntime = "
      << fmt("%.9g", s.time) << "\nduration = " << fmt("%.9g", o.duration) << "\nparticle_steps_per_s = "
      << fmt("%.4g", rate * n) << "\neta_s = "
      << fmt("%.1f", rate > 0 ? static_cast<double>(total_steps - s.step) / rate : -1.0) << "\nsamples = "
      << s.observations.samples() << "\n";
    write_progress(o.run_dir / kProgressFile, p.str());
  };
  const auto checkpoint = [&](const char* why) {
    const std::filesystem::path file = store.write(sim->state());
    last_ckpt_wall = wall();
    log.line(std::string("checkpoint ") + file.filename().string() + " (" + why + ", t = " +
             fmt("%.6g", sim->state().time) + " s)");
  };

  if (sim->state().step >= total_steps) {
    progress("done");
    log.line("already done at step " + std::to_string(sim->state().step));
    return 0;
  }
  while (sim->state().step < total_steps) {
    if (g_signal != 0) {
      const int sig = g_signal;
      checkpoint(sig == SIGINT ? "interrupted: SIGINT" : "interrupted: SIGTERM");
      progress("interrupted");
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
      progress("running");
      last_progress_wall = wall();
    }
  }
  checkpoint("final");
  progress("done");
  log.line("done: " + std::to_string(total_steps) + " steps in " + format_duration(wall()));
  return 0;
}

}  // namespace segwave
