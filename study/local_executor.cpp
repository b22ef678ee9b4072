// The local executor: workers as child processes of the manager (today's `study run`).
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "cli_util.h"
#include "executor.h"
#include "run_dir.h"

extern char** environ;

namespace segwave {

namespace fs = std::filesystem;

SelfExecutable::SelfExecutable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  path_ = ec ? std::string("study") : p.string();
  fd_ = ::open("/proc/self/exe", O_RDONLY | O_CLOEXEC);
  if (fd_ < 0)
    throw std::runtime_error("cannot open the study executable (/proc/self/exe): " + std::string(std::strerror(errno)));
}

SelfExecutable::~SelfExecutable() { ::close(fd_); }

namespace {

uintmax_t file_size_or_zero(const fs::path& p) {
  std::error_code ec;
  const uintmax_t n = fs::file_size(p, ec);
  return ec ? 0 : n;
}

}  // namespace

std::string attempt_error(const fs::path& log, uintmax_t offset) {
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
  return last_error.empty() ? last : last_error;
}

namespace {

class LocalExecutor final : public Executor {
 public:
  explicit LocalExecutor(int jobs) : jobs_(static_cast<std::size_t>(jobs)) {}

  void submit(const std::vector<std::pair<std::size_t, JobSpec>>& jobs, bool first) override {
    if (first)
      queue_.insert(queue_.begin(), jobs.begin(), jobs.end());
    else
      queue_.insert(queue_.end(), jobs.begin(), jobs.end());
  }

  std::vector<ExecutorEvent> poll() override {
    std::vector<ExecutorEvent> events;
    while (!stopped_ && workers_.size() < jobs_ && !queue_.empty()) {
      const auto [run, job] = queue_.front();
      queue_.pop_front();
      start(run, job);
      events.push_back({ExecutorEvent::Kind::started, run, {}});
    }
    for (std::size_t w = 0; w < workers_.size();) {
      int st = 0;
      const pid_t r = waitpid(workers_[w].pid, &st, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) {
        ++w;
        continue;
      }
      ExecutorEvent e{ExecutorEvent::Kind::ended, workers_[w].run, {}};
      if (r < 0) {
        // ECHILD: someone else reaped it (SIGCHLD ignored by a parent before us, or a library);
        // its exit status is lost.
        e.end.how = WorkerEnd::How::unknown;
      } else if (WIFEXITED(st)) {
        e.end.how = WorkerEnd::How::exited;
        e.end.code = WEXITSTATUS(st);
      } else {
        e.end.how = WorkerEnd::How::signalled;
        e.end.code = WTERMSIG(st);
      }
      e.end.reason = attempt_error(workers_[w].log, workers_[w].log_offset);
      workers_.erase(workers_.begin() + static_cast<std::ptrdiff_t>(w));
      events.push_back(std::move(e));
    }
    return events;
  }

  void stop(bool force) override {
    stopped_ = true;
    queue_.clear();
    for (Worker& w : workers_) {
      if (force) {
        kill(w.pid, SIGKILL);
      } else if (!w.stop_sent) {
        kill(w.pid, SIGTERM);
        w.stop_sent = true;
      }
    }
  }

  std::size_t active() const override { return workers_.size() + queue_.size(); }

  std::vector<std::size_t> running() const override {
    std::vector<std::size_t> out;
    for (const Worker& w : workers_) out.push_back(w.run);
    return out;
  }

  bool checkpoint_and_stop(std::size_t run) override {
    for (Worker& w : workers_)
      if (w.run == run && !w.stop_sent) {
        kill(w.pid, SIGUSR1);
        w.stop_sent = true;
        return true;
      }
    return false;
  }

  bool manager_restarts_dead_workers() const override { return true; }

 private:
  struct Worker {
    pid_t pid = -1;
    std::size_t run = 0;       // index into the sweep's runs
    bool stop_sent = false;
    fs::path log;              // its worker.log
    uintmax_t log_offset = 0;  // the log's size when this attempt started
  };

  void start(std::size_t run, const JobSpec& job) {
    std::vector<std::string> args = worker_arguments(job);
    args.insert(args.begin(), exe_.path());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const fs::path log = RunDir(job.run_dir).worker_log();
    const uintmax_t offset = file_size_or_zero(log);
    const pid_t pid = fork();
    if (pid < 0) throw std::runtime_error("fork failed: " + std::string(std::strerror(errno)));
    if (pid == 0) {
      // Own process group: a Ctrl-C at the terminal reaches the manager only, which then asks
      // each worker to checkpoint.
      setpgid(0, 0);
      // If the manager dies (even by SIGKILL), the worker checkpoints and stops, so that a new
      // manager never finds an orphan still working on the run.
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() == 1) _exit(1);
      signal(SIGINT, SIG_DFL);
      signal(SIGTERM, SIG_DFL);
      signal(SIGQUIT, SIG_DFL);
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fd >= 0) {
        dup2(fd, 1);
        dup2(fd, 2);
        ::close(fd);
      }
      const int devnull = ::open("/dev/null", O_RDONLY);
      if (devnull >= 0) dup2(devnull, 0);
      fexecve(exe_.fd(), argv.data(), environ);
      _exit(127);
    }
    workers_.push_back({pid, run, false, log, offset});
  }

  std::size_t jobs_;
  const SelfExecutable exe_;
  std::deque<std::pair<std::size_t, JobSpec>> queue_;
  std::vector<Worker> workers_;
  bool stopped_ = false;
};

}  // namespace

std::unique_ptr<Executor> make_local_executor(int jobs) { return std::make_unique<LocalExecutor>(jobs); }

}  // namespace segwave
