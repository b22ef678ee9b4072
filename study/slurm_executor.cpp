// The Slurm executor. A submission is one directory <output>/slurm/<NNNN>/ holding
//   manifest.tsv  task index -> run key, run directory, worker arguments (written before sbatch)
//   task.sh       the batch script every task runs (the same `study worker` command line)
//   sbatch.txt    the sbatch command line; job_id: the array's job id once sbatch answered
//   task-<i>.out  Slurm's own output of task i (--open-mode=append across requeues)
// and the tasks run <output>/slurm/bin/study-<commit>-<hash>, a copy of the submitting
// executable. The array's --comment "segwave:<NNNN>" ties each queued task to its submission.
#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "cli_util.h"
#include "hash.h"
#include "run_dir.h"
#include "slurm.h"
#include "sweep.h"
#include "version.h"

extern char** environ;

namespace segwave {

namespace fs = std::filesystem;

namespace {

struct CommandResult {
  int code = -1;  // exit code; 127 when the program could not be started
  std::string out, err;
};

// Runs `args` (args[0] looked up on PATH), its output captured; never throws for the command's
// own failure.
CommandResult run_command(const std::vector<std::string>& args) {
  CommandResult r;
  char out_name[] = "/tmp/segwave-cmd-out-XXXXXX";
  char err_name[] = "/tmp/segwave-cmd-err-XXXXXX";
  const int out_fd = mkstemp(out_name), err_fd = mkstemp(err_name);
  if (out_fd < 0 || err_fd < 0) throw std::runtime_error("cannot create a temporary file for " + args[0]);
  ::unlink(out_name);
  ::unlink(err_name);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out_fd, 1);
  posix_spawn_file_actions_adddup2(&actions, err_fd, 2);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    r.code = 127;
    r.err = args[0] + ": " + std::strerror(rc);
  } else {
    int st = 0;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  const auto slurp = [](int fd) {
    std::string text;
    char buf[4096];
    ::lseek(fd, 0, SEEK_SET);
    for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;) text.append(buf, static_cast<std::size_t>(n));
    ::close(fd);
    return text;
  };
  r.out = slurp(out_fd);
  r.err = slurp(err_fd);
  return r;
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  std::size_t a = 0;
  while (a < s.size() && s[a] == ' ') ++a;
  return s.substr(a);
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!trim(line).empty()) out.push_back(line);
  return out;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t at = 0;
  while (true) {
    const std::size_t next = s.find(sep, at);
    out.push_back(s.substr(at, next == std::string::npos ? std::string::npos : next - at));
    if (next == std::string::npos) break;
    at = next + 1;
  }
  return out;
}

// A program on PATH ("" when none).
std::string on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  for (const std::string& dir : split(path ? path : "", ':')) {
    if (dir.empty()) continue;
    const fs::path p = fs::path(dir) / name;
    if (::access(p.c_str(), X_OK) == 0) return p.string();
  }
  return "";
}

std::string quoted(const std::string& s) {  // for bash, in single quotes
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// The job name of a study's arrays: its name and a hash of its output directory, so that two
// studies of one name never take each other's tasks.
std::string job_name(const Sweep& sweep) {
  char h[20];
  std::snprintf(h, sizeof h, "%06llx",
                static_cast<unsigned long long>(fnv1a(sweep.output_dir.string().data(), sweep.output_dir.string().size()) & 0xffffffULL));
  return "segwave-" + sweep.name + "-" + h;
}

fs::path slurm_dir(const Sweep& sweep) { return sweep.output_dir / "slurm"; }

struct Submission {
  std::string number;                // "0001"
  fs::path dir;
  std::string array_id;              // "" until known
  std::map<int, std::string> keys;   // task index -> run key
};

std::vector<Submission> load_submissions(const Sweep& sweep) {
  std::vector<Submission> out;
  std::error_code ec;
  if (!fs::is_directory(slurm_dir(sweep), ec)) return out;
  for (const auto& e : fs::directory_iterator(slurm_dir(sweep), ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() != 4 || name.find_first_not_of("0123456789") != std::string::npos) continue;
    Submission s;
    s.number = name;
    s.dir = e.path();
    try {
      for (const std::string& line : lines_of(read_text_file(s.dir / "manifest.tsv"))) {
        if (line[0] == '#') continue;
        const std::vector<std::string> f = split(line, '\t');
        if (f.size() >= 2) s.keys[std::atoi(f[0].c_str())] = f[1];
      }
      if (fs::exists(s.dir / "job_id")) s.array_id = trim(read_text_file(s.dir / "job_id"));
    } catch (const std::exception&) {
      continue;  // an unreadable submission has no tasks we could map
    }
    out.push_back(std::move(s));
  }
  std::sort(out.begin(), out.end(), [](const Submission& a, const Submission& b) { return a.number < b.number; });
  return out;
}

struct QueuedTask {
  std::string array_id, submission, state, reason;
  int task = -1;
};

// The study's tasks in the queue (pending, running, requeued, completing ...); nullopt when
// squeue cannot be asked (`why` says why).
std::optional<std::vector<QueuedTask>> queued_tasks(const Sweep& sweep, std::string* why) {
  const CommandResult r = run_command({"squeue", "-h", "-r", "-n", job_name(sweep), "-o", "%F|%K|%T|%r|%k"});
  if (r.code != 0) {
    if (why) *why = "squeue failed (exit " + std::to_string(r.code) + "): " + trim(r.err);
    return std::nullopt;
  }
  std::vector<QueuedTask> out;
  for (const std::string& line : lines_of(r.out)) {
    const std::vector<std::string> f = split(trim(line), '|');
    if (f.size() < 5 || f[4].rfind("segwave:", 0) != 0) continue;
    QueuedTask t;
    t.array_id = f[0];
    t.task = std::atoi(f[1].c_str());
    t.state = f[2];
    t.reason = f[3] == "None" ? "" : f[3];
    t.submission = f[4].substr(8);
    if (f[1].find_first_not_of("0123456789") != std::string::npos) continue;  // not a task line
    out.push_back(t);
  }
  return out;
}

struct AccountedTask {
  std::string state, exit_code;  // "COMPLETED", "0:0"
};

// sacct's word on tasks "<array>_<task>"; nullopt when sacct cannot be asked.
std::optional<std::map<std::string, AccountedTask>> accounted(const std::vector<std::string>& arrays,
                                                              std::string* why) {
  std::map<std::string, AccountedTask> out;
  if (arrays.empty()) return out;
  std::string ids;
  for (const auto& a : arrays) ids += (ids.empty() ? "" : ",") + a;
  const CommandResult r = run_command({"sacct", "-X", "-n", "-P", "-j", ids, "-o", "JobID,State,ExitCode"});
  if (r.code != 0) {
    if (why) *why = "sacct failed (exit " + std::to_string(r.code) + "): " + trim(r.err);
    return std::nullopt;
  }
  for (const std::string& line : lines_of(r.out)) {
    const std::vector<std::string> f = split(trim(line), '|');
    if (f.size() < 3) continue;
    // "CANCELLED by 0" -> "CANCELLED"
    out[f[0]] = {f[1].substr(0, f[1].find(' ')), f[2]};
  }
  return out;
}

std::string executable_copy(const Sweep& sweep, const SelfExecutable& exe) {
  // The bytes of the executable this process runs, read from its open descriptor.
  std::string bytes;
  {
    char buf[1 << 16];
    for (off_t at = 0;;) {
      const ssize_t n = ::pread(exe.fd(), buf, sizeof buf, at);
      if (n < 0) throw std::runtime_error("cannot read the study executable: " + std::string(std::strerror(errno)));
      if (n == 0) break;
      bytes.append(buf, static_cast<std::size_t>(n));
      at += n;
    }
  }
  char h[20];
  std::snprintf(h, sizeof h, "%016llx", static_cast<unsigned long long>(fnv1a(bytes.data(), bytes.size())));
  const fs::path bin = slurm_dir(sweep) / "bin";
  const fs::path target = bin / ("study-" + std::string(engine_git_commit()) + "-" + std::string(h).substr(0, 12));
  std::error_code ec;
  if (fs::exists(target, ec) && fs::file_size(target, ec) == bytes.size()) return target.string();
  fs::create_directories(bin);
  write_file_atomic(target, bytes);
  fs::permissions(target, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                              fs::perms::others_read | fs::perms::others_exec);
  return target.string();
}

std::string task_script(const std::string& study, const fs::path& manifest) {
  return R"SH(#!/bin/bash
# segwave: the batch script of every task of one job array (written by `study run --executor
# slurm`; docs/cluster.md). Task i runs row i of the manifest: `study worker RUN_DIR ...`.
set -u
study=)SH" + quoted(study) + R"SH(
manifest=)SH" + quoted(manifest.string()) + R"SH(
task=${SLURM_ARRAY_TASK_ID:?this script runs as a Slurm array task}
row=$(awk -F'\t' -v t="$task" '$1 == t { print; exit }' "$manifest")
if [ -z "$row" ]; then echo "segwave: task $task is not in $manifest" >&2; exit 2; fi
IFS=$'\t' read -r -a field <<< "$row"
run_dir=${field[2]}
log=$run_dir/worker.log
newest() { ls "$run_dir" 2>/dev/null | grep -E '^checkpoint-[0-9]{12}\.h5$' | tail -n 1; }
record_failure() {  # atomically, unless the worker recorded its own
  [ -e "$run_dir/failed.txt" ] && return
  local tmp="$run_dir/failed.txt.tmp-$(hostname)-$$"
  printf '%s\n' "$1" > "$tmp" && mv -f "$tmp" "$run_dir/failed.txt"
}
echo "=== segwave slurm task ${SLURM_ARRAY_JOB_ID}_${task} (job ${SLURM_JOB_ID}, restart ${SLURM_RESTART_COUNT:-0}) on $(hostname) at $(date -u +%Y-%m-%dT%H:%M:%SZ) ===" >> "$log"
before=$(newest)
"$study" "${field[@]:3}" >> "$log" 2>&1 &
worker=$!
# Slurm signals the batch shell (--signal=B:...) or every process of the job: the worker gets
# each signal, and any number of SIGTERMs still means "checkpoint and stop".
trap 'kill -TERM $worker 2>/dev/null' TERM
trap 'kill -INT $worker 2>/dev/null' INT
trap 'kill -USR1 $worker 2>/dev/null' USR1
while :; do
  wait $worker
  rc=$?
  kill -0 $worker 2>/dev/null || break
done
case $rc in
  0) ;;
  138)  # SIGUSR1: the time limit is near; the worker checkpointed. Continue in a new allocation.
    if [ "$(newest)" != "$before" ]; then
      echo "segwave: time limit near, checkpointed; requeueing task ${SLURM_ARRAY_JOB_ID}_${task}" >> "$log"
      scontrol requeue "$SLURM_JOB_ID" >> "$log" 2>&1
    else
      record_failure "the task's time limit came before the run made progress (no new checkpoint): raise --time"
    fi ;;
  130|143) ;;  # stopped (cancelled, preempted, requeued): checkpointed; Slurm decides what follows
  *)
    if [ $rc -gt 128 ]; then record_failure "worker killed by signal $((rc - 128))"
    else record_failure "worker exited with code $rc"; fi ;;
esac
exit $rc
)SH";
}

// Minutes, rounded up, with the margin: 1.5 x the estimate + 10 min + the signal's lead time.
int signal_lead_seconds(const std::string& signal) {
  const std::size_t at = signal.find('@');
  return at == std::string::npos ? 60 : std::atoi(signal.c_str() + at + 1);
}

class SlurmExecutor final : public Executor {
 public:
  SlurmExecutor(const Sweep& sweep, const SlurmOptions& options, double wall_s)
      : sweep_(sweep), o_(options), wall_s_(wall_s) {}

  void submit(const std::vector<std::pair<std::size_t, JobSpec>>& jobs, bool) override {
    // What is queued already is not submitted again (a second `study run` while tasks wait).
    std::string why;
    const auto queued = queued_tasks(sweep_, &why);
    if (!queued) throw std::invalid_argument("cannot ask Slurm what is queued: " + why + "; nothing submitted");
    const std::vector<Submission> subs = load_submissions(sweep_);
    std::set<std::string> queued_keys;
    for (const QueuedTask& t : *queued)
      for (const Submission& s : subs)
        if (s.number == t.submission)
          if (const auto it = s.keys.find(t.task); it != s.keys.end()) {
            queued_keys.insert(it->second);
            track(t.array_id, t.task, it->second);
          }
    std::vector<std::pair<std::size_t, JobSpec>> fresh;
    for (const auto& j : jobs)
      if (!queued_keys.count(sweep_.runs[j.first].key)) fresh.push_back(j);
    if (!queued_keys.empty())
      std::printf("slurm: %zu run(s) already queued or running; not submitted again\n", queued_keys.size());
    if (fresh.empty()) {
      std::printf("slurm: nothing new to submit\n");
      return;
    }
    for (const auto& [k, job] : fresh) {
      const std::string d = job.run_dir.string();
      if (d.find_first_of("\t\n") != std::string::npos)
        throw std::invalid_argument(d + ": a run directory with a tab or newline in its path cannot be submitted");
    }

    // A new submission directory; the manifest before sbatch, so that a task never runs a run
    // that no file names.
    int next = 1;
    for (const Submission& s : subs) next = std::max(next, std::atoi(s.number.c_str()) + 1);
    char number[16];
    std::snprintf(number, sizeof number, "%04d", next);
    const fs::path dir = slurm_dir(sweep_) / number;
    fs::create_directories(dir);
    const std::string study = executable_copy(sweep_, exe_);
    std::string manifest = "# segwave Slurm manifest: task index, run key, run directory, worker arguments\n";
    for (std::size_t i = 0; i < fresh.size(); ++i) {
      manifest += std::to_string(i) + "\t" + sweep_.runs[fresh[i].first].key + "\t" + fresh[i].second.run_dir.string();
      for (const std::string& a : worker_arguments(fresh[i].second)) manifest += "\t" + a;
      manifest += "\n";
    }
    write_file_atomic(dir / "manifest.tsv", manifest);
    write_file_atomic(dir / "task.sh", task_script(study, dir / "manifest.tsv"));
    fs::permissions(dir / "task.sh", fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);

    const std::string time = o_.time.empty() ? slurm_time_limit(wall_s_, o_.signal) : o_.time;
    std::vector<std::string> args = {"sbatch",
                                     "--parsable",
                                     "--array=0-" + std::to_string(fresh.size() - 1) + "%" + std::to_string(o_.jobs),
                                     "--job-name=" + job_name(sweep_),
                                     "--comment=segwave:" + std::string(number),
                                     "--output=" + (dir / "task-%a.out").string(),
                                     "--open-mode=append",
                                     "--requeue",
                                     "--signal=" + o_.signal,
                                     "--cpus-per-task=" + std::to_string(o_.threads),
                                     "--ntasks=1",
                                     "--time=" + time};
    if (!o_.partition.empty()) args.push_back("--partition=" + o_.partition);
    if (!o_.account.empty()) args.push_back("--account=" + o_.account);
    args.insert(args.end(), o_.extra.begin(), o_.extra.end());
    args.push_back((dir / "task.sh").string());
    std::string line;
    for (const auto& a : args) line += (line.empty() ? "" : " ") + quoted(a);
    write_file_atomic(dir / "sbatch.txt", line + "\n");
    const CommandResult r = run_command(args);
    if (r.code != 0) {
      fs::remove_all(dir);
      throw std::invalid_argument("sbatch refused the job array (exit " + std::to_string(r.code) +
                                  "): " + trim(r.err + r.out) + "; nothing submitted");
    }
    const std::string array_id = trim(r.out).substr(0, trim(r.out).find(';'));
    write_file_atomic(dir / "job_id", array_id + "\n");
    std::printf("slurm: submitted job array %s: %zu task(s), at most %d at once, --time=%s%s (%s)\n",
                array_id.c_str(), fresh.size(), o_.jobs, time.c_str(),
                o_.time.empty() ? " (1.5 x the longest estimated run + 10 min)" : "", dir.c_str());
    for (std::size_t i = 0; i < fresh.size(); ++i) track(array_id, static_cast<int>(i), sweep_.runs[fresh[i].first].key);
    std::fflush(stdout);
  }

  std::vector<ExecutorEvent> poll() override {
    std::vector<ExecutorEvent> events;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_poll_ < std::chrono::duration<double>(o_.poll_seconds)) return events;
    last_poll_ = now;
    std::string why;
    const auto queued = queued_tasks(sweep_, &why);
    if (!queued) return events;  // the controller may be restarting: ask again later
    std::map<std::string, const QueuedTask*> live;
    for (const QueuedTask& t : *queued) live[t.array_id + "_" + std::to_string(t.task)] = &t;
    std::vector<std::string> gone;
    for (auto& [id, t] : tracked_) {
      const auto it = live.find(id);
      if (it != live.end()) {
        running_now_[t.run] = it->second->state == "RUNNING";
        if (it->second->state == "RUNNING" && !t.started) {
          t.started = true;
          events.push_back({ExecutorEvent::Kind::started, t.run, {}});
        }
      } else {
        gone.push_back(id);
      }
    }
    if (gone.empty()) return events;
    std::vector<std::string> arrays;
    for (const std::string& id : gone) arrays.push_back(id.substr(0, id.find('_')));
    std::sort(arrays.begin(), arrays.end());
    arrays.erase(std::unique(arrays.begin(), arrays.end()), arrays.end());
    const auto acct = accounted(arrays, nullptr);
    for (const std::string& id : gone) {
      // slurmctld hands a finished task to the accounting database a little later: give sacct
      // two more looks before the end is taken without its exit code.
      if (acct && !acct->count(id) && ++tracked_.at(id).looks_without_record < 3) continue;
      const Tracked t = tracked_.at(id);
      // It ran between two looks at the queue: it started, then ended.
      if (!t.started) events.push_back({ExecutorEvent::Kind::started, t.run, {}});
      tracked_.erase(id);
      running_now_.erase(t.run);
      ExecutorEvent e{ExecutorEvent::Kind::ended, t.run, {}};
      if (acct)
        if (const auto a = acct->find(id); a != acct->end()) {
          e.end.detail = a->second.state + " " + a->second.exit_code;
          const std::vector<std::string> code = split(a->second.exit_code, ':');
          const int exit_code = std::atoi(code[0].c_str()), sig = code.size() > 1 ? std::atoi(code[1].c_str()) : 0;
          if (sig > 0) {
            e.end.how = WorkerEnd::How::signalled;
            e.end.code = sig;
          } else {
            e.end.how = WorkerEnd::How::exited;
            e.end.code = exit_code;
          }
        }
      e.end.reason = slurm_attempt_error(RunDir(sweep_.output_dir / "runs" / t.key).worker_log());
      events.push_back(e);
    }
    return events;
  }

  void stop(bool) override {}  // Slurm's tasks are not the manager's to stop (scancel is)
  std::size_t active() const override { return tracked_.size(); }
  std::vector<std::size_t> running() const override {
    std::vector<std::size_t> out;
    for (const auto& [run, on] : running_now_)
      if (on) out.push_back(run);
    return out;
  }
  // A task's resources are its allocation's: it is not restarted with others.
  bool checkpoint_and_stop(std::size_t) override { return false; }

  bool manager_restarts_dead_workers() const override { return false; }

 private:
  struct Tracked {
    std::size_t run = 0;
    std::string key;
    bool started = false;
    int looks_without_record = 0;  // polls since it left the queue without a sacct record
  };

  void track(const std::string& array_id, int task, const std::string& key) {
    for (std::size_t k = 0; k < sweep_.runs.size(); ++k)
      if (sweep_.runs[k].key == key) tracked_[array_id + "_" + std::to_string(task)] = {k, key, false};
  }

  // The current attempt's error: what follows the last task marker in worker.log.
  static std::string slurm_attempt_error(const fs::path& log) {
    std::string text;
    try {
      text = read_text_file(log);
    } catch (const std::exception&) {
      return "";
    }
    const std::size_t at = text.rfind("=== segwave slurm task ");
    return attempt_error(log, at == std::string::npos ? 0 : at);
  }

  const Sweep& sweep_;
  SlurmOptions o_;
  double wall_s_;
  const SelfExecutable exe_;
  std::map<std::string, Tracked> tracked_;  // by "<array>_<task>"
  std::map<std::size_t, bool> running_now_;
  std::chrono::steady_clock::time_point last_poll_{};
};

}  // namespace

std::string slurm_time_limit(double wall_s, const std::string& signal) {
  const double seconds = 1.5 * std::max(0.0, wall_s) + 600.0 + signal_lead_seconds(signal);
  return std::to_string(static_cast<long long>(std::ceil(seconds / 60.0)));
}

void check_slurm(const SlurmOptions& o) {
  if (on_path("sbatch").empty())
    throw std::invalid_argument("--executor slurm: no `sbatch` on PATH (" +
                                std::string(std::getenv("PATH") ? std::getenv("PATH") : "") +
                                "); run this on a Slurm login node, or load Slurm's module first; nothing submitted");
  for (const char* tool : {"squeue", "scontrol"})
    if (on_path(tool).empty())
      throw std::invalid_argument(std::string("--executor slurm: no `") + tool + "` on PATH; nothing submitted");
  std::vector<std::string> args = {"sbatch", "--test-only", "--job-name=segwave-check", "--ntasks=1",
                                   "--cpus-per-task=" + std::to_string(o.threads), "--wrap=true"};
  if (!o.partition.empty()) args.push_back("--partition=" + o.partition);
  if (!o.account.empty()) args.push_back("--account=" + o.account);
  if (!o.time.empty()) args.push_back("--time=" + o.time);
  args.insert(args.end(), o.extra.begin(), o.extra.end());
  const CommandResult r = run_command(args);
  if (r.code != 0) {
    std::string what = trim(r.err + r.out);
    std::string hint;
    if (!o.partition.empty() && what.find("artition") != std::string::npos)
      hint = " (--partition = \"" + o.partition + "\"; `sinfo -s` lists the partitions)";
    throw std::invalid_argument("sbatch refuses these options" + hint + ": " + what + "; nothing submitted");
  }
}

std::unique_ptr<Executor> make_slurm_executor(const Sweep& sweep, const SlurmOptions& options, double wall_s) {
  return std::make_unique<SlurmExecutor>(sweep, options, wall_s);
}

std::vector<std::string> slurm_queued_tasks(const Sweep& sweep) {
  std::vector<std::string> out;
  if (load_submissions(sweep).empty() || on_path("squeue").empty()) return out;
  if (const auto queued = queued_tasks(sweep, nullptr))
    for (const QueuedTask& t : *queued) out.push_back(t.array_id + "_" + std::to_string(t.task));
  return out;
}

SlurmView slurm_view(const Sweep& sweep) {
  SlurmView v;
  const std::vector<Submission> subs = load_submissions(sweep);
  if (subs.empty()) return v;
  v.submitted = true;
  std::string why;
  const auto queued = queued_tasks(sweep, &why);
  if (!queued) v.unavailable = why;
  std::vector<std::string> arrays;
  for (const Submission& s : subs)
    if (!s.array_id.empty()) arrays.push_back(s.array_id);
  std::string acct_why;
  const auto acct = accounted(arrays, &acct_why);
  if (!acct) v.unavailable += (v.unavailable.empty() ? "" : "; ") + acct_why;
  // Oldest submission first, so that the newest task of a run is the one that stays.
  for (const Submission& s : subs) {
    for (const auto& [task, key] : s.keys) {
      SlurmTask t;
      t.task = (s.array_id.empty() ? "?" : s.array_id) + "_" + std::to_string(task);
      t.log = (s.dir / ("task-" + std::to_string(task) + ".out")).string();
      bool known = false;
      if (queued)
        for (const QueuedTask& q : *queued)
          if (q.submission == s.number && q.task == task) {
            t.task = q.array_id + "_" + std::to_string(task);
            t.state = q.state;
            t.detail = q.reason;
            t.queued = known = true;
          }
      if (!known && acct)
        if (const auto a = acct->find(t.task); a != acct->end()) {
          t.state = a->second.state;
          t.detail = a->second.exit_code;
          known = true;
        }
      if (!known) t.state = acct ? "ENDED (no sacct record yet)" : "ENDED";
      v.by_key[key] = t;
    }
  }
  if (!arrays.empty()) {
    std::string ids;
    for (const auto& a : arrays) ids += (ids.empty() ? "" : ",") + a;
    const CommandResult r = run_command({"sacct", "-X", "-j", ids, "--format=JobID%14,JobName%24,State%12,ExitCode,Elapsed,NodeList"});
    if (r.code == 0) v.sacct_lines = lines_of(r.out);
  }
  return v;
}

}  // namespace segwave
