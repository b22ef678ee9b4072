// Executors run jobs (job.h) as `study worker` processes: on this machine as child processes
// (local_executor.cpp) or as the tasks of a Slurm job array (slurm_executor.cpp). The manager
// (manager.cpp) decides what runs and records what happened; an executor only starts, watches
// and stops workers, and never writes the database. Adding an executor is a class that
// implements this interface plus its choice on the command line (docs/architecture.md, "Where to
// add an executor").
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "job.h"

namespace segwave {

// How a worker ended.
struct WorkerEnd {
  enum class How { exited, signalled, unknown };  // unknown: its exit status is lost
  How how = How::unknown;
  int code = 0;        // the exit code (exited) or the signal number (signalled)
  std::string reason;  // why the current attempt failed, from its part of worker.log ("" = none)
  std::string detail;  // the executor's own word for the end (e.g. Slurm's "TIMEOUT"), "" = none
};

struct ExecutorEvent {
  enum class Kind { started, ended };
  Kind kind = Kind::started;
  std::size_t run = 0;  // index into the sweep's runs
  WorkerEnd end;        // for `ended`
};

class Executor {
 public:
  virtual ~Executor() = default;
  // Hands these runs over; the executor starts them when it has room (at most `jobs` at once).
  // `first`: before the runs handed over earlier and not started yet (a resumed worker).
  virtual void submit(const std::vector<std::pair<std::size_t, JobSpec>>& jobs, bool first = false) = 0;
  // What happened since the last call (never blocks for long).
  virtual std::vector<ExecutorEvent> poll() = 0;
  // Asks every worker to checkpoint and stop (force: kills them); nothing queued starts after.
  virtual void stop(bool force) = 0;
  // Runs handed over whose worker has not ended (queued or running).
  virtual std::size_t active() const = 0;
  // Runs whose worker runs now.
  virtual std::vector<std::size_t> running() const = 0;
  // Asks this run's worker (one of running()) to checkpoint and stop with SIGUSR1, so that the
  // manager can start it again with other resources (more threads: results never depend on
  // them). False where the executor cannot, or the worker was asked to stop already.
  virtual bool checkpoint_and_stop(std::size_t run) = 0;
  // Whether a worker that died without an answer (killed, crashed) is the manager's to restart
  // (local), or the executor's own business (Slurm requeues on node failure).
  virtual bool manager_restarts_dead_workers() const = 0;
};

// The executable this process runs, opened once at start. Workers are started from this open
// file (fexecve; the Slurm executor copies its bytes), not from its path: a rebuild replaces the
// file at the path while a study runs (the linker writes a new file), and a path, even one read
// from /proc/self/exe at start, would then name the new build; the descriptor keeps this one.
class SelfExecutable {
 public:
  SelfExecutable();
  ~SelfExecutable();
  SelfExecutable(const SelfExecutable&) = delete;
  SelfExecutable& operator=(const SelfExecutable&) = delete;
  int fd() const { return fd_; }
  const std::string& path() const { return path_; }  // for argv[0] and messages

 private:
  int fd_ = -1;
  std::string path_;
};

// Why the current attempt of a worker failed, from its part of worker.log (the bytes after
// `offset`; the log is appended across attempts and an older error is not this one's): the last
// "study worker: ..." line, else the last line; "" when the attempt wrote nothing.
std::string attempt_error(const std::filesystem::path& worker_log, uintmax_t offset);

// Child processes of this manager, at most `jobs` at once, each in its own process group with
// its output appended to RUN_DIR/worker.log.
std::unique_ptr<Executor> make_local_executor(int jobs);

}  // namespace segwave
