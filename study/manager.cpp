#include "manager.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "catalogue.h"
#include "cli_util.h"
#include "executor.h"
#include "plan.h"
#include "progress.h"
#include "run_dir.h"
#include "slurm.h"
#include "study_lock.h"
#include "sweep.h"

namespace segwave {

namespace fs = std::filesystem;

namespace {

volatile std::sig_atomic_t g_signal = 0;      // the first stop signal (0 = none)
volatile std::sig_atomic_t g_interrupts = 0;  // SIGINTs received
volatile std::sig_atomic_t g_quit = 0;        // SIGQUIT received

// SIGTERM, any number of times, and a first SIGINT: every worker checkpoints and stops. A second
// SIGINT or a SIGQUIT: the workers are killed at once (what they did since their last checkpoint
// is lost; nothing is damaged).
extern "C" void on_manager_signal(int sig) {
  if (sig == SIGQUIT) g_quit = 1;
  if (sig == SIGINT) g_interrupts = g_interrupts + 1;
  if (g_signal == 0) g_signal = sig;
}

void install_manager_signals() {
  g_signal = 0;
  g_interrupts = 0;
  g_quit = 0;
  struct sigaction sa {};
  sa.sa_handler = on_manager_signal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGQUIT}) sigaction(sig, &sa, nullptr);
  // Whoever started us may have ignored SIGCHLD (then finished workers are reaped by the kernel
  // and waitpid never reports them) or blocked the stop signals: undo both.
  signal(SIGCHLD, SIG_DFL);
  sigset_t unblock;
  sigemptyset(&unblock);
  for (int sig : {SIGINT, SIGTERM, SIGQUIT, SIGCHLD}) sigaddset(&unblock, sig);
  sigprocmask(SIG_UNBLOCK, &unblock, nullptr);
}

bool force_stop() { return g_quit != 0 || g_interrupts >= 2; }

const char* status_name(RunStatus s) { return db::run_status_name(s); }

// One line of the live display for a run whose worker is active, from its progress.txt.
std::string progress_line(const RunSpec& run, double duration, const fs::path& run_dir) {
  std::string why;
  const std::optional<Progress> p = read_progress(run_dir, &why);
  char head[96], line[256];
  std::snprintf(head, sizeof head, "  ratio %-6g replica %d  ", run.density_ratio, run.replica);
  if (!p) return head + (why.empty() ? std::string("starting") : "progress unreadable (" + why + ")") + "\n";
  if (p->phase == Phase::placing) return head + std::string("placing the particles\n");
  if (p->phase == Phase::settling) {
    std::snprintf(line, sizeof line, "settling: %.3f s simulated, criterion %.3g (settled below %.3g)\n",
                  p->settle_time, p->settle_value, p->settle_threshold);
    return head + std::string(line);
  }
  const std::string speed = std::isfinite(p->particle_steps_per_s) ? format_g(p->particle_steps_per_s, 4) : "?";
  std::snprintf(line, sizeof line, "t = %8.3f / %g s  %s particle-steps/s  ETA %s\n", p->time, duration, speed.c_str(),
                std::isfinite(p->eta_s) ? format_duration(p->eta_s).c_str() : "?");
  return head + std::string(line);
}

// Why a run failed: what the worker's current attempt said, else what the run directory
// recorded, else how the worker ended.
std::string failure_reason(const WorkerEnd& end, const fs::path& run_dir) {
  if (!end.reason.empty()) return end.detail.empty() ? end.reason : end.reason + " (" + end.detail + ")";
  std::error_code ec;
  if (fs::exists(RunDir(run_dir).failed(), ec)) {
    try {
      const std::string text = trim_end(read_text_file(RunDir(run_dir).failed()));
      if (!text.empty()) return text;
    } catch (const std::exception&) {
    }
  }
  std::string why;
  if (end.how == WorkerEnd::How::signalled)
    why = "worker killed by signal " + std::to_string(end.code) + " (" + signal_name(end.code) + ")";
  else if (end.how == WorkerEnd::How::exited)
    why = "worker exited with code " + std::to_string(end.code);
  else
    why = "worker ended without an exit status";
  return end.detail.empty() ? why : why + " (" + end.detail + ")";
}

}  // namespace

int run_study(const ManagerOptions& o) {
  const Sweep sweep = load_sweep(o.sweep_file);
  const int jobs = o.jobs > 0 ? o.jobs : sweep.jobs;
  const int threads = o.threads > 0 ? o.threads : sweep.threads;
  if (jobs < 1) throw std::invalid_argument("--jobs = " + std::to_string(jobs) + ": must be >= 1");
  if (threads < 1) throw std::invalid_argument("--threads = " + std::to_string(threads) + ": must be >= 1");
  if (!(o.stop_timeout >= 0) || !std::isfinite(o.stop_timeout))
    throw std::invalid_argument("--stop-timeout = " + format_g(o.stop_timeout, 6) + ": must be >= 0 [s] (0 = none)");
  if (!(o.widen_min_seconds >= 0) || std::isnan(o.widen_min_seconds))
    throw std::invalid_argument("--widen-min = " + format_g(o.widen_min_seconds, 6) +
                                ": must be >= 0 [s] (inf = never widen)");
  const bool slurm = o.executor == "slurm";
  if (!slurm && o.executor != "local")
    throw std::invalid_argument("--executor = \"" + o.executor + "\": allowed: local, slurm");
  SlurmOptions slurm_options = o.slurm;
  slurm_options.jobs = jobs;
  slurm_options.threads = threads;
  if (slurm) check_slurm(slurm_options);  // before anything is touched

  // The host, then the lock: a manager on another host of a shared file system, or a second
  // manager, is refused before it touches the database (opening it could create it, migrate it,
  // or reset the write-ahead log of the one that runs).
  Catalogue::prepare_output(sweep);
  std::fputs(check_study_host(sweep.output_dir, /*writes=*/true, o.take_over).c_str(), stderr);
  StudyLock lock(sweep.output_dir);
  if (!slurm)
    if (const std::vector<std::string> queued = slurm_queued_tasks(sweep); !queued.empty())
      throw std::invalid_argument("this study has " + std::to_string(queued.size()) + " task(s) in the Slurm queue (" +
                                  queued.front() + (queued.size() > 1 ? ", ..." : "") +
                                  "); running it here too would compute those runs twice: wait for them "
                                  "(`study run --executor slurm --wait`), or `scancel` them first");
  Catalogue cat(sweep, /*create=*/true);
  cat.record_study();
  install_manager_signals();

  const std::size_t n_runs = sweep.runs.size();
  std::vector<RunStatus> status(n_runs, RunStatus::pending);
  std::vector<int> retries(n_runs, 0);
  std::vector<bool> started(n_runs, false);
  std::vector<std::pair<std::size_t, JobSpec>> todo;
  for (std::size_t k = 0; k < n_runs; ++k) {
    const fs::path dir = cat.run_dir(k);
    prepare_run_dir(dir, sweep.runs[k].params);
    const Ingested st = cat.ingest(k);  // the run directory is the truth
    if (st.done) {
      status[k] = RunStatus::done;
      continue;
    }
    // A failed run is tried again by a new `study run` (the failure may have been external).
    if (!st.failure.empty()) std::filesystem::remove(dir / kFailedFile);
    todo.emplace_back(k, job_of(sweep, k, threads, o.allow_version_change));
  }
  // Breadth first over the replicas: replica 0 of every grid point before any replica 1, so that
  // a study stopped early has a value at every point (a replica added later, [sweep]
  // more_replicas, waits for the points that have none); the sweep's order within a replica.
  std::stable_sort(todo.begin(), todo.end(),
                   [&](const auto& a, const auto& b) { return sweep.runs[a.first].replica < sweep.runs[b.first].replica; });

  // What it will cost, before it starts.
  const Plan plan = make_plan(sweep, threads, jobs, &cat);
  std::fputs(format_plan_summary(sweep, plan).c_str(), stdout);
  double longest = 0;
  for (const RunEstimate& e : plan.runs) longest = std::max(longest, e.wall_s);

  std::unique_ptr<Executor> executor =
      slurm ? make_slurm_executor(sweep, slurm_options, longest) : make_local_executor(jobs);
  executor->submit(todo);
  if (slurm && !o.wait) return 0;  // the tasks run on; `study status` follows them

  const bool tty = isatty(STDOUT_FILENO);
  const auto t0 = std::chrono::steady_clock::now();
  const auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  double last_report = -1e9, last_ingest = 0, last_db_check = 0, stop_requested_at = -1;
  int shown_lines = 0, outside_stops = 0;

  const auto report = [&](bool force) {
    const double now = elapsed();
    if (!force && now - last_report < (tty ? 1.0 : 30.0)) return;
    last_report = now;
    int counts[5] = {};
    for (RunStatus s : status) ++counts[static_cast<int>(s)];
    std::ostringstream out;
    out << "study " << sweep.name << ": " << counts[static_cast<int>(RunStatus::done)] << " done, "
        << counts[static_cast<int>(RunStatus::running)] << " running, "
        << counts[static_cast<int>(RunStatus::pending)] + counts[static_cast<int>(RunStatus::interrupted)]
        << " pending, " << counts[static_cast<int>(RunStatus::failed)] << " failed  (" << format_duration(now) << ")\n";
    for (std::size_t k : executor->running()) out << progress_line(sweep.runs[k], sweep.run.duration, cat.run_dir(k));
    const std::string text = out.str();
    if (tty) {
      for (int k = 0; k < shown_lines; ++k) std::fputs("\x1b[1A\x1b[2K", stdout);
      shown_lines = static_cast<int>(std::count(text.begin(), text.end(), '\n'));
    }
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
  };
  const auto event = [&](const std::string& what) {
    if (tty) {
      for (int k = 0; k < shown_lines; ++k) std::fputs("\x1b[1A\x1b[2K", stdout);
      shown_lines = 0;
    }
    std::printf("%s\n", what.c_str());
    std::fflush(stdout);
    last_report = -1e9;
  };
  const auto describe = [&](std::size_t k) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "run %s (ratio %g, replica %d)", sweep.runs[k].key.c_str(),
                  sweep.runs[k].density_ratio, sweep.runs[k].replica);
    return std::string(buf);
  };
  const auto stopping = [&] { return g_signal != 0; };
  const auto timed_out = [&] {
    return stopping() && o.stop_timeout > 0 && elapsed() - stop_requested_at > o.stop_timeout;
  };
  // The threads each run's worker was started with, and the run being restarted on more
  // (widened_to > 0): see "The tail" below.
  std::vector<int> run_threads(n_runs, threads), widened_to(n_runs, 0);
  const auto resume = [&](std::size_t k) {
    ++retries[k];
    executor->submit({{k, job_of(sweep, k, run_threads[k], o.allow_version_change)}}, /*first=*/true);
  };
  bool watching_stopped = false;

  while (true) {
    // Signals: a stop asks every worker to checkpoint and stop, once; a forced stop (a second
    // SIGINT, SIGQUIT, or --stop-timeout passed) kills them. Slurm tasks are not ours to stop:
    // the manager only stops watching them.
    if (stopping() && stop_requested_at < 0) stop_requested_at = elapsed();
    if (stopping() && slurm) {
      watching_stopped = true;
      break;
    }
    if (stopping()) executor->stop(force_stop() || timed_out());

    for (const ExecutorEvent& e : executor->poll()) {
      const std::size_t k = e.run;
      if (e.kind == ExecutorEvent::Kind::started) {
        if (started[k]) continue;
        started[k] = true;
        status[k] = RunStatus::running;
        cat.set_status(k, RunStatus::running, "");
        event("started " + describe(k));
        continue;
      }
      const Ingested rs = cat.ingest(k);
      const WorkerEnd& end = e.end;
      const int widen = widened_to[k];  // asked to checkpoint for more threads; whatever the end, asked no more
      widened_to[k] = 0;
      // A worker that answered a stop signal exits 128 + that signal after its checkpoint.
      const bool answered_stop = end.how == WorkerEnd::How::exited &&
                                 (end.code == 128 + SIGTERM || end.code == 128 + SIGINT || end.code == 128 + SIGUSR1);
      const bool died = end.how != WorkerEnd::How::exited;
      if (rs.done && (end.how != WorkerEnd::How::exited || end.code == 0)) {
        status[k] = RunStatus::done;
        cat.set_status(k, RunStatus::done, "");
        event("done " + describe(k));
      } else if (stopping()) {
        status[k] = RunStatus::interrupted;
        cat.set_status(k, RunStatus::interrupted, "");
      } else if (widen > 0 && answered_stop) {
        // Checkpointed at the manager's request: on with more threads, from that checkpoint.
        run_threads[k] = widen;
        executor->submit({{k, job_of(sweep, k, run_threads[k], o.allow_version_change)}}, /*first=*/true);
        event("resuming " + describe(k) + " on " + std::to_string(run_threads[k]) + " threads");
      } else if (answered_stop) {
        // Stopped by a signal the manager did not send (an administrator, the OOM guard, a
        // service manager, Slurm): it checkpointed; the next `study run` continues it.
        ++outside_stops;
        status[k] = RunStatus::interrupted;
        cat.set_status(k, RunStatus::interrupted, "");
        event("worker of " + describe(k) + " was stopped from outside (" + signal_name(end.code - 128) +
              ") and checkpointed: interrupted; `study run` again continues it");
      } else if (died && executor->manager_restarts_dead_workers() && retries[k] < o.max_retries) {
        // Died without an answer (killed, crashed, status lost): resume it from its newest
        // checkpoint.
        if (end.how == WorkerEnd::How::signalled)
          event("worker of " + describe(k) + " died (signal " + std::to_string(end.code) + "); resuming it (" +
                std::to_string(retries[k] + 1) + "/" + std::to_string(o.max_retries) + ")");
        else
          event("worker of " + describe(k) + " ended without an exit status (reaped elsewhere); resuming it (" +
                std::to_string(retries[k] + 1) + "/" + std::to_string(o.max_retries) + ")");
        resume(k);
      } else if (died && !executor->manager_restarts_dead_workers() && rs.failure.empty() &&
                 end.how == WorkerEnd::How::unknown) {
        // A Slurm task that ended without a failure recorded (cancelled, timed out, preempted):
        // it checkpointed or its node died; the next `study run` continues it.
        ++outside_stops;
        status[k] = RunStatus::interrupted;
        cat.set_status(k, RunStatus::interrupted, "");
        event("task of " + describe(k) + " ended unfinished" + (end.detail.empty() ? "" : " (" + end.detail + ")") +
              ": interrupted; `study run` again continues it");
      } else {
        const std::string why = failure_reason(end, cat.run_dir(k));
        status[k] = RunStatus::failed;
        write_file_atomic(cat.run_dir(k) / kFailedFile, why + "\n");
        cat.set_status(k, RunStatus::failed, why);
        event("FAILED " + describe(k) + ": " + why);
      }
    }
    if (executor->active() == 0) break;
    // The tail: nothing is queued and fewer runs than --jobs are left, so threads of the budget
    // (--jobs x --threads) idle. The run with the longest way to go is asked to checkpoint and
    // is resumed on them (the bits never depend on the thread count); once at a time, only for a
    // run past settling with more than --widen-min seconds to go.
    if (!slurm && !stopping() && std::none_of(widened_to.begin(), widened_to.end(), [](int t) { return t > 0; })) {
      const std::vector<std::size_t> now = executor->running();
      int used = 0;
      for (std::size_t k : now) used += run_threads[k];
      const int spare = jobs * threads - used;
      if (spare > 0 && !now.empty() && executor->active() == now.size()) {
        std::size_t best = n_runs;
        double best_eta = o.widen_min_seconds;
        for (std::size_t k : now) {
          const std::optional<Progress> p = read_progress(cat.run_dir(k));
          if (p && p->phase == Phase::running && std::isfinite(p->eta_s) && p->eta_s > best_eta) {
            best = k;
            best_eta = p->eta_s;
          }
        }
        if (best < n_runs && executor->checkpoint_and_stop(best)) {
          widened_to[best] = run_threads[best] + spare;
          event("widening " + describe(best) + ": " + std::to_string(spare) + " idle thread(s) and about " +
                format_duration(best_eta) + " to go; it checkpoints and resumes on " +
                std::to_string(widened_to[best]) + " threads (the same results)");
        }
      }
    }
    // The database under us deleted or replaced: it is a catalogue of the run directories, so
    // open the file now there (or a new one) and ingest everything again.
    if (elapsed() - last_db_check > 1.0) {
      last_db_check = elapsed();
      if (cat.file_replaced()) {
        cat.reopen();
        for (std::size_t k = 0; k < n_runs; ++k)
          if (status[k] != RunStatus::pending) cat.set_status(k, status[k], "");
        event("warning: " + (sweep.output_dir / "results.sqlite").string() +
              " was deleted or replaced while this manager ran; rebuilt it from the run directories");
      }
    }
    // Keep the catalogue current (progress, q(t, z) so far) for `study status` and queries.
    if (elapsed() - last_ingest > 5.0) {
      for (std::size_t k : executor->running()) cat.ingest(k);
      last_ingest = elapsed();
    }
    report(false);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }

  if (watching_stopped) {
    report(true);
    std::printf("stopped watching: the Slurm tasks keep running; `study status %s` follows them, "
                "`study run %s --executor slurm --wait` watches again.\n",
                o.sweep_file.c_str(), o.sweep_file.c_str());
    return 128 + g_signal;
  }
  // Mark what never started as interrupted (or pending) for the record.
  for (std::size_t k = 0; k < n_runs; ++k)
    if (status[k] == RunStatus::pending || status[k] == RunStatus::running) {
      status[k] = RunStatus::interrupted;
      cat.set_status(k, stopping() ? RunStatus::interrupted : RunStatus::pending, "");
    }
  report(true);
  if (g_signal != 0) {
    if (force_stop() || timed_out())
      std::printf("stopped: workers killed (%s); each run continues from its last checkpoint: `study run %s`.\n",
                  force_stop() ? (g_quit ? "SIGQUIT" : "second SIGINT") : "--stop-timeout", o.sweep_file.c_str());
    else
      std::printf("interrupted: every worker checkpointed; `study run %s` continues.\n", o.sweep_file.c_str());
    return 128 + g_signal;
  }
  int failed = 0;
  for (RunStatus s : status) failed += s == RunStatus::failed;
  if (failed > 0 || outside_stops > 0) {
    if (failed > 0) std::printf("%d run(s) failed; see `study status %s`.\n", failed, o.sweep_file.c_str());
    if (outside_stops > 0)
      std::printf("%d run(s) stopped from outside; `study run %s` continues them.\n", outside_stops,
                  o.sweep_file.c_str());
    return 1;
  }
  std::printf("all %zu runs done: `study query fig2 %s`\n", n_runs, o.sweep_file.c_str());
  return 0;
}

namespace {

// What a run directory says right now: its status, with a worker alive if one holds its lock
// (or, for a worker on another host, wrote its progress within the last minute).
struct LiveRun {
  RunStatus status = RunStatus::pending;
  std::string shown;  // the status word shown: also "placing" and "settling"
  double progress = 0, time = 0;
  std::string error, progress_error;
};

LiveRun live_run(const Sweep& sweep, std::size_t k, const fs::path& dir, const std::string& host) {
  LiveRun v;
  const RunDirStatus st = inspect_run_dir(dir, sweep.runs[k].params, sweep.run.duration);
  const std::optional<Progress> p = read_progress(dir, &v.progress_error);
  const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const bool active_phase = p && (p->phase == Phase::placing || p->phase == Phase::settling || p->phase == Phase::running);
  const bool remote_alive = active_phase && p->host != host && std::isfinite(p->updated) && now - p->updated < 60;
  const bool alive = RunLock::held(dir) || remote_alive;
  if (st.newest && st.total_steps > 0) {
    v.progress = static_cast<double>(st.newest->step) / static_cast<double>(st.total_steps);
    v.time = st.newest->time;
  }
  if (st.done) {
    v.status = RunStatus::done;
  } else if (alive) {
    v.status = RunStatus::running;
    if (p && p->phase == Phase::running && p->total_steps > 0) {
      v.progress = static_cast<double>(p->step) / static_cast<double>(p->total_steps);
      v.time = p->time;
    }
  } else if (!st.failure.empty()) {
    v.status = RunStatus::failed;
    v.error = trim_end(st.failure);
  } else if (st.newest) {
    v.status = RunStatus::interrupted;
  }
  v.shown = status_name(v.status);
  if (alive && p && (p->phase == Phase::placing || p->phase == Phase::settling)) {
    v.shown = phase_name(p->phase);
    if (p->phase == Phase::settling && std::isfinite(p->settle_time)) v.time = p->settle_time;
  }
  return v;
}

}  // namespace

int study_status(const fs::path& sweep_file, bool take_over) {
  const Sweep sweep = load_sweep(sweep_file);
  std::fputs(check_study_host(sweep.output_dir, /*writes=*/true, take_over).c_str(), stderr);
  const fs::path db_file = sweep.output_dir / "results.sqlite";
  std::error_code ec;
  // Ingest what the run directories say (workers never write the database) unless another
  // `study` process holds the study: a running manager ingests by itself.
  // (A study that cannot be written here, e.g. results read from a read-only copy, is shown
  // without ingesting.)
  std::optional<StudyLock> lock;
  if (fs::exists(db_file, ec) && ::access(sweep.output_dir.c_str(), W_OK) == 0 && ::access(db_file.c_str(), W_OK) == 0) {
    try {
      lock.emplace(sweep.output_dir);
    } catch (const std::invalid_argument&) {
    }
  }
  Catalogue cat(sweep, /*create=*/false);  // "no results yet" when there is no database
  std::optional<Catalogue> writer;
  if (lock) writer.emplace(sweep, /*create=*/true);
  const std::string host = host_name();
  const SlurmView slurm = slurm_view(sweep);
  std::vector<LiveRun> live;
  for (std::size_t k = 0; k < sweep.runs.size(); ++k) {
    live.push_back(live_run(sweep, k, cat.run_dir(k), host));
    if (writer) writer->set_status(k, live.back().status, live.back().error);
  }
  writer.reset();
  std::printf("%-16s %7s %7s %-11s %9s %12s %10s%s\n", "run", "ratio", "replica", "status", "progress", "t [s]", "q_inf",
              slurm.submitted ? "  slurm" : "");
  for (std::size_t k = 0; k < sweep.runs.size(); ++k) {
    const LiveRun& v = live[k];
    const RunView db = cat.view(k);
    char q[32] = "-";
    if (std::isfinite(db.q_inf)) std::snprintf(q, sizeof q, "%.4f", db.q_inf);
    std::string slurm_column;
    if (slurm.submitted) {
      const auto it = slurm.by_key.find(sweep.runs[k].key);
      slurm_column = it == slurm.by_key.end()
                         ? "  -"
                         : "  " + it->second.task + " " + it->second.state +
                               (it->second.detail.empty() ? "" : " (" + it->second.detail + ")");
    }
    std::printf("%-16s %7g %7d %-11s %8.1f%% %12.4g %10s%s\n", sweep.runs[k].key.c_str(), sweep.runs[k].density_ratio,
                sweep.runs[k].replica, v.shown.c_str(), 100.0 * v.progress, v.time, q, slurm_column.c_str());
    const std::string error = !v.error.empty() ? v.error : db.status == RunStatus::failed ? db.error : "";
    if (v.status == RunStatus::failed && !error.empty()) std::printf("    error: %s\n", error.c_str());
    if (v.status == RunStatus::failed) {
      std::string logs = RunDir(cat.run_dir(k)).worker_log().string();
      if (const auto it = slurm.by_key.find(sweep.runs[k].key); it != slurm.by_key.end()) logs += ", " + it->second.log;
      std::printf("    logs: %s\n", logs.c_str());
    }
    if (!v.progress_error.empty()) std::printf("    progress unreadable: %s\n", v.progress_error.c_str());
  }
  if (slurm.submitted) {
    if (!slurm.unavailable.empty()) std::printf("slurm: %s\n", slurm.unavailable.c_str());
    if (!slurm.sacct_lines.empty()) {
      std::printf("sacct:\n");
      for (const std::string& line : slurm.sacct_lines) std::printf("  %s\n", line.c_str());
    }
  }
  return 0;
}
int study_reindex(const fs::path& sweep_file, bool take_over) {
  const Sweep sweep = load_sweep(sweep_file);
  std::fputs(check_study_host(sweep.output_dir, /*writes=*/true, take_over).c_str(), stderr);
  StudyLock lock(sweep.output_dir);
  const Catalogue::Rebuilt done = Catalogue::rebuild(sweep);
  for (const std::string& w : done.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  std::printf("rebuilt %s from %zu run directories%s\n", (sweep.output_dir / "results.sqlite").c_str(),
              sweep.runs.size(), done.replaced.empty() ? "" : ("; replaced " + done.replaced).c_str());
  if (!done.warnings.empty())
    std::printf("%zu damaged checkpoint(s) skipped (named above): each run is read from its newest intact checkpoint, and one with none left starts again\n",
                done.warnings.size());
  return 0;
}

int study_query(const fs::path& sweep_file, const std::string& what, double ratio, const std::string& format,
                bool take_over) {
  const Sweep sweep = load_sweep(sweep_file);
  std::fputs(check_study_host(sweep.output_dir, /*writes=*/false, take_over).c_str(), stderr);
  Catalogue cat(sweep, /*create=*/false);
  std::fputs(cat.query(what, ratio, format).c_str(), stdout);
  return 0;
}

}  // namespace segwave
