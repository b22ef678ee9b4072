// The worker as a user runs it, killed at any moment: `study worker RUN_DIR` again continues,
// and the end result has the same bits as a run that never stopped.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <functional>
#include <optional>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "checkpoint.h"
#include "process.h"
#include "progress.h"
#include "run_dir.h"
#include "rng.h"
#include "simulation.h"
#include "snapshot.h"
#include "study_helpers.h"
#include "tiny_drum.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

// The tiny drum (tiny_drum.h) with five slices.
SimulationParams tiny_drum() {
  SimulationParams p = e2e::tiny_drum();
  p.observe.segregation.slice_width = 0.004;
  return p;
}

constexpr double kDuration = 0.06;          // simulated seconds after rotation starts
constexpr double kCheckpointEvery = 0.002;  // simulated seconds: 30 per run (margin for the 12 kills below)

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(SEGWAVE_TEST_TMP) / "e2e" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  std::ofstream(d / "params.txt") << canonical_text(tiny_drum());
  return d;
}

std::vector<std::string> worker_args(const fs::path& dir, double duration, int keep = 3) {
  return {SEGWAVE_STUDY_BINARY, "worker", dir.string(), "--duration", std::to_string(duration),
          "--checkpoint-interval", std::to_string(kCheckpointEvery), "--checkpoint-wall", "0",
          "--keep", std::to_string(keep), "--threads", "1"};
}

int run_to_end(const fs::path& dir, double duration, int keep = 3, const std::vector<std::string>& env = {}) {
  return e2e::wait_exit(e2e::spawn(worker_args(dir, duration, keep), (dir / "worker.out").string(), env));
}

SimulationState newest(const fs::path& dir) {
  std::vector<std::string> warnings;
  auto s = CheckpointStore(dir).load_newest(params_hash(tiny_drum()), warnings);
  if (!s) throw std::runtime_error("no checkpoint in " + dir.string());
  return *s;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <typename T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

void expect_same_run(const SimulationState& a, const SimulationState& b) {
  EXPECT_EQ(a.step, b.step);
  EXPECT_TRUE(same_bits(a.position, b.position)) << "positions differ";
  EXPECT_TRUE(same_bits(a.velocity, b.velocity)) << "velocities differ";
  EXPECT_TRUE(same_bits(a.omega, b.omega)) << "angular velocities differ";
  EXPECT_TRUE(same_bits(a.observations.time, b.observations.time)) << "sample times differ";
  for (std::size_t i = 0; i < kObservableCount; ++i)  // the floor's relabellings included
    EXPECT_TRUE(same_bits(a.observations.columns[i], b.observations.columns[i]))
        << "recorded " << kObservables[i].name << " differs";
  EXPECT_EQ(state_hash(a), state_hash(b));  // every array, counter and observation
}

// One uninterrupted reference run, shared by the tests; all its checkpoints kept so tests can
// seed other run directories with its step-0 checkpoint (the settled bed) and skip settling.
struct Reference {
  fs::path dir;
  SimulationState final_state;
  double wall_seconds = 0;
  fs::path step0;
};

const Reference& reference() {
  static Reference ref = [] {
    Reference r;
    r.dir = fresh_dir("reference-" + std::to_string(getpid()));  // ctest runs each test in its own process
    const auto t0 = std::chrono::steady_clock::now();
    const int code = run_to_end(r.dir, kDuration, /*keep=*/1000);
    r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (code != 0) throw std::runtime_error("reference worker failed: " + slurp(r.dir / "worker.out"));
    r.final_state = newest(r.dir);
    r.step0 = CheckpointStore(r.dir).list().front();
    return r;
  }();
  return ref;
}

fs::path dir_from_settled_bed(const std::string& name) {
  const fs::path d = fresh_dir(name);
  fs::copy_file(reference().step0, d / reference().step0.filename());
  return d;
}

}  // namespace

TEST(Worker, UninterruptedRunEndsAtTheRequestedTimeWithSamples) {
  const Reference& r = reference();
  const double dt = Simulation(SimulationState(r.final_state)).constants().dt;
  EXPECT_EQ(r.final_state.step, std::llround(kDuration / dt));
  // Samples at t = 0, 0.005, ..., 0.06 s: 13 of them.
  EXPECT_EQ(r.final_state.observations.samples(), 13u);
  EXPECT_NE(slurp(r.dir / "progress.txt").find("status = done"), std::string::npos);
}

// Step of the newest checkpoint file in `dir` (temporary files ignored), -1 if none.
int64_t newest_step(const fs::path& dir) {
  int64_t best = -1;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() == 26 && name.rfind("checkpoint-", 0) == 0 && name.substr(23) == ".h5")
      best = std::max<int64_t>(best, std::stoll(name.substr(11, 12)));
  }
  return best;
}

TEST(Worker, KilledAtTenRandomMomentsAndMidCheckpointResumesToIdenticalBits) {
  const Reference& r = reference();
  const fs::path d = fresh_dir("killed");
  // The first process dies while the bed is still settling (no checkpoint exists yet): as soon
  // as its progress.txt says so.
  {
    e2e::Child c = e2e::spawn(worker_args(d, kDuration), (d / "worker.out").string());
    ASSERT_TRUE(e2e::wait_until(60, [&] {
      const auto p = read_progress(d);
      return p && p->pid == c.pid && p->phase == Phase::settling;
    }));
    kill(c.pid, SIGKILL);
    EXPECT_EQ(e2e::wait_exit(c), 128 + SIGKILL);
    EXPECT_EQ(newest_step(d), -1) << "killed after settling";
  }
  // Then: each process is SIGKILLed at a pseudo-random moment after it has made progress (a
  // new checkpoint), anywhere within about one checkpoint interval after it, but at the latest
  // at its next checkpoint, so that each process advances the run by two intervals at most
  // whatever the machine's load; twice, a process dies in the middle of writing a checkpoint
  // (test-only hook: abort after half the data). Wall time of one interval: about half of the
  // reference run is settling.
  const double interval_wall = 0.5 * r.wall_seconds * kCheckpointEvery / kDuration;
  Rng rng(20261212);
  int kills = 0, mid_write = 0;
  for (int attempt = 0; attempt < 60 && kills < 12; ++attempt) {
    if (attempt == 4 || attempt == 8) {
      EXPECT_EQ(run_to_end(d, kDuration, 3, {"SEGWAVE_TEST_ABORT_DURING_CHECKPOINT=1"}), 128 + SIGABRT);
      ++mid_write;
      continue;
    }
    const int64_t before = newest_step(d);
    e2e::Child c = e2e::spawn(worker_args(d, kDuration), (d / "worker.out").string());
    int code = 0;
    bool ended = false;
    while (!(ended = e2e::wait_exit_for(c, 0.002, code)) && newest_step(d) <= before) {
    }
    const int64_t progressed = newest_step(d);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(interval_wall * rng.uniform());
    while (!ended && std::chrono::steady_clock::now() < until && newest_step(d) <= progressed)
      ended = e2e::wait_exit_for(c, 0.001, code);
    if (ended) {
      ASSERT_EQ(code, 0) << slurp(d / "worker.out");
      break;  // the run finished before this kill
    }
    kill(c.pid, SIGKILL);
    EXPECT_EQ(e2e::wait_exit(c), 128 + SIGKILL);
    ++kills;
  }
  EXPECT_GE(kills, 10);
  EXPECT_EQ(mid_write, 2);
  ASSERT_EQ(run_to_end(d, kDuration), 0) << slurp(d / "worker.out");
  expect_same_run(r.final_state, newest(d));
}

TEST(Worker, SigintAndSigtermCheckpointAndExitWith128PlusSignal) {
  const Reference& r = reference();
  for (int sig : {SIGINT, SIGTERM}) {
    const fs::path d = dir_from_settled_bed(sig == SIGINT ? "sigint" : "sigterm");
    e2e::Child c = e2e::spawn(worker_args(d, kDuration), (d / "worker.out").string());
    // A third of the way (ten checkpoints written), whatever the time it took.
    ASSERT_TRUE(e2e::wait_until(60, [&] { return e2e::count_of(slurp(d / kLogFile), "\ncheckpoint ") >= 10; }));
    kill(c.pid, sig);
    const int code = e2e::wait_exit(c);
    EXPECT_EQ(code, 128 + sig);
    EXPECT_NE(slurp(d / "progress.txt").find("status = interrupted"), std::string::npos);
    EXPECT_NE(slurp(d / "run.log").find("interrupted"), std::string::npos);
    ASSERT_EQ(run_to_end(d, kDuration), 0) << slurp(d / "worker.out");
    expect_same_run(r.final_state, newest(d));
  }
}

TEST(Worker, ContinuationAcrossProcessesIsExactAtARebuildStepAndRightAfter) {
  const Reference& r = reference();
  // Find the first neighbour-list rebuild after t = 0 by replaying the settled bed in-process.
  std::vector<std::string> warnings;
  Simulation probe(read_checkpoint(r.step0));
  const double dt = probe.constants().dt;
  const int64_t builds0 = probe.state().neighbor_builds;
  while (probe.state().neighbor_builds == builds0) probe.step();
  const int64_t rebuild_step = probe.state().step;
  ASSERT_LT(rebuild_step, std::llround(kDuration / dt));
  for (int64_t split : {rebuild_step, rebuild_step + 1, static_cast<int64_t>(std::llround(0.5 * kDuration / dt)) + 7}) {
    const fs::path d = dir_from_settled_bed("split-" + std::to_string(split));
    // A first process stops exactly after step `split` (its duration ends there) ...
    ASSERT_EQ(run_to_end(d, (static_cast<double>(split) + 0.25) * dt), 0) << slurp(d / "worker.out");
    ASSERT_EQ(newest(d).step, split);
    // ... and a second, new process continues to the end.
    ASSERT_EQ(run_to_end(d, kDuration), 0) << slurp(d / "worker.out");
    expect_same_run(r.final_state, newest(d));
  }
}

TEST(Worker, DamagedNewestCheckpointIsReportedAndThePreviousOneUsed) {
  const Reference& r = reference();
  const fs::path d = dir_from_settled_bed("damaged");
  ASSERT_EQ(run_to_end(d, 0.5 * kDuration), 0);
  const std::vector<fs::path> files = CheckpointStore(d).list();
  ASSERT_GE(files.size(), 2u);
  fs::resize_file(files.back(), fs::file_size(files.back()) / 2);  // truncated, as by a full disk
  ASSERT_EQ(run_to_end(d, kDuration), 0) << slurp(d / "worker.out");
  EXPECT_NE(slurp(d / "run.log").find("damaged"), std::string::npos) << slurp(d / "run.log");
  expect_same_run(r.final_state, newest(d));
}

TEST(Worker, CheckpointOfAnotherRunIsRefusedAndLeftAlone) {
  const Reference& r = reference();
  const fs::path d = fs::path(SEGWAVE_TEST_TMP) / "e2e" / "other-run";
  fs::remove_all(d);
  fs::create_directories(d);
  SimulationParams other = tiny_drum();
  other.drum.omega = 3.0;
  std::ofstream(d / "params.txt") << canonical_text(other);
  fs::copy_file(r.step0, d / r.step0.filename());
  const auto before = fs::file_size(d / r.step0.filename());
  EXPECT_EQ(run_to_end(d, kDuration), 2);
  EXPECT_NE(slurp(d / "worker.out").find(params_hash(tiny_drum())), std::string::npos) << slurp(d / "worker.out");
  EXPECT_EQ(fs::file_size(d / r.step0.filename()), before);
  EXPECT_EQ(CheckpointStore(d).list().size(), 1u);
}

// Inode of a file: a file replaced by rename gets a new one.
ino_t inode(const fs::path& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 ? st.st_ino : 0;
}

std::vector<char> bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Worker, SnapshotsAtTheRequestedStepsAreRewrittenIdenticallyAfterAResume) {
  constexpr double kSnapshotEvery = 0.01;  // t = 0, 0.01, ..., 0.06 s: 7 snapshots
  const auto run_with_snapshots = [](const fs::path& d, double duration) {
    std::vector<std::string> args = worker_args(d, duration, /*keep=*/1000);
    args.insert(args.end(), {"--snapshot-interval", std::to_string(kSnapshotEvery)});
    return e2e::wait_exit(e2e::spawn(args, (d / "worker.out").string()));
  };
  const fs::path a = fresh_dir("snapshots-straight");
  ASSERT_EQ(run_with_snapshots(a, kDuration), 0) << slurp(a / "worker.out");
  const SimulationState final_state = newest(a);
  expect_same_run(reference().final_state, final_state);  // snapshots do not change the run
  const double dt = Simulation(SimulationState(final_state)).constants().dt;
  const auto step_of = [&](int j) { return std::llround(j * kSnapshotEvery / dt); };
  const auto name_of = [](int64_t step) {
    char name[64];
    std::snprintf(name, sizeof name, "snapshot-%012lld.h5", static_cast<long long>(step));
    return std::string(name);
  };
  std::vector<fs::path> expected;
  for (int j = 0; j <= 6; ++j) expected.push_back(a / "snapshots" / name_of(step_of(j)));
  ASSERT_EQ(list_snapshots(a / "snapshots"), expected);
  // The XDMF lists them in step order; the last one is the final state.
  const std::string xdmf = slurp(a / "snapshots" / kXdmfSeriesFile);
  std::size_t at = 0;
  for (const fs::path& f : expected) {
    at = xdmf.find(f.filename().string() + ":/particles/all/position/value", at);
    ASSERT_NE(at, std::string::npos) << f.filename() << " missing or out of order in\n" << xdmf;
  }
  const Snapshot last = read_snapshot(expected.back());
  EXPECT_EQ(last.step, final_state.step);
  EXPECT_TRUE(same_bits(last.position, final_state.position));

  // A second run stops a few steps after snapshot 3; its checkpoints from snapshot 3 on are
  // removed, so the next process resumes before snapshot 3 and writes it again.
  const fs::path b = dir_from_settled_bed("snapshots-resumed");
  ASSERT_EQ(run_with_snapshots(b, (static_cast<double>(step_of(3)) + 5.25) * dt), 0) << slurp(b / "worker.out");
  const fs::path third = b / "snapshots" / name_of(step_of(3));
  ASSERT_TRUE(fs::exists(third));
  const ino_t before = inode(third);
  for (const fs::path& c : CheckpointStore(b).list())
    if (read_checkpoint(c).step >= step_of(3)) fs::remove(c);
  ASSERT_EQ(run_with_snapshots(b, kDuration), 0) << slurp(b / "worker.out");
  EXPECT_NE(inode(third), before) << "snapshot 3 was not written again";
  // Resumed at step 0 (the settled bed), the run writes snapshots after step 0 only.
  EXPECT_FALSE(fs::exists(b / "snapshots" / name_of(0)));
  for (int j = 1; j <= 6; ++j) {
    const std::string name = name_of(step_of(j));
    EXPECT_EQ(bytes_of(b / "snapshots" / name), bytes_of(a / "snapshots" / name)) << name << " differs";
  }
  EXPECT_EQ(list_snapshots(b / "snapshots").size(), 6u);
}

TEST(Worker, NoIntervalCheckpointRightBeforeTheFinalOne) {
  // The duration one step longer than three checkpoint intervals: the interval checkpoint one
  // step before the end would only take a slot of the store beside the final one.
  const Reference& r = reference();
  const double dt = Simulation(SimulationState(r.final_state)).constants().dt;
  const int64_t every = std::llround(kCheckpointEvery / dt);
  const int64_t total = 3 * every + 1;
  const fs::path d = dir_from_settled_bed("near-final");
  char duration[32];
  std::snprintf(duration, sizeof duration, "%.17g", (static_cast<double>(total) + 0.25) * dt);
  std::vector<std::string> args = worker_args(d, kDuration, /*keep=*/1000);
  args[4] = duration;  // "--duration" is args[3]
  ASSERT_EQ(args[3], "--duration");
  ASSERT_EQ(e2e::wait_exit(e2e::spawn(args, (d / "worker.out").string())), 0) << slurp(d / "worker.out");
  std::vector<int64_t> steps;
  for (const fs::path& f : CheckpointStore(d).list()) steps.push_back(read_checkpoint(f).step);
  EXPECT_EQ(steps, (std::vector<int64_t>{0, every, 2 * every, total})) << slurp(d / "run.log");
}

namespace {

// Runs `args` until `trigger` says so (then SIGKILLs it at once: true) or it ends by itself
// (false, its exit code in `code`). `trigger` is asked every millisecond; the kill depends on
// where the run is, never on how long it took to get there.
bool kill_when(const std::vector<std::string>& args, const fs::path& log, pid_t* pid_out,
               const std::function<bool(pid_t)>& trigger, int& code) {
  const e2e::Child c = e2e::spawn(args, log.string());
  if (pid_out) *pid_out = c.pid;
  while (true) {
    int status = 0;
    if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
      code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return false;
    }
    if (trigger(c.pid)) {
      kill(c.pid, SIGKILL);
      code = e2e::wait_exit(c);
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

// The phase of progress.txt if this process wrote it.
std::optional<Phase> phase_of(const fs::path& dir, pid_t pid) {
  const std::optional<Progress> p = read_progress(dir);
  if (!p || p->pid != pid) return std::nullopt;
  return p->phase;
}

}  // namespace

TEST(Worker, KilledAtProgressPointsOverTheWholeRunWithOneTwoAndThreeThreadsEndsBitIdentical) {
  // Each process runs with 1, 2 or 3 threads in turn and is SIGKILLed at a point of its own
  // progress (progress.txt, run.log): while placing, while settling, right after settling, and
  // then one to three checkpoints or one snapshot after it started, until a process finishes.
  // The end: the same state, snapshot files and XDMF, byte for byte, as a run that never
  // stopped (on one thread).
  constexpr double kSnapshotEvery = 0.01;
  const auto args = [&](const fs::path& d, int threads) {
    std::vector<std::string> a = worker_args(d, kDuration);
    a.back() = std::to_string(threads);  // "--threads" is the last option
    a.insert(a.end(), {"--snapshot-interval", std::to_string(kSnapshotEvery)});
    return a;
  };
  const fs::path straight = fresh_dir("progress-kills-straight");
  ASSERT_EQ(e2e::wait_exit(e2e::spawn(args(straight, 1), (straight / "worker.out").string())), 0)
      << slurp(straight / "worker.out");
  expect_same_run(reference().final_state, newest(straight));

  const fs::path d = fresh_dir("progress-kills");
  const auto lines = [&](const std::string& word) { return e2e::count_of(slurp(d / kLogFile), word); };
  int kills = 0, kills_before_settled = 0, processes = 0, code = -1;
  bool finished = false;
  for (int k = 0; k < 40 && !finished; ++k, ++processes) {
    // Three threads (on a machine of two cores: slow) for a short process, one for the one that
    // settles the whole bed.
    const int threads = k == 1 ? 3 : k == 2 ? 1 : 1 + k % 3;
    const int checkpoints = lines("\ncheckpoint "), snapshots = lines("\nsnapshot "), settled = lines("\nsettled ");
    std::function<bool(pid_t)> trigger;
    if (k == 0) {
      trigger = [&](pid_t pid) { return phase_of(d, pid) == Phase::placing; };
    } else if (k == 1) {
      trigger = [&](pid_t pid) { return phase_of(d, pid) == Phase::settling; };
    } else if (k == 2) {
      trigger = [&](pid_t) { return lines("\nsettled ") > settled; };
    } else if (k % 4 == 3) {
      trigger = [&](pid_t) { return lines("\nsnapshot ") > snapshots; };
    } else {
      const int more = 1 + k % 3;
      trigger = [&, more](pid_t) { return lines("\ncheckpoint ") >= checkpoints + more; };
    }
    SCOPED_TRACE("process " + std::to_string(k) + ", " + std::to_string(threads) + " thread(s)");
    if (kill_when(args(d, threads), d / "worker.out", nullptr, trigger, code)) {
      EXPECT_EQ(code, 128 + SIGKILL);
      ++kills;
      kills_before_settled += lines("\nsettled ") == 0;
    } else {
      ASSERT_EQ(code, 0) << slurp(d / "worker.out");
      finished = true;
    }
  }
  ASSERT_TRUE(finished) << slurp(d / kLogFile);
  EXPECT_GE(kills, 8) << slurp(d / kLogFile);
  EXPECT_GE(kills_before_settled, 1) << "no process was killed while placing or settling:\n" << slurp(d / kLogFile);
  EXPECT_GE(e2e::count_of(slurp(d / kLogFile), "resumed from step"), 5);

  expect_same_run(newest(straight), newest(d));
  const std::vector<fs::path> want = list_snapshots(straight / "snapshots");
  ASSERT_EQ(want.size(), 7u);
  std::vector<std::string> want_names, got_names;
  for (const fs::path& f : want) want_names.push_back(f.filename().string());
  for (const fs::path& f : list_snapshots(d / "snapshots")) got_names.push_back(f.filename().string());
  ASSERT_EQ(got_names, want_names);
  for (const std::string& name : want_names)
    EXPECT_EQ(bytes_of(d / "snapshots" / name), bytes_of(straight / "snapshots" / name)) << name << " differs";
  EXPECT_EQ(slurp(d / "snapshots" / kXdmfSeriesFile), slurp(straight / "snapshots" / kXdmfSeriesFile));
}
