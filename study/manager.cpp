#include "manager.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "catalogue.h"
#include "progress.h"
#include "cli_util.h"
#include "run_dir.h"
#include "sweep.h"
#include "version.h"
#include "worker.h"

extern char** environ;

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

const char* signal_name(int sig) {
  switch (sig) {
    case SIGINT: return "SIGINT";
    case SIGTERM: return "SIGTERM";
    case SIGKILL: return "SIGKILL";
    case SIGQUIT: return "SIGQUIT";
    case SIGUSR1: return "SIGUSR1";
    case SIGSEGV: return "SIGSEGV";
    case SIGABRT: return "SIGABRT";
    case SIGBUS: return "SIGBUS";
    case SIGFPE: return "SIGFPE";
  }
  return "signal";
}

// One manager per study: an flock on <output>/study.lock. The kernel drops it when the holder
// dies, so it can never go stale; the pid inside is only for the message.
class StudyLock {
 public:
  explicit StudyLock(const fs::path& output) : path_(output / "study.lock") {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);  // workers must not inherit it
    if (fd_ < 0) throw std::invalid_argument(path_.string() + ": cannot create the study lock");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      char buf[32] = {};
      const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
      ::close(fd_);
      throw std::invalid_argument(path_.string() + ": another `study` process" +
                                  (n > 0 ? " (pid " + std::string(buf, static_cast<std::size_t>(n)) + ")" : "") +
                                  " is working on this study; wait for it or stop it first");
    }
    const std::string pid = std::to_string(getpid());
    if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
    }
  }
  ~StudyLock() { ::close(fd_); }
  StudyLock(const StudyLock&) = delete;
  StudyLock& operator=(const StudyLock&) = delete;

 private:
  fs::path path_;
  int fd_ = -1;
};

// The executable this manager runs, opened once at start: workers are started from this open
// file (fexecve), so that a rebuild that replaces the file at its path while the study runs
// cannot make later workers another build. (A path read from /proc/self/exe at start names the
// new file after a replace; the open descriptor keeps the old one.)
class SelfExecutable {
 public:
  SelfExecutable() {
    std::error_code ec;
    const fs::path p = fs::read_symlink("/proc/self/exe", ec);
    path_ = ec ? std::string("study") : p.string();
    fd_ = ::open("/proc/self/exe", O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw std::runtime_error("cannot open the study executable (/proc/self/exe): " + std::string(std::strerror(errno)));
  }
  ~SelfExecutable() { ::close(fd_); }
  SelfExecutable(const SelfExecutable&) = delete;
  SelfExecutable& operator=(const SelfExecutable&) = delete;
  int fd() const { return fd_; }
  const std::string& path() const { return path_; }  // for argv[0] and messages only

 private:
  int fd_ = -1;
  std::string path_;
};

struct Worker {
  pid_t pid = -1;
  std::size_t run = 0;      // index into the sweep's runs
  bool stop_sent = false;
  uintmax_t log_offset = 0; // size of worker.log when this attempt started
};

uintmax_t file_size_or_zero(const fs::path& p) {
  std::error_code ec;
  const uintmax_t n = fs::file_size(p, ec);
  return ec ? 0 : n;
}

pid_t spawn_worker(const SelfExecutable& exe, const fs::path& run_dir, const Sweep& sweep, int threads,
                   bool allow_version_change) {
  std::vector<std::string> args = {exe.path(),
                                   "worker",
                                   run_dir.string(),
                                   "--duration",
                                   format_double(sweep.run.duration),
                                   "--checkpoint-interval",
                                   format_double(sweep.run.checkpoint_interval),
                                   "--checkpoint-wall",
                                   format_double(sweep.run.checkpoint_wall),
                                   "--keep",
                                   std::to_string(sweep.run.keep),
                                   "--threads",
                                   std::to_string(threads)};
  if (allow_version_change) args.push_back("--allow-version-change");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log = (run_dir / kWorkerLogFile).string();
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    // Own process group: a Ctrl-C at the terminal reaches the manager only, which then asks
    // each worker to checkpoint (a second signal straight to a worker would end it at once).
    setpgid(0, 0);
    // If the manager dies (even by SIGKILL), the worker checkpoints and stops, so that a new
    // manager never finds an orphan still working on the run.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() == 1) _exit(1);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      ::close(fd);
    }
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    fexecve(exe.fd(), argv.data(), environ);
    _exit(127);
  }
  return pid;
}

// Why the current attempt of a worker failed: the last error line the worker printed into
// worker.log since `offset` (the log is appended across attempts; an older error is not this
// one's), else how it ended.
std::string failure_reason(const fs::path& log, uintmax_t offset, int status) {
  std::string text;
  {
    std::ifstream in(log, std::ios::binary);
    const uintmax_t size = file_size_or_zero(log);
    constexpr uintmax_t kTail = 64 * 1024;
    const uintmax_t from = std::max(offset, size > kTail ? size - kTail : 0);
    if (in && size > from) {
      in.seekg(static_cast<std::streamoff>(from));
      text.resize(static_cast<std::size_t>(size - from));
      in.read(text.data(), static_cast<std::streamsize>(text.size()));
      text.resize(static_cast<std::size_t>(in.gcount()));
    }
  }
  std::string last, last_error;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (line.empty()) continue;
    last = line;
    if (line.rfind("study worker: ", 0) == 0) last_error = line;
  }
  if (!last_error.empty()) return last_error;
  if (!last.empty()) return last;
  if (WIFSIGNALED(status))
    return "worker killed by signal " + std::to_string(WTERMSIG(status)) + " (" + signal_name(WTERMSIG(status)) + ")";
  return "worker exited with code " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1);
}

std::string sig_digits(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

const char* status_name(RunStatus s) { return db::run_status_name(s); }

}  // namespace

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
  const std::string speed = std::isfinite(p->particle_steps_per_s) ? sig_digits(p->particle_steps_per_s, 4) : "?";
  std::snprintf(line, sizeof line, "t = %8.3f / %g s  %s particle-steps/s  ETA %s\n", p->time, duration, speed.c_str(),
                std::isfinite(p->eta_s) ? format_duration(p->eta_s).c_str() : "?");
  return head + std::string(line);
}

int run_study(const ManagerOptions& o) {
  const Sweep sweep = load_sweep(o.sweep_file);
  const int jobs = o.jobs > 0 ? o.jobs : sweep.jobs;
  const int threads = o.threads > 0 ? o.threads : sweep.threads;
  if (jobs < 1) throw std::invalid_argument("--jobs = " + std::to_string(jobs) + ": must be >= 1");
  if (threads < 1) throw std::invalid_argument("--threads = " + std::to_string(threads) + ": must be >= 1");
  if (!(o.stop_timeout >= 0) || !std::isfinite(o.stop_timeout))
    throw std::invalid_argument("--stop-timeout = " + sig_digits(o.stop_timeout, 6) + ": must be >= 0 [s] (0 = none)");

  // The lock first: a second manager is refused before it touches the database (opening it
  // could create it, migrate it, or reset the write-ahead log of the one that runs).
  Catalogue::prepare_output(sweep);
  StudyLock lock(sweep.output_dir);
  Catalogue cat(sweep, /*create=*/true);
  cat.record_study();
  install_manager_signals();

  const SelfExecutable exe;
  const std::size_t n_runs = sweep.runs.size();
  std::vector<RunStatus> status(n_runs, RunStatus::pending);
  std::vector<int> retries(n_runs, 0);
  for (std::size_t k = 0; k < n_runs; ++k) {
    const fs::path dir = cat.run_dir(k);
    prepare_run_dir(dir, sweep.runs[k].params);
    const RunDirStatus st = cat.ingest(k);  // the run directory is the truth
    if (st.done) {
      status[k] = RunStatus::done;
    } else if (!st.failure.empty()) {
      // A failed run is tried again by a new `study run` (the failure may have been external).
      std::filesystem::remove(dir / kFailedFile);
    }
  }

  const bool tty = isatty(STDOUT_FILENO);
  std::vector<Worker> workers;
  std::size_t next = 0;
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
    for (const Worker& w : workers) out << progress_line(sweep.runs[w.run], sweep.run.duration, cat.run_dir(w.run));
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
  const auto start = [&](std::size_t k) {
    const uintmax_t offset = file_size_or_zero(cat.run_dir(k) / kWorkerLogFile);
    const pid_t pid = spawn_worker(exe, cat.run_dir(k), sweep, threads, o.allow_version_change);
    workers.push_back({pid, k, false, offset});
  };
  const auto stopping = [&] { return g_signal != 0; };

  while (true) {
    // Signals: a stop asks every worker to checkpoint and stop, once; a forced stop (a second
    // SIGINT, SIGQUIT, or --stop-timeout passed) kills them.
    if (stopping() && stop_requested_at < 0) stop_requested_at = elapsed();
    const bool timed_out = stopping() && o.stop_timeout > 0 && elapsed() - stop_requested_at > o.stop_timeout;
    if (stopping() && (force_stop() || timed_out)) {
      for (Worker& w : workers) kill(w.pid, SIGKILL);
    } else if (stopping()) {
      for (Worker& w : workers)
        if (!w.stop_sent) {
          kill(w.pid, SIGTERM);
          w.stop_sent = true;
        }
    }
    // Start workers while there is room.
    while (!stopping() && workers.size() < static_cast<std::size_t>(jobs) && next < n_runs) {
      if (status[next] == RunStatus::done) {
        ++next;
        continue;
      }
      start(next);
      status[next] = RunStatus::running;
      cat.set_status(next, RunStatus::running, "");
      event("started " + describe(next));
      ++next;
    }
    if (workers.empty()) break;

    // Reap finished workers.
    for (std::size_t w = 0; w < workers.size();) {
      int st = 0;
      const pid_t r = waitpid(workers[w].pid, &st, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) {
        ++w;
        continue;
      }
      const Worker ended = workers[w];
      const std::size_t k = ended.run;
      workers.erase(workers.begin() + static_cast<std::ptrdiff_t>(w));
      const RunDirStatus rs = cat.ingest(k);
      if (r < 0) {
        // ECHILD: someone else reaped it (SIGCHLD ignored by a parent before us, or a library);
        // its exit status is lost. The run directory tells what it reached.
        if (rs.done) {
          status[k] = RunStatus::done;
          cat.set_status(k, RunStatus::done, "");
          event("done " + describe(k));
        } else if (!stopping() && retries[k] < o.max_retries) {
          ++retries[k];
          event("worker of " + describe(k) + " ended without an exit status (reaped elsewhere); resuming it (" +
                std::to_string(retries[k]) + "/" + std::to_string(o.max_retries) + ")");
          start(k);
        } else {
          status[k] = RunStatus::interrupted;
          cat.set_status(k, RunStatus::interrupted, "");
        }
        continue;
      }
      const int code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      // A worker that answered a stop signal exits 128 + that signal after its checkpoint.
      const bool answered_stop =
          WIFEXITED(st) && (code == 128 + SIGTERM || code == 128 + SIGINT || code == 128 + SIGUSR1);
      if (code == 0 && rs.done) {
        status[k] = RunStatus::done;
        cat.set_status(k, RunStatus::done, "");
        event("done " + describe(k));
      } else if (stopping()) {
        status[k] = RunStatus::interrupted;
        cat.set_status(k, RunStatus::interrupted, "");
      } else if (answered_stop) {
        // Stopped by a signal the manager did not send (an administrator, the OOM guard, a
        // service manager): it checkpointed; the next `study run` continues it.
        ++outside_stops;
        status[k] = RunStatus::interrupted;
        cat.set_status(k, RunStatus::interrupted, "");
        event("worker of " + describe(k) + " was stopped from outside (" + signal_name(code - 128) +
              ") and checkpointed: interrupted; `study run` again continues it");
      } else if (WIFSIGNALED(st) && retries[k] < o.max_retries) {
        // Died without an answer (killed, crashed): resume it from its newest checkpoint.
        ++retries[k];
        event("worker of " + describe(k) + " died (signal " + std::to_string(WTERMSIG(st)) + "); resuming it (" +
              std::to_string(retries[k]) + "/" + std::to_string(o.max_retries) + ")");
        start(k);
      } else {
        const std::string why = failure_reason(cat.run_dir(k) / kWorkerLogFile, ended.log_offset, st);
        status[k] = RunStatus::failed;
        write_file_atomic(cat.run_dir(k) / kFailedFile, why + "\n");
        cat.set_status(k, RunStatus::failed, why);
        event("FAILED " + describe(k) + ": " + why);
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
      for (const Worker& w : workers) cat.ingest(w.run);
      last_ingest = elapsed();
    }
    report(false);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }

  // Mark what never started as interrupted (or pending) for the record.
  for (std::size_t k = 0; k < n_runs; ++k)
    if (status[k] == RunStatus::pending || status[k] == RunStatus::running) {
      status[k] = RunStatus::interrupted;
      cat.set_status(k, stopping() ? RunStatus::interrupted : RunStatus::pending, "");
    }
  report(true);
  if (g_signal != 0) {
    if (force_stop() || (o.stop_timeout > 0 && elapsed() - stop_requested_at > o.stop_timeout))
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

int study_status(const fs::path& sweep_file) {
  const Sweep sweep = load_sweep(sweep_file);
  Catalogue cat(sweep, /*create=*/false);
  std::printf("%-16s %7s %7s %-11s %9s %12s %10s\n", "run", "ratio", "replica", "status", "progress", "t [s]",
              "q_inf");
  for (std::size_t k = 0; k < sweep.runs.size(); ++k) {
    const RunView v = cat.view(k);
    char q[32] = "-";
    if (std::isfinite(v.q_inf)) std::snprintf(q, sizeof q, "%.4f", v.q_inf);
    std::printf("%-16s %7g %7d %-11s %8.1f%% %12.4g %10s\n", sweep.runs[k].key.c_str(), sweep.runs[k].density_ratio,
                sweep.runs[k].replica, status_name(v.status), 100.0 * v.progress, v.time, q);
    if (v.status == RunStatus::failed && !v.error.empty()) std::printf("    error: %s\n", v.error.c_str());
  }
  return 0;
}

int study_reindex(const fs::path& sweep_file) {
  const Sweep sweep = load_sweep(sweep_file);
  StudyLock lock(sweep.output_dir);
  Catalogue::rebuild(sweep);
  std::printf("rebuilt %s from %zu run directories\n", (sweep.output_dir / "results.sqlite").c_str(),
              sweep.runs.size());
  return 0;
}

int study_query(const fs::path& sweep_file, const std::string& what, double ratio, const std::string& format) {
  const Sweep sweep = load_sweep(sweep_file);
  Catalogue cat(sweep, /*create=*/false);
  std::fputs(cat.query(what, ratio, format).c_str(), stdout);
  return 0;
}

}  // namespace segwave
