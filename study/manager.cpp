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
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "catalogue.h"
#include "cli_util.h"
#include "run_dir.h"
#include "sweep.h"
#include "version.h"
#include "worker.h"

namespace segwave {

namespace fs = std::filesystem;

namespace {

volatile std::sig_atomic_t g_signal = 0;
volatile std::sig_atomic_t g_signal_count = 0;

extern "C" void on_manager_signal(int sig) {
  g_signal = sig;
  g_signal_count = g_signal_count + 1;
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

std::string self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the study executable (/proc/self/exe)");
  return p.string();
}

struct Worker {
  pid_t pid = -1;
  std::size_t run = 0;      // index into the sweep's runs
  bool stop_sent = false;
};

pid_t spawn_worker(const std::string& exe, const fs::path& run_dir, const Sweep& sweep, int threads,
                   bool allow_version_change) {
  std::vector<std::string> args = {exe,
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
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

std::string last_line(const fs::path& file) {
  std::string text;
  try {
    text = read_text_file(file);
  } catch (const std::exception&) {
    return "";
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  const auto nl = text.rfind('\n');
  return nl == std::string::npos ? text : text.substr(nl + 1);
}

const char* status_name(RunStatus s) { return db::run_status_name(s); }

}  // namespace

int run_study(const ManagerOptions& o) {
  const Sweep sweep = load_sweep(o.sweep_file);
  const int jobs = o.jobs > 0 ? o.jobs : sweep.jobs;
  const int threads = o.threads > 0 ? o.threads : sweep.threads;
  if (jobs < 1) throw std::invalid_argument("--jobs = " + std::to_string(jobs) + ": must be >= 1");
  if (threads < 1) throw std::invalid_argument("--threads = " + std::to_string(threads) + ": must be >= 1");

  Catalogue cat(sweep, /*create=*/true);  // checks the output directory and the database first
  StudyLock lock(sweep.output_dir);
  cat.record_study();

  const std::string exe = self_exe();
  const std::size_t n_runs = sweep.runs.size();
  std::vector<RunStatus> status(n_runs, RunStatus::pending);
  std::vector<int> retries(n_runs, 0);
  std::vector<std::string> errors(n_runs);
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

  g_signal = 0;
  g_signal_count = 0;
  struct sigaction sa {};
  sa.sa_handler = on_manager_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const bool tty = isatty(STDOUT_FILENO);
  std::vector<Worker> workers;
  std::size_t next = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  double last_report = -1e9, last_ingest = 0;
  int shown_lines = 0;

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
    for (const Worker& w : workers) {
      const auto p = read_progress(cat.run_dir(w.run));
      const auto get = [&](const char* k) { auto it = p.find(k); return it == p.end() ? std::string("?") : it->second; };
      char line[256];
      const double t = p.count("time") ? std::stod(p.at("time")) : 0.0;
      const double eta = p.count("eta_s") ? std::stod(p.at("eta_s")) : -1.0;
      std::snprintf(line, sizeof line, "  ratio %-6g replica %d  t = %8.3f / %g s  %s particle-steps/s  ETA %s\n",
                    sweep.runs[w.run].density_ratio, sweep.runs[w.run].replica, t, sweep.run.duration,
                    get("particle_steps_per_s").c_str(), eta >= 0 ? format_duration(eta).c_str() : "?");
      out << line;
    }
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

  while (true) {
    // Signals: the first asks every worker to checkpoint and stop; the second kills them.
    if (g_signal_count >= 2) {
      for (Worker& w : workers) kill(w.pid, SIGKILL);
    } else if (g_signal_count == 1) {
      for (Worker& w : workers)
        if (!w.stop_sent) {
          kill(w.pid, SIGTERM);
          w.stop_sent = true;
        }
    }
    // Start workers while there is room.
    while (g_signal_count == 0 && workers.size() < static_cast<std::size_t>(jobs) && next < n_runs) {
      if (status[next] == RunStatus::done) {
        ++next;
        continue;
      }
      const pid_t pid = spawn_worker(exe, cat.run_dir(next), sweep, threads, o.allow_version_change);
      workers.push_back({pid, next, false});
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
      if (r != workers[w].pid) {
        ++w;
        continue;
      }
      const std::size_t k = workers[w].run;
      workers.erase(workers.begin() + static_cast<std::ptrdiff_t>(w));
      const RunDirStatus rs = cat.ingest(k);
      const int code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      if (code == 0 && rs.done) {
        status[k] = RunStatus::done;
        cat.set_status(k, RunStatus::done, "");
        event("done " + describe(k));
      } else if (g_signal_count > 0) {
        status[k] = RunStatus::interrupted;
        cat.set_status(k, RunStatus::interrupted, "");
      } else if (WIFSIGNALED(st) && retries[k] < o.max_retries) {
        // Died without an answer (killed, crashed): resume it from its newest checkpoint.
        ++retries[k];
        event("worker of " + describe(k) + " died (signal " + std::to_string(WTERMSIG(st)) + "); resuming it (" +
              std::to_string(retries[k]) + "/" + std::to_string(o.max_retries) + ")");
        const pid_t pid = spawn_worker(exe, cat.run_dir(k), sweep, threads, o.allow_version_change);
        workers.push_back({pid, k, false});
      } else {
        std::string why = last_line(cat.run_dir(k) / kWorkerLogFile);
        if (why.empty()) why = "worker exited with code " + std::to_string(code);
        status[k] = RunStatus::failed;
        errors[k] = why;
        write_file_atomic(cat.run_dir(k) / kFailedFile, why + "\n");
        cat.set_status(k, RunStatus::failed, why);
        event("FAILED " + describe(k) + ": " + why);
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
      cat.set_status(k, g_signal_count > 0 ? RunStatus::interrupted : RunStatus::pending, "");
    }
  report(true);
  if (g_signal != 0) {
    std::printf("interrupted: every worker checkpointed; `study run %s` continues.\n", o.sweep_file.c_str());
    return 128 + g_signal;
  }
  int failed = 0;
  for (RunStatus s : status) failed += s == RunStatus::failed;
  if (failed > 0) {
    std::printf("%d run(s) failed; see `study status %s`.\n", failed, o.sweep_file.c_str());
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
