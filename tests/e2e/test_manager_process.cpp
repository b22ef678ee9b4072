// The manager and its worker processes under what a real system does to them: signals to the
// whole process group or cgroup, a launcher that ignores SIGCHLD, a second manager, a database
// deleted under a running one, a worker stopped from outside, an executable replaced by a
// rebuild, a checkpoint of another build.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <filesystem>
#include <fstream>
#include <thread>

#include "checkpoint.h"
#include "cli_util.h"
#include "database.h"
#include "process.h"
#include "progress.h"
#include "run_dir.h"
#include "snapshot.h"
#include "shared_fs.h"
#include "study_lock.h"
#include "study_helpers.h"
#include "sweep.h"
#include "version.h"

using namespace segwave;
using namespace segwave::e2e;
namespace fs = std::filesystem;

namespace {

std::string slurp_file(const fs::path& p) { return slurp(p.string()); }

std::vector<fs::path> run_dirs(const fs::path& d) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(d / "tiny-results" / "runs", ec)) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

// Run directories whose worker is past settling (progress.txt says running).
std::vector<fs::path> running(const fs::path& d) {
  std::vector<fs::path> out;
  for (const fs::path& r : run_dirs(d))
    if (const auto p = read_progress(r); p && p->phase == Phase::running) out.push_back(r);
  return out;
}

// Pid of the worker of one run directory (-1 if none).
pid_t worker_of(const fs::path& run_dir) {
  for (pid_t pid : find_workers(run_dir.parent_path()))
    if (slurp_file("/proc/" + std::to_string(pid) + "/cmdline").find(run_dir.string()) != std::string::npos) return pid;
  return -1;
}

std::string status_of(const fs::path& d) {
  EXPECT_EQ(study(d, {"status", (d / "tiny.toml").string()}, "status.out"), 0) << slurp_file(d / "status.out");
  return slurp_file(d / "status.out");
}

}  // namespace

TEST(ManagerSignals, RepeatedSigtermsToTheManagerAndEveryWorkerStillCheckpointEachRun) {
  // As systemd or a Slurm cancel does: SIGTERM to every process of the study, several times
  // (the manager forwards one more). Any number of SIGTERMs means "checkpoint and stop".
  const Reference& r = reference();
  const fs::path d = study_dir("group-sigterm");
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string()}, (d / "first.out").string(), {},
                  {.new_process_group = true});
  ASSERT_TRUE(wait_until(60, [&] { return !running(d).empty(); })) << slurp_file(d / "first.out");
  const std::vector<fs::path> signalled = running(d);
  std::vector<pid_t> pids;
  for (const fs::path& run : signalled) pids.push_back(worker_of(run));
  for (int round = 0; round < 3; ++round) {
    kill(-c.pid, SIGTERM);
    for (pid_t pid : pids)
      if (pid > 0) kill(pid, SIGTERM);
  }
  EXPECT_EQ(wait_exit(c), 128 + SIGTERM) << slurp_file(d / "first.out");
  int interrupted = 0;
  for (const fs::path& run : signalled) {
    const std::string log = slurp_file(run / kLogFile);
    const bool done = log.find("\ndone: ") != std::string::npos;  // finished before the signal
    EXPECT_TRUE(done || log.find("interrupted: SIGTERM") != std::string::npos) << run << ":\n" << log;
    interrupted += !done;
  }
  EXPECT_GE(interrupted, 1);
  ASSERT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 0) << slurp_file(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}

TEST(ManagerSignals, OnlyASecondSigintSigquitOrTheStopTimeoutKillsAWorkerThatDoesNotAnswer) {
  // A worker that cannot answer (stopped with SIGSTOP) keeps a stopping manager waiting until
  // one of these three; SIGTERM alone never kills it.
  struct Case {
    std::vector<int> signals;
    std::vector<std::string> extra;
    int code;
    std::string said;
  };
  const std::vector<Case> cases = {
      {{SIGINT, SIGINT}, {}, 128 + SIGINT, "second SIGINT"},
      {{SIGQUIT}, {}, 128 + SIGQUIT, "SIGQUIT"},
      {{SIGTERM, SIGTERM}, {"--stop-timeout", "1"}, 128 + SIGTERM, "--stop-timeout"},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.said);
    const fs::path d = study_dir("force-" + std::to_string(k.code) + "-" + std::to_string(k.signals.size()));
    std::vector<std::string> args = {SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string()};
    args.insert(args.end(), k.extra.begin(), k.extra.end());
    Child c = spawn(args, (d / "first.out").string());
    ASSERT_TRUE(wait_until(60, [&] { return find_worker(d) > 0; }));
    const pid_t stuck = find_worker(d);
    kill(stuck, SIGSTOP);
    for (int sig : k.signals) {
      kill(c.pid, sig);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (k.extra.empty()) {
      // Not before the force: after a SIGTERM alone the manager would still be waiting.
    } else {
      int code = 0;
      EXPECT_FALSE(wait_exit_for(c, 0.5, code)) << "gave up before the timeout";
    }
    int code = 0;
    ASSERT_TRUE(wait_exit_for(c, 20, code)) << slurp_file(d / "first.out");
    EXPECT_EQ(code, k.code) << slurp_file(d / "first.out");
    EXPECT_NE(slurp_file(d / "first.out").find(k.said), std::string::npos) << slurp_file(d / "first.out");
    EXPECT_TRUE(wait_until(5, [&] { return kill(stuck, 0) != 0; })) << "the stopped worker is still there";
  }
  // And SIGTERM alone: the manager waits for the stopped worker; it finishes once it may go on.
  const fs::path d = study_dir("term-waits");
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string()}, (d / "first.out").string());
  ASSERT_TRUE(wait_until(60, [&] { return find_worker(d) > 0; }));
  const pid_t stuck = find_worker(d);
  kill(stuck, SIGSTOP);
  for (int k = 0; k < 5; ++k) kill(c.pid, SIGTERM);
  int code = 0;
  EXPECT_FALSE(wait_exit_for(c, 1.5, code)) << slurp_file(d / "first.out");
  kill(stuck, SIGCONT);
  ASSERT_TRUE(wait_exit_for(c, 60, code));
  EXPECT_EQ(code, 128 + SIGTERM) << slurp_file(d / "first.out");
  EXPECT_NE(slurp_file(d / "first.out").find("every worker checkpointed"), std::string::npos);
}

TEST(ManagerProcess, SigchldIgnoredByTheLauncherDoesNotHangTheManager) {
  const Reference& r = reference();
  const fs::path d = study_dir("sigchld");
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string()}, (d / "study.out").string(), {},
                  {.ignore_sigchld = true});
  int code = -1;
  const bool ended = wait_exit_for(c, 20 * r.wall_seconds + 30, code);
  if (!ended) {
    kill(c.pid, SIGKILL);
    wait_exit(c);
  }
  ASSERT_TRUE(ended) << "the manager hung:\n" << slurp_file(d / "study.out");
  EXPECT_EQ(code, 0) << slurp_file(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}

TEST(ManagerProcess, ASecondManagerIsRefusedBeforeItTouchesTheDatabase) {
  const fs::path d = study_dir("second-manager");
  fs::create_directories(d / "tiny-results");
  // The test holds the study lock as a running manager would.
  const int fd = ::open((d / "tiny-results" / "study.lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  EXPECT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 2);
  EXPECT_NE(slurp_file(d / "study.out").find("another `study` process"), std::string::npos)
      << slurp_file(d / "study.out");
  EXPECT_FALSE(fs::exists(d / "tiny-results" / "results.sqlite")) << "the refused manager created a database";
  EXPECT_FALSE(fs::exists(d / "tiny-results" / "runs"));
  ::close(fd);
}

TEST(ManagerProcess, DatabaseDeletedUnderARunningManagerIsRebuiltFromTheRunDirectories) {
  const Reference& r = reference();
  const fs::path d = study_dir("db-deleted");
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string()}, (d / "study.out").string());
  ASSERT_TRUE(wait_until(60, [&] { return !running(d).empty(); })) << slurp_file(d / "study.out");
  for (const char* f : {"results.sqlite", "results.sqlite-wal", "results.sqlite-shm"})
    fs::remove(d / "tiny-results" / f);
  EXPECT_EQ(wait_exit(c), 0) << slurp_file(d / "study.out");
  EXPECT_NE(slurp_file(d / "study.out").find("was deleted or replaced while this manager ran"), std::string::npos)
      << slurp_file(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}

TEST(ManagerProcess, AWorkerStoppedFromOutsideIsInterruptedNotFailedAndContinuesNextTime) {
  const Reference& r = reference();
  const fs::path d = study_dir("outside-stop");
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string()}, (d / "first.out").string());
  ASSERT_TRUE(wait_until(60, [&] { return !running(d).empty(); })) << slurp_file(d / "first.out");
  const fs::path victim = running(d).front();
  const pid_t pid = worker_of(victim);
  ASSERT_GT(pid, 0);
  kill(pid, SIGTERM);  // an administrator, not the manager
  const int code = wait_exit(c);
  const std::string out = slurp_file(d / "first.out");
  if (slurp_file(victim / kLogFile).find("interrupted: SIGTERM") == std::string::npos) {
    GTEST_SKIP() << "the worker had finished before the signal";  // (not seen in practice: it is sent at once)
  }
  EXPECT_EQ(code, 1) << out;
  EXPECT_NE(out.find("was stopped from outside (SIGTERM)"), std::string::npos) << out;
  EXPECT_EQ(out.find("FAILED"), std::string::npos) << out;
  const std::string status = status_of(d);
  EXPECT_EQ(count_of(status, " interrupted "), 1) << status;
  EXPECT_EQ(count_of(status, " failed "), 0) << status;
  EXPECT_FALSE(fs::exists(victim / kFailedFile));
  ASSERT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 0) << slurp_file(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}

TEST(ManagerProcess, TheFailureShownIsTheCurrentAttemptsNotAnOlderOneFromTheLog) {
  const fs::path d = study_dir("old-error");
  // Run directories whose worker.log holds an error of an earlier attempt.
  const Sweep sweep = load_sweep(d / "tiny.toml");
  for (const RunSpec& run : sweep.runs) {
    const fs::path dir = sweep.output_dir / "runs" / run.key;
    prepare_run_dir(dir, run.params);
    std::ofstream(dir / kWorkerLogFile) << "study worker: error: an old failure of an earlier attempt\n";
  }
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string(), "--max-retries", "0"},
                  (d / "study.out").string());
  ASSERT_TRUE(wait_until(60, [&] { return find_worker(d) > 0; }));
  kill(find_worker(d), SIGKILL);
  EXPECT_EQ(wait_exit(c), 1) << slurp_file(d / "study.out");
  const std::string status = status_of(d);
  EXPECT_NE(status.find("worker killed by signal 9 (SIGKILL)"), std::string::npos) << status;
  EXPECT_EQ(status.find("an old failure"), std::string::npos) << status;
}

TEST(ManagerProcess, WorkersStartedAfterTheExecutableIsReplacedRunTheManagersOwnBuild) {
  // A rebuild while a study runs replaces the file at the executable's path; workers started
  // afterwards must still be the manager's build.
  const Reference& r = reference();
  const fs::path d = study_dir("replaced-exe");
  fs::create_directories(d / "bin");
  const fs::path exe = d / "bin" / "study";
  fs::copy_file(SEGWAVE_STUDY_BINARY, exe);
  Child c = spawn({exe.string(), "run", (d / "tiny.toml").string(), "--jobs", "1"}, (d / "study.out").string());
  ASSERT_TRUE(wait_until(60, [&] { return find_worker(d) > 0; }));
  const fs::path impostor = d / "bin" / "study.new";
  std::ofstream(impostor) << "#!/bin/sh\necho impostor >> " << (d / "impostor-ran").string() << "\nexit 7\n";
  fs::permissions(impostor, fs::perms::owner_all);
  fs::rename(impostor, exe);  // as a linker or `install` does
  EXPECT_EQ(wait_exit(c), 0) << slurp_file(d / "study.out");
  EXPECT_FALSE(fs::exists(d / "impostor-ran")) << "a worker ran the replaced file";
  EXPECT_EQ(all_queries(d), r.queries);
}

TEST(WorkerBuild, ACheckpointOfAnotherBuildIsRefusedUnlessAllowedAndThenContinues) {
  const Reference& r = reference();
  const fs::path d = study_dir("other-build");
  fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
  const Sweep sweep = load_sweep(d / "tiny.toml");
  const fs::path run = sweep.output_dir / "runs" / sweep.runs.front().key;
  const std::vector<fs::path> files = CheckpointStore(run).list();
  ASSERT_GE(files.size(), 2u);
  // Its newest checkpoint but one, rewritten as another build's; the newer ones removed.
  const fs::path resume_from = files[files.size() - 2];
  ASSERT_EQ(wait_exit(spawn({SEGWAVE_AS_OTHER_BUILD, resume_from.string(), (d / "other.h5").string()},
                            (d / "as_other_build.out").string())),
            0)
      << slurp_file(d / "as_other_build.out");
  for (const fs::path& f : files) fs::remove(f);
  fs::rename(d / "other.h5", resume_from);
  const std::vector<std::string> worker = {SEGWAVE_STUDY_BINARY, "worker", run.string(), "--duration",
                                           "0.05", "--checkpoint-interval", "0.01", "--threads", "1"};
  EXPECT_EQ(wait_exit(spawn(worker, (d / "worker.out").string())), 2);
  const std::string refused = slurp_file(d / "worker.out");
  EXPECT_NE(refused.find("git commit 0123456789ab-other / "), std::string::npos) << refused;
  EXPECT_NE(refused.find("build flags \"Release -O0 -DOTHER_BUILD\""), std::string::npos) << refused;
  EXPECT_NE(refused.find("--allow-version-change"), std::string::npos) << refused;
  EXPECT_EQ(CheckpointStore(run).list(), std::vector<fs::path>{resume_from}) << "the refused worker wrote something";
  CheckpointInfo before;
  read_checkpoint(resume_from, std::nullopt, &before);
  std::vector<std::string> allowed = worker;
  allowed.push_back("--allow-version-change");
  ASSERT_EQ(wait_exit(spawn(allowed, (d / "worker.out").string())), 0) << slurp_file(d / "worker.out");
  // The run's cost adds the resumed process's wall time to what the checkpoint recorded; a
  // resumed run does not settle again.
  CheckpointInfo after;
  read_checkpoint(CheckpointStore(run).list().back(), std::nullopt, &after);
  EXPECT_GT(before.cost.wall_seconds, 0.0);
  EXPECT_GT(after.cost.wall_seconds, before.cost.wall_seconds);
  EXPECT_EQ(after.cost.settle_wall_seconds, before.cost.settle_wall_seconds);
  EXPECT_EQ(after.git_commit, engine_git_commit());
  EXPECT_NE(slurp_file(run / kLogFile).find("resuming anyway (--allow-version-change)"), std::string::npos);
  // The state itself was never changed: the run ends as the reference's did.
  ASSERT_EQ(study(d, {"reindex", (d / "tiny.toml").string()}), 0) << slurp_file(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}

// The database records who wrote each run and what it cost, from the run's own checkpoint: a
// reindex by another process (another build, later, elsewhere) must not relabel the runs.
TEST(WorkerBuild, TheDatabaseRecordsEachRunsWriterAndCostFromItsCheckpointNotTheIngester) {
  const Reference& r = reference();
  const fs::path d = study_dir("provenance");
  fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
  const Sweep sweep = load_sweep(d / "tiny.toml");
  char host[256] = {};
  ASSERT_EQ(gethostname(host, sizeof host - 1), 0);
  const auto rows = [&] { return db::Database(sweep.output_dir / "results.sqlite", db::OpenMode::read_only).runs(); };
  std::vector<db::RunRow> first = rows();
  ASSERT_EQ(first.size(), sweep.runs.size());
  for (const db::RunRow& row : first) {
    SCOPED_TRACE(row.key);
    EXPECT_EQ(row.git_commit, engine_git_commit());
    EXPECT_EQ(row.build_flags, engine_build_flags());
    EXPECT_EQ(row.host, host);
    EXPECT_EQ(row.threads, 1);  // tiny.toml: threads = 1
    EXPECT_GT(row.settle_wall_seconds, 0.0);
    EXPECT_GT(row.wall_seconds, row.settle_wall_seconds);
    // particle-steps/s of the rotating phase, from the same checkpoint: steps x particles over
    // the wall time less settling (to rounding).
    const fs::path run = sweep.output_dir / "runs" / row.key;
    const SimulationState s = read_checkpoint(CheckpointStore(run).list().back());
    const double expected = static_cast<double>(s.step) * static_cast<double>(s.size()) /
                            (row.wall_seconds - row.settle_wall_seconds);
    EXPECT_NEAR(row.particle_steps_per_s, expected, 1e-9 * expected);
  }
  // One run's checkpoints rewritten as another build's (cost and host kept); reindex.
  const fs::path run0 = sweep.output_dir / "runs" / sweep.runs.front().key;
  for (const fs::path& f : CheckpointStore(run0).list()) {
    ASSERT_EQ(wait_exit(spawn({SEGWAVE_AS_OTHER_BUILD, f.string(), (d / "other.h5").string()},
                              (d / "as_other_build.out").string())),
              0)
        << slurp_file(d / "as_other_build.out");
    fs::rename(d / "other.h5", f);
  }
  ASSERT_EQ(study(d, {"reindex", (d / "tiny.toml").string()}), 0) << slurp_file(d / "study.out");
  const std::vector<db::RunRow> second = rows();
  ASSERT_EQ(second.size(), first.size());
  for (std::size_t k = 0; k < second.size(); ++k) {
    SCOPED_TRACE(second[k].key);
    const bool rewritten = second[k].key == sweep.runs.front().key;
    EXPECT_EQ(second[k].git_commit, rewritten ? "0123456789ab-other" : engine_git_commit());
    EXPECT_EQ(second[k].build_flags, rewritten ? "Release -O0 -DOTHER_BUILD" : engine_build_flags());
    EXPECT_EQ(second[k].wall_seconds, first[k].wall_seconds) << "the reindex changed the recorded wall time";
    EXPECT_EQ(second[k].settle_wall_seconds, first[k].settle_wall_seconds);
    EXPECT_EQ(second[k].host, first[k].host);
  }
}

TEST(SharedFileSystem, AStudyUsedFromAnotherHostIsRefusedUntilTakenOver) {
  // The output directory "on NFS" (the test hook stands in for statfs), last used from another
  // host: every command that would open its database is refused, touching nothing, until one
  // takes it over.
  const Reference& r = reference();
  const fs::path d = study_dir("other-host");
  fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
  const fs::path out = d / "tiny-results";
  std::ofstream(out / kStudyHostFile) << "login9.cluster\n";
  const std::string sweep = (d / "tiny.toml").string();
  const std::vector<std::string> nfs = {"SEGWAVE_TEST_FS_TYPE=0x6969"};
  const auto command = [&](std::vector<std::string> args) {
    args.insert(args.begin(), SEGWAVE_STUDY_BINARY);
    fs::remove(d / "cmd.out");
    return wait_exit(spawn(args, (d / "cmd.out").string(), nfs));
  };
  const std::string database = slurp_file(out / "results.sqlite");
  const auto db_time = fs::last_write_time(out / "results.sqlite");
  const bool had_wal = fs::exists(out / "results.sqlite-wal");
  const std::string wal = slurp_file(out / "results.sqlite-wal");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"run", sweep}, {"status", sweep}, {"reindex", sweep}, {"query", "fig2", sweep},
        {"query", "fig2", out.string()}, {"plan", sweep}}) {
    SCOPED_TRACE(args.front() + " " + args.back());
    EXPECT_EQ(command(args), 2) << slurp_file(d / "cmd.out");
    const std::string said = slurp_file(d / "cmd.out");
    EXPECT_NE(said.find("is on a network file system (nfs), and this study is used from host login9.cluster"),
              std::string::npos)
        << said;
    EXPECT_NE(said.find("--take-over"), std::string::npos) << said;
  }
  EXPECT_EQ(slurp_file(out / "results.sqlite"), database);
  EXPECT_EQ(fs::last_write_time(out / "results.sqlite"), db_time);
  EXPECT_EQ(fs::exists(out / "results.sqlite-wal"), had_wal);
  EXPECT_EQ(slurp_file(out / "results.sqlite-wal"), wal);
  EXPECT_EQ(slurp_file(out / kStudyHostFile), "login9.cluster\n");
  // Taken over: the same answers as before, and this host from now on.
  ASSERT_EQ(command({"query", "fig2", sweep, "--format", "csv", "--take-over"}), 0) << slurp_file(d / "cmd.out");
  EXPECT_NE(slurp_file(d / "cmd.out").find("taken over from host login9.cluster"), std::string::npos);
  EXPECT_EQ(command({"status", sweep}), 0) << slurp_file(d / "cmd.out");
  EXPECT_EQ(slurp_file(out / kStudyHostFile), host_tag() + "\n");
  EXPECT_EQ(all_queries(d), r.queries);
}

namespace {

// The pids of the processes of a study now: the manager and its workers.
std::vector<pid_t> study_processes(pid_t manager, const fs::path& d) {
  std::vector<pid_t> pids = {manager};
  for (pid_t w : find_workers(d)) pids.push_back(w);
  return pids;
}

// As a cgroup kill does (systemd's KillMode=control-group, the OOM killer, a node's job
// cleanup): every process of the study SIGKILLed at once, nobody checkpoints. The manager is
// frozen first, so that it cannot start a worker or see one die in between; workers lead
// process groups of their own, so each group is killed.
void kill_the_whole_study(pid_t manager, const fs::path& d) {
  kill(manager, SIGSTOP);
  for (pid_t pid : study_processes(manager, d)) {
    kill(-pid, SIGKILL);
    kill(pid, SIGKILL);
  }
}

}  // namespace

TEST(ManagerSignals, TheWholeStudyKilledAtOnceAtProgressPointsAcrossThreadCountsResumesIdentically) {
  // `study run` with snapshots, killed with all its workers at three points of its progress
  // (a worker settling; two checkpoints later; a run done and another under way), each attempt
  // with another thread count; then run to the end, two runs at a time. Every query, every
  // run's final state and every snapshot equal those of a study that ran once, uninterrupted.
  const auto with_snapshots = [](const std::string& name) {
    const fs::path d =
        study_dir(name, "checkpoint_interval = 0.01", "checkpoint_interval = 0.01\nsnapshot_interval = 0.01");
    fs::create_directories(d / "tiny-results");
    return d;
  };
  // The plan's speed calibration is not what this test is about, and costs seconds per thread
  // count: a cached one for this host, build and thread count stands in.
  const auto calibrated = [](const fs::path& d, int threads) {
    std::ofstream(d / "tiny-results" / "speed-calibration.txt")
        << "host = " << host_name() << "\nbuild = " << engine_git_commit() << " " << engine_build_flags()
        << "\nthreads = " << threads << "\nparticle_steps_per_s = 1e7\n";
  };
  const fs::path straight = with_snapshots("whole-kill-straight");
  calibrated(straight, 1);
  ASSERT_EQ(study(straight, {"run", (straight / "tiny.toml").string(), "--threads", "1"}), 0)
      << slurp_file(straight / "study.out");
  ASSERT_NE(slurp_file(straight / "study.out").find("at 1e+07 particle-steps/s"), std::string::npos)
      << "the cached calibration was not used:\n" << slurp_file(straight / "study.out");

  const fs::path d = with_snapshots("whole-kill");
  const std::string sweep = (d / "tiny.toml").string();
  const auto log_count = [&](const std::string& word) {
    int n = 0;
    for (const fs::path& run : run_dirs(d)) n += count_of(slurp_file(run / kLogFile), word);
    return n;
  };
  const auto settling_now = [&] {
    for (const fs::path& run : run_dirs(d))
      if (const auto p = read_progress(run); p && p->phase == Phase::settling && kill(static_cast<pid_t>(p->pid), 0) == 0)
        return true;
    return false;
  };
  const auto one_done_one_under_way = [&] {
    int done = 0, under_way = 0;
    for (const fs::path& run : run_dirs(d)) {
      const std::string log = slurp_file(run / kLogFile);
      done += log.find("\ndone: ") != std::string::npos;
      under_way += log.find("\ndone: ") == std::string::npos && count_of(log, "\ncheckpoint ") > 0;
    }
    return done >= 1 && under_way >= 1;
  };
  // One run at a time: three threads on two cores are slow enough already.
  const int threads[3] = {3, 2, 1};
  int kills = 0;
  for (int k = 0; k < 3; ++k) {
    const int checkpoints = log_count("\ncheckpoint ");
    const std::function<bool()> trigger =
        k == 0   ? std::function<bool()>(settling_now)
        : k == 1 ? std::function<bool()>([&] { return log_count("\ncheckpoint ") >= checkpoints + 2; })
                 : std::function<bool()>(one_done_one_under_way);
    SCOPED_TRACE("attempt " + std::to_string(k) + ", " + std::to_string(threads[k]) + " thread(s)");
    calibrated(d, threads[k]);
    Child c = spawn({SEGWAVE_STUDY_BINARY, "run", sweep, "--jobs", "1", "--threads", std::to_string(threads[k])},
                    (d / "killed.out").string(), {}, {.new_process_group = true});
    int code = 0;
    bool ended = false;
    while (!(ended = wait_exit_for(c, 0.001, code)) && !trigger()) {
    }
    if (ended) {
      ADD_FAILURE() << "the study ended before its kill: " << slurp_file(d / "killed.out");
      break;
    }
    kill_the_whole_study(c.pid, d);
    EXPECT_EQ(wait_exit(c), 128 + SIGKILL);
    ASSERT_TRUE(wait_until(10, [&] { return find_workers(d).empty(); })) << "a worker survived the kill";
    ++kills;
  }
  EXPECT_EQ(kills, 3);
  calibrated(d, 1);
  ASSERT_EQ(study(d, {"run", sweep, "--jobs", "2", "--threads", "1"}), 0) << slurp_file(d / "study.out");
  EXPECT_GE(log_count("\nresumed from step "), 2);  // from checkpoints the killed workers left
  EXPECT_EQ(all_queries(d), all_queries(straight));
  const std::vector<fs::path> runs = run_dirs(d);
  ASSERT_EQ(runs.size(), 3u);
  for (const fs::path& run : runs) {
    const fs::path twin = straight / "tiny-results" / "runs" / run.filename();
    SCOPED_TRACE(run.filename().string());
    std::vector<std::string> warnings;
    const std::string key = run.filename().string();
    const auto a = CheckpointStore(run).load_newest(key, warnings);
    const auto b = CheckpointStore(twin).load_newest(key, warnings);
    ASSERT_TRUE(a && b);
    EXPECT_EQ(a->step, b->step);
    EXPECT_EQ(state_hash(*a), state_hash(*b));
    std::vector<std::string> names, want;
    for (const fs::path& f : list_snapshots(run / kSnapshotDir)) names.push_back(f.filename().string());
    for (const fs::path& f : list_snapshots(twin / kSnapshotDir)) want.push_back(f.filename().string());
    ASSERT_EQ(names, want);
    EXPECT_EQ(want.size(), 6u);  // t = 0, 0.01, ..., 0.05 s
    for (const std::string& name : want)
      EXPECT_EQ(slurp_file(run / kSnapshotDir / name), slurp_file(twin / kSnapshotDir / name)) << name << " differs";
    EXPECT_EQ(slurp_file(run / kSnapshotDir / kXdmfSeriesFile), slurp_file(twin / kSnapshotDir / kXdmfSeriesFile));
  }
}
