// The study runner around the workers: signals answered in every phase, `study status` live
// from the run directories, snapshots at requested times, `study plan`, and carrying an
// unfinished study to another machine (`study export` / `study import`).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "checkpoint.h"
#include "process.h"
#include "progress.h"
#include "run_dir.h"
#include "snapshot.h"
#include "study_helpers.h"
#include "sweep.h"

using namespace segwave;
using namespace segwave::e2e;
namespace fs = std::filesystem;

namespace {

std::string slurp_file(const fs::path& p) { return slurp(p.string()); }

// A run directory of the tiny drum whose bed never settles (the threshold is out of reach), so
// that its worker stays in the settling phase for minutes.
fs::path never_settling_run(const std::string& name) {
  const fs::path d = fs::path(SEGWAVE_TEST_TMP) / "phases" / (name + "-" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  SimulationParams p;
  p.drum.radius = 0.010;
  p.drum.length = 0.020;
  p.scene.n_total = 0;
  p.scene.settle_speed_fraction = 1e-30;
  p.scene.settle_max_time = 100;
  std::ofstream(d / kParamsFile) << canonical_text(p);
  return d;
}

std::vector<std::string> worker(const fs::path& d) {
  return {SEGWAVE_STUDY_BINARY, "worker", d.string(), "--duration", "0.05", "--threads", "1"};
}

std::optional<Progress> progress_of(const fs::path& d) { return read_progress(d); }

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

TEST(WorkerPhases, SignalsWhileSettlingAreAnsweredWithinTwoSecondsWithoutACheckpoint) {
  for (int sig : {SIGTERM, SIGINT, SIGUSR1}) {
    SCOPED_TRACE(sig);
    const fs::path d = never_settling_run("settling-" + std::to_string(sig));
    Child c = spawn(worker(d), (d / "worker.out").string());
    // Settling reports its progress: simulated time, the criterion and its threshold.
    ASSERT_TRUE(wait_until(60, [&] {
      const auto p = progress_of(d);
      return p && p->phase == Phase::settling && p->settle_time > 0;
    })) << slurp_file(d / "worker.out");
    const Progress p = *progress_of(d);
    EXPECT_GT(p.settle_value, 0);
    EXPECT_GT(p.settle_threshold, 0);
    EXPECT_EQ(p.pid, c.pid);
    const auto t0 = std::chrono::steady_clock::now();
    kill(c.pid, sig);
    int code = 0;
    const bool ended = wait_exit_for(c, 2.0, code);
    if (!ended) {
      kill(c.pid, SIGKILL);
      wait_exit(c);
    }
    ASSERT_TRUE(ended) << "not answered within 2 s";
    std::printf("signal %d answered while settling in %.3f s\n", sig, seconds_since(t0));
    EXPECT_EQ(code, 128 + sig) << slurp_file(d / "worker.out");
    EXPECT_TRUE(CheckpointStore(d).list().empty()) << "a half-settled bed was checkpointed";
    EXPECT_EQ(progress_of(d)->phase, Phase::interrupted);
    EXPECT_NE(slurp_file(d / kLogFile).find("interrupted while settling"), std::string::npos);
  }
}

TEST(WorkerPhases, AWorkerWaitingForTheRunLockAnswersASignalWithinTwoSeconds) {
  const fs::path d = never_settling_run("lock-wait");
  Child first = spawn(worker(d), (d / "first.out").string());
  ASSERT_TRUE(wait_until(60, [&] { return RunLock::held(d); }));
  Child second = spawn(worker(d), (d / "second.out").string());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // it waits for the lock now
  int code = 0;
  ASSERT_FALSE(wait_exit_for(second, 0.01, code)) << slurp_file(d / "second.out");
  kill(second.pid, SIGTERM);
  EXPECT_TRUE(wait_exit_for(second, 2.0, code)) << "not answered within 2 s";
  EXPECT_EQ(code, 128 + SIGTERM);
  kill(first.pid, SIGTERM);
  EXPECT_EQ(wait_exit(first), 128 + SIGTERM);
}

TEST(StudyStatus, AWorkerRunningOutsideTheManagerIsShownLive) {
  // Run directories made by an interrupted `study run`, then a worker started by hand (as on
  // another machine or by a Slurm task): `study status` shows what it does now.
  const fs::path d = study_dir("status-live", "settle_speed_fraction = 0.03",
                               "settle_speed_fraction = 1e-30\nsettle_max_time = 100");
  const Sweep sweep = load_sweep(d / "tiny.toml");
  ASSERT_EQ(study(d, {"status", (d / "tiny.toml").string()}, "none.out"), 2);  // no results yet
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string(), "--jobs", "1"}, (d / "run.out").string());
  ASSERT_TRUE(wait_until(60, [&] { return find_worker(d) > 0; }));
  kill(c.pid, SIGINT);
  ASSERT_EQ(wait_exit(c), 130) << slurp_file(d / "run.out");
  const fs::path run = sweep.output_dir / "runs" / sweep.runs[1].key;
  Child w = spawn(worker(run), (d / "worker.out").string());
  ASSERT_TRUE(wait_until(60, [&] {
    const auto p = progress_of(run);
    return p && p->phase == Phase::settling && p->pid == w.pid;
  }));
  ASSERT_EQ(study(d, {"status", (d / "tiny.toml").string()}, "status.out"), 0) << slurp_file(d / "status.out");
  const std::string status = slurp_file(d / "status.out");
  std::istringstream lines(status);
  std::string line;
  bool seen = false;
  while (std::getline(lines, line))
    if (line.rfind(sweep.runs[1].key, 0) == 0) {
      seen = true;
      EXPECT_NE(line.find(" settling "), std::string::npos) << status;
    } else if (line.rfind(sweep.runs[0].key, 0) == 0 || line.rfind(sweep.runs[2].key, 0) == 0) {
      EXPECT_EQ(line.find(" settling "), std::string::npos) << status;
    }
  EXPECT_TRUE(seen) << status;
  kill(w.pid, SIGTERM);
  EXPECT_EQ(wait_exit(w), 128 + SIGTERM);
  ASSERT_EQ(study(d, {"status", (d / "tiny.toml").string()}, "status.out"), 0);
  EXPECT_EQ(count_of(slurp_file(d / "status.out"), " settling "), 0) << slurp_file(d / "status.out");
}

TEST(StudyStatus, AHostileProgressFileIsReportedAndNeverEndsStatus) {
  const Reference& r = reference();
  const fs::path d = study_dir("status-hostile");
  fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
  const Sweep sweep = load_sweep(d / "tiny.toml");
  const fs::path run = sweep.output_dir / "runs" / sweep.runs[0].key;
  for (const std::string& hostile :
       {std::string("status = running\ntime = 1e999\n"), std::string(100000, '\xff'), std::string("\0\0\0", 3),
        std::string("step = 5\n")}) {
    std::ofstream(run / kProgressFile, std::ios::binary | std::ios::trunc) << hostile;
    ASSERT_EQ(study(d, {"status", (d / "tiny.toml").string()}, "status.out"), 0) << slurp_file(d / "status.out");
    const std::string status = slurp_file(d / "status.out");
    EXPECT_NE(status.find("progress unreadable: " + (run / kProgressFile).string()), std::string::npos) << status;
    EXPECT_EQ(count_of(status, " done "), 3) << "the run directory still says done:\n" << status;
  }
}

TEST(Snapshots, TheSweepFileAsksForSnapshotsAtGivenTimesOfChosenRatiosAndTheRunsAreUnchanged) {
  const Reference& r = reference();
  const fs::path d = study_dir("snapshot-times", "[sweep]",
                               "snapshot_times = [0.013, 0.0303, 0.05]\nsnapshot_ratios = [0.5]\n\n[sweep]");
  ASSERT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 0) << slurp_file(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);  // snapshots do not change the runs
  const Sweep sweep = load_sweep(d / "tiny.toml");
  for (std::size_t k = 0; k < sweep.runs.size(); ++k) {
    const fs::path snaps = sweep.output_dir / "runs" / sweep.runs[k].key / kSnapshotDir;
    if (sweep.runs[k].density_ratio != 0.5) {
      EXPECT_FALSE(fs::exists(snaps)) << "ratio " << sweep.runs[k].density_ratio << " wrote snapshots";
      continue;
    }
    const std::vector<fs::path> files = list_snapshots(snaps);
    ASSERT_EQ(files.size(), 3u);
    const SimulationState final_state =
        read_checkpoint(CheckpointStore(sweep.output_dir / "runs" / sweep.runs[k].key).list().back());
    const double dt = final_state.time / static_cast<double>(final_state.step);
    for (std::size_t j = 0; j < 3; ++j) {
      const double t = std::vector<double>{0.013, 0.0303, 0.05}[j];
      const Snapshot s = read_snapshot(files[j]);
      EXPECT_EQ(s.step, std::llround(t / dt)) << files[j];
      EXPECT_NEAR(s.time, t, dt) << "snapshot within one step of the time asked for";
    }
    EXPECT_TRUE(fs::exists(snaps / kXdmfSeriesFile));
  }
}

TEST(StudyPlan, ListsEveryRunsCostAndNamesAnAbsurdOne) {
  const fs::path d = study_dir("plan", "density_ratio = [0.5, 1.0, 2.0]", "density_ratio = [1e-9, 0.5, 2.0]");
  ASSERT_EQ(study(d, {"plan", (d / "tiny.toml").string()}), 0) << slurp_file(d / "study.out");
  const std::string plan = slurp_file(d / "study.out");
  for (const char* column : {"dt [s]", "binding", "particles", "steps", "particle-st.", "est. wall"})
    EXPECT_NE(plan.find(column), std::string::npos) << column << "\n" << plan;
  EXPECT_NE(plan.find("small-small"), std::string::npos) << plan;
  EXPECT_NE(plan.find("core-hours"), std::string::npos) << plan;
  EXPECT_NE(plan.find("from a calibration just now"), std::string::npos) << plan;
  const Sweep sweep = load_sweep(d / "tiny.toml");
  EXPECT_NE(plan.find("warning: run " + sweep.runs[0].key + " (ratio 1e-09, replica 0) is estimated at"),
            std::string::npos)
      << plan;
  EXPECT_EQ(count_of(plan, "warning: run "), 1) << plan;
  EXPECT_FALSE(fs::exists(d / "tiny-results")) << "study plan created the output directory";
  // `study run` says so before it starts (then it is stopped: that run would take days).
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string()}, (d / "run.out").string());
  ASSERT_TRUE(wait_until(60, [&] { return slurp_file(d / "run.out").find("started run") != std::string::npos; }));
  kill(c.pid, SIGTERM);
  EXPECT_EQ(wait_exit(c), 128 + SIGTERM) << slurp_file(d / "run.out");
  const std::string run = slurp_file(d / "run.out");
  const std::size_t warned = run.find("warning: run " + sweep.runs[0].key + " (ratio 1e-09, replica 0)");
  EXPECT_NE(warned, std::string::npos) << run;
  EXPECT_LT(warned, run.find("started run")) << run;
}

TEST(StudyPlan, StudyRunPrintsTheTotalFirstAndAfterwardsUsesTheRunsRecordedSpeeds) {
  const Reference& r = reference();
  const std::string out = slurp_file(r.dir / "study.out");
  EXPECT_EQ(out.rfind("plan: 3 run(s) to do, ", 0), 0u) << out;
  const fs::path d = study_dir("plan-after");
  fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
  ASSERT_EQ(study(d, {"plan", (d / "tiny.toml").string()}), 0);
  const std::string plan = slurp_file(d / "study.out");
  EXPECT_NE(plan.find("from the median speed recorded by 3 of this study's runs"), std::string::npos) << plan;
  EXPECT_NE(plan.find("plan: all 3 runs are done"), std::string::npos) << plan;
}

TEST(ExportImport, AnUnfinishedStudyCarriedToAFreshOutputDirectoryEndsIdentically) {
  const Reference& r = reference();
  // Machine A: the study interrupted while its runs rotate, then exported.
  const fs::path a = study_dir("export-a");
  Child c = spawn({SEGWAVE_STUDY_BINARY, "run", (a / "tiny.toml").string()}, (a / "run.out").string());
  const Sweep sweep_a = load_sweep(a / "tiny.toml");
  ASSERT_TRUE(wait_until(60, [&] {
    for (const RunSpec& run : sweep_a.runs)
      if (const auto p = read_progress(sweep_a.output_dir / "runs" / run.key); p && p->phase == Phase::running)
        return true;
    return false;
  }));
  kill(c.pid, SIGINT);
  const int code = wait_exit(c);
  ASSERT_TRUE(code == 130 || code == 0) << slurp_file(a / "run.out");
  ASSERT_EQ(study(a, {"export", (a / "tiny.toml").string(), (a / "carried").string()}), 0) << slurp_file(a / "study.out");
  EXPECT_NE(slurp_file(a / "study.out").find("exported tiny to"), std::string::npos) << slurp_file(a / "study.out");
  // Only the newest checkpoint of each run travels.
  for (const auto& e : fs::directory_iterator(a / "carried" / "runs")) EXPECT_LE(CheckpointStore(e.path()).list().size(), 1u);
  EXPECT_EQ(study(a, {"export", (a / "tiny.toml").string(), (a / "carried").string()}), 2) << "overwrote an export";

  // Machine B: a fresh directory with the same sweep file; import, run, the same results.
  const fs::path b = study_dir("export-b");
  fs::rename(a / "carried", b / "carried");
  ASSERT_EQ(study(b, {"import", (b / "tiny.toml").string(), (b / "carried").string()}), 0) << slurp_file(b / "study.out");
  ASSERT_EQ(study(b, {"run", (b / "tiny.toml").string()}), 0) << slurp_file(b / "study.out");
  EXPECT_EQ(all_queries(b), r.queries);
  // A second import does not go back behind what B has done since.
  ASSERT_EQ(study(b, {"export", (b / "tiny.toml").string(), (b / "again").string()}), 0);
  ASSERT_EQ(study(b, {"import", (b / "tiny.toml").string(), (b / "carried").string()}), 0) << slurp_file(b / "study.out");
  EXPECT_NE(slurp_file(b / "study.out").find("imported 0 run(s)"), std::string::npos) << slurp_file(b / "study.out");
  EXPECT_EQ(all_queries(b), r.queries);
}

TEST(ExportImport, AnExportOfAnotherSweepIsRefusedAndNothingIsImported) {
  const Reference& r = reference();
  const fs::path a = study_dir("export-other");
  fs::copy(r.dir / "tiny-results", a / "tiny-results", fs::copy_options::recursive);
  ASSERT_EQ(study(a, {"export", (a / "tiny.toml").string(), (a / "carried").string()}), 0) << slurp_file(a / "study.out");
  const fs::path b = study_dir("import-other", "[drum]", "[drum]\nomega = 2.0");  // other runs
  EXPECT_EQ(study(b, {"import", (b / "tiny.toml").string(), (a / "carried").string()}), 2);
  EXPECT_NE(slurp_file(b / "study.out").find("is not a run of"), std::string::npos) << slurp_file(b / "study.out");
  EXPECT_FALSE(fs::exists(b / "tiny-results")) << "a refused import touched the output directory";
  EXPECT_EQ(study(b, {"import", (b / "tiny.toml").string(), (b / "nothing-here").string()}), 2);
}
