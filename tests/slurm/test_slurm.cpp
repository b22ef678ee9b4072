// `study run --executor slurm` against a real single-node Slurm (slurm_cluster.h), started once
// for all the cases of this program: a tiny sweep gives the local executor's query outputs to
// the last byte; a task requeued mid-run and one sent the preemption signal resume to identical
// results; `study run` again while tasks are queued submits nothing; a failing task is reported
// failed with its log while the others finish; bad input is exit 2 with nothing submitted.
// None of these may skip: a missing Slurm is a failure (the fixture throws).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include "checkpoint.h"
#include "process.h"
#include "progress.h"
#include "run_dir.h"
#include "slurm_cluster.h"
#include "study_helpers.h"
#include "sweep.h"

using namespace segwave;
using namespace segwave::e2e;
namespace fs = std::filesystem;

namespace {

SlurmCluster* g_cluster = nullptr;

class SlurmEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    const auto t0 = std::chrono::steady_clock::now();
    cluster_ = std::make_unique<SlurmCluster>();  // throws: every test then fails, none skips
    g_cluster = cluster_.get();
    std::printf("[slurm] single-node cluster up in %.1f s (%s)\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), cluster_->dir().c_str());
  }
  void TearDown() override {
    const auto t0 = std::chrono::steady_clock::now();
    g_cluster = nullptr;
    cluster_.reset();
    std::printf("[slurm] cluster stopped in %.1f s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }

 private:
  std::unique_ptr<SlurmCluster> cluster_;
};

const auto* const g_environment = ::testing::AddGlobalTestEnvironment(new SlurmEnvironment);

const SlurmCluster& cluster() {
  if (!g_cluster) throw std::runtime_error("the Slurm test cluster did not start (see above)");
  return *g_cluster;
}

std::string slurp_file(const fs::path& p) { return slurp(p.string()); }

std::string array_of(const fs::path& d, const std::string& submission = "0001") {
  std::string id = slurp_file(d / "tiny-results" / "slurm" / submission / "job_id");
  while (!id.empty() && id.back() == '\n') id.pop_back();
  return id;
}

struct QueueLine {
  std::string task, state, reason;
};
std::vector<QueueLine> queue() {
  std::vector<QueueLine> out;
  std::istringstream in(cluster().command({"squeue", "-h", "-r", "-o", "%i|%T|%r"}));
  for (std::string line; std::getline(in, line);) {
    const auto a = line.find('|'), b = line.find('|', a + 1);
    if (a != std::string::npos && b != std::string::npos)
      out.push_back({line.substr(0, a), line.substr(a + 1, b - a - 1), line.substr(b + 1)});
  }
  return out;
}

// A requeued task waits for its begin time (Slurm holds it back for about two minutes); the
// test lets it start after 3 s. Not at once: slurmd refuses to launch a job whose credential is
// from the second in which the previous launch's was revoked ("Job credential revoked"), and
// the task would end FAILED without running.
void release_requeued() {
  static std::map<std::string, std::chrono::steady_clock::time_point> held_since;
  const auto now = std::chrono::steady_clock::now();
  for (const QueueLine& q : queue()) {
    if (q.state != "PENDING" || q.reason != "BeginTime") {
      held_since.erase(q.task);
      continue;
    }
    const auto it = held_since.emplace(q.task, now).first;
    if (now - it->second > std::chrono::seconds(3)) {
      cluster().command({"scontrol", "update", "JobId=" + q.task, "StartTime=now"});
      held_since.erase(it);
    }
  }
}

bool wait_queue_empty(double seconds) {
  return wait_until(seconds, [] {
    release_requeued();
    return queue().empty();
  });
}

// slurmctld hands finished tasks to the accounting database a little later: waits (at most
// 60 s) until sacct knows `tasks` tasks of the array as ended.
void wait_accounted(const std::string& array, int tasks) {
  wait_until(60, [&] {
    const std::string out =
        cluster().command({"sacct", "-X", "-n", "-P", "-j", array, "-o", "JobID,State"});
    int ended = 0;
    std::istringstream in(out);
    for (std::string line; std::getline(in, line);)
      ended += line.find("COMPLETED") != std::string::npos || line.find("FAILED") != std::string::npos;
    return ended >= tasks;
  });
}

// study_dir's tiny study with runs of `duration` simulated seconds instead of 0.05 (longer runs
// leave time to requeue and signal them while they rotate).
fs::path longer_study(const std::string& name, const std::string& duration) {
  return study_dir(name, "duration = 0.05", "duration = " + duration);
}

// `study status` of the study in d, also written to `keep` when given.
std::string status_of(const fs::path& d) {
  EXPECT_EQ(study(d, {"status", (d / "tiny.toml").string()}, "status.out"), 0) << slurp_file(d / "status.out");
  return slurp_file(d / "status.out");
}

std::string queries_of(const fs::path& d, const std::vector<std::vector<std::string>>& queries) {
  std::string out;
  for (std::vector<std::string> q : queries) {
    q.insert(q.begin() + 2, (d / "tiny.toml").string());
    EXPECT_EQ(study(d, q, "query.out"), 0) << slurp_file(d / "query.out");
    out += slurp_file(d / "query.out");
  }
  return out;
}

}  // namespace

TEST(Slurm, ATinySweepSubmittedAndFinishedGivesQueryOutputsIdenticalToTheLocalExecutor) {
  const Reference& r = reference();
  const fs::path d = study_dir("slurm-tiny");
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(study(d, {"run", (d / "tiny.toml").string(), "--executor", "slurm", "--wait", "--slurm-poll", "1"}), 0)
      << slurp_file(d / "study.out");
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string out = slurp_file(d / "study.out");
  EXPECT_NE(out.find("slurm: submitted job array"), std::string::npos) << out;
  EXPECT_NE(out.find("all 3 runs done"), std::string::npos) << out;
  EXPECT_EQ(count_of(out, "started run"), 3) << out;
  EXPECT_EQ(all_queries(d), r.queries);
  // The manifest was written before the submission and names every task's run.
  const Sweep sweep = load_sweep(d / "tiny.toml");
  const std::string manifest = slurp_file(d / "tiny-results" / "slurm" / "0001" / "manifest.tsv");
  for (std::size_t k = 0; k < sweep.runs.size(); ++k)
    EXPECT_NE(manifest.find(std::to_string(k) + "\t" + sweep.runs[k].key + "\t"), std::string::npos) << manifest;
  const std::string sbatch = slurp_file(d / "tiny-results" / "slurm" / "0001" / "sbatch.txt");
  for (const char* option : {"--array=0-2%2", "--requeue", "--open-mode=append", "--signal=B:USR1@120", "--time="})
    EXPECT_NE(sbatch.find(option), std::string::npos) << option << " missing in " << sbatch;
  // `study status` shows Slurm's states beside segwave's, and sacct's lines.
  wait_accounted(array_of(d), 3);
  const std::string status = status_of(d);
  EXPECT_EQ(count_of(status, " done "), 3) << status;
  EXPECT_EQ(count_of(status, " COMPLETED (0:0)"), 3) << status;
  EXPECT_NE(status.find("sacct:"), std::string::npos) << status;
  std::ofstream(fs::path(SEGWAVE_TEST_TMP).parent_path() / "slurm-closing-note.txt")
      << "$ study run tiny.toml --executor slurm --wait   (" << seconds << " s)\n"
      << out << "\n$ study status tiny.toml\n"
      << status;
  std::printf("%s", status.c_str());
}

TEST(Slurm, ATaskRequeuedMidRunAndOneSentThePreemptionSignalResumeToIdenticalResults) {
  // The local executor's results for the same longer runs are the reference.
  const fs::path local = longer_study("slurm-requeue-local", "0.2");
  ASSERT_EQ(study(local, {"run", (local / "tiny.toml").string()}), 0) << slurp_file(local / "study.out");
  const std::string expected = all_queries(local);

  const fs::path d = longer_study("slurm-requeue", "0.2");
  ASSERT_EQ(study(d, {"run", (d / "tiny.toml").string(), "--executor", "slurm"}), 0) << slurp_file(d / "study.out");
  const std::string array = array_of(d);
  ASSERT_FALSE(array.empty()) << slurp_file(d / "study.out");
  const Sweep sweep = load_sweep(d / "tiny.toml");
  // Each of tasks 0 and 1 is hit after its run has written an interval checkpoint (it is
  // rotating, far from its end): task 0 requeued, task 1 sent the time-limit signal.
  const auto mid_run = [&](int task) {
    const fs::path run = sweep.output_dir / "runs" / sweep.runs[task].key;
    const std::vector<fs::path> files = CheckpointStore(run).list();
    return files.size() >= 2;  // the settled bed and one interval checkpoint
  };
  bool requeued = false, signalled = false;
  ASSERT_TRUE(wait_until(120, [&] {
    if (!requeued && mid_run(0)) {
      cluster().command({"scontrol", "requeue", array + "_0"});
      requeued = true;
    }
    if (!signalled && mid_run(1)) {
      cluster().command({"scancel", "--batch", "--signal=USR1", array + "_1"});
      signalled = true;
    }
    return requeued && signalled;
  }));
  ASSERT_TRUE(wait_queue_empty(240)) << cluster().command({"squeue"});
  const fs::path run0 = sweep.output_dir / "runs" / sweep.runs[0].key, run1 = sweep.output_dir / "runs" / sweep.runs[1].key;
  EXPECT_NE(slurp_file(run0 / kLogFile).find("interrupted: SIGTERM"), std::string::npos) << slurp_file(run0 / kLogFile);
  EXPECT_NE(slurp_file(run1 / kLogFile).find("interrupted: SIGUSR1"), std::string::npos) << slurp_file(run1 / kLogFile);
  EXPECT_NE(slurp_file(run1 / kWorkerLogFile).find("requeueing task " + array + "_1"), std::string::npos)
      << slurp_file(run1 / kWorkerLogFile);
  for (const fs::path& run : {run0, run1})
    EXPECT_NE(slurp_file(run / kLogFile).find("resumed from step"), std::string::npos) << slurp_file(run / kLogFile);
  // Workers never write the database: `study status` ingests the run directories.
  const std::string status = status_of(d);
  EXPECT_EQ(count_of(status, " done "), 3) << status;
  EXPECT_EQ(all_queries(d), expected);
}

TEST(Slurm, StudyRunAgainWhileTasksAreQueuedSubmitsNothingNew) {
  const Reference& r = reference();
  const fs::path d = study_dir("slurm-again");
  const std::vector<std::string> run = {"run", (d / "tiny.toml").string(), "--executor", "slurm", "--jobs", "1"};
  ASSERT_EQ(study(d, run), 0) << slurp_file(d / "study.out");
  const std::string array = array_of(d);
  ASSERT_EQ(study(d, run, "again.out"), 0) << slurp_file(d / "again.out");
  const std::string again = slurp_file(d / "again.out");
  // Unless all three had finished in between (not seen: one task runs at a time, for seconds).
  EXPECT_NE(again.find("already queued or running; not submitted again"), std::string::npos) << again;
  EXPECT_NE(again.find("nothing new to submit"), std::string::npos) << again;
  EXPECT_FALSE(fs::exists(d / "tiny-results" / "slurm" / "0002")) << again;
  for (const QueueLine& q : queue()) EXPECT_EQ(q.task.rfind(array + "_", 0), 0u) << q.task;
  // Nor does the local executor take runs that wait in the queue.
  EXPECT_EQ(study(d, {"run", (d / "tiny.toml").string()}, "local.out"), 2) << slurp_file(d / "local.out");
  EXPECT_NE(slurp_file(d / "local.out").find("task(s) in the Slurm queue"), std::string::npos)
      << slurp_file(d / "local.out");
  // A third `study run`, with --wait: still nothing new; it watches the queued tasks to the end.
  std::vector<std::string> wait = run;
  wait.insert(wait.end(), {"--wait", "--slurm-poll", "1"});
  ASSERT_EQ(study(d, wait, "wait.out"), 0) << slurp_file(d / "wait.out");
  EXPECT_FALSE(fs::exists(d / "tiny-results" / "slurm" / "0002"));
  EXPECT_EQ(all_queries(d), r.queries);
  // And once everything is done, another run submits nothing either.
  ASSERT_EQ(study(d, run, "done.out"), 0) << slurp_file(d / "done.out");
  EXPECT_NE(slurp_file(d / "done.out").find("nothing new to submit"), std::string::npos) << slurp_file(d / "done.out");
}

TEST(Slurm, AFailingTaskIsReportedFailedWithItsLogWhileTheOthersFinish) {
  const Reference& r = reference();
  // Every run writes a snapshot at t = 0.01 s; run 1 cannot (a file stands where its snapshot
  // directory goes), so its worker fails there, mid-run, with an error in its log.
  const fs::path d = study_dir("slurm-failing", "[sweep]", "snapshot_times = [0.01]\n\n[sweep]");
  const Sweep sweep = load_sweep(d / "tiny.toml");
  const fs::path bad = sweep.output_dir / "runs" / sweep.runs[1].key;
  prepare_run_dir(bad, sweep.runs[1].params);
  std::ofstream(bad / kSnapshotDir) << "not a directory\n";
  EXPECT_EQ(study(d, {"run", (d / "tiny.toml").string(), "--executor", "slurm", "--wait", "--slurm-poll", "1"}), 1)
      << slurp_file(d / "study.out");
  const std::string out = slurp_file(d / "study.out");
  EXPECT_NE(out.find("FAILED run " + sweep.runs[1].key), std::string::npos) << out;
  EXPECT_NE(out.find("1 run(s) failed"), std::string::npos) << out;
  wait_accounted(array_of(d), 3);
  const std::string status = status_of(d);
  EXPECT_EQ(count_of(status, " done "), 2) << status;
  EXPECT_EQ(count_of(status, " failed "), 1) << status;
  EXPECT_NE(status.find("error: study worker: "), std::string::npos) << status;
  EXPECT_NE(status.find((bad / kSnapshotDir).string()), std::string::npos) << status;
  EXPECT_NE(status.find("FAILED (1:0)"), std::string::npos) << status;
  EXPECT_NE(status.find("logs: " + (bad / kWorkerLogFile).string()), std::string::npos) << status;
  EXPECT_NE(status.find("task-1.out"), std::string::npos) << status;
  // The others' results are the local executor's.
  const std::vector<std::vector<std::string>> others = {{"query", "front", "--ratio", "0.5", "--format", "csv"},
                                                       {"query", "profile", "--ratio", "2", "--format", "csv"}};
  EXPECT_EQ(queries_of(d, others), queries_of(r.dir, others));
}

TEST(Slurm, BadInputIsExit2WithAClearMessageAndNothingSubmitted) {
  const Reference& r = reference();
  const std::size_t queued_before = queue().size();
  struct Case {
    std::string name;
    std::vector<std::string> args, env;
    std::string said;
  };
  const std::vector<Case> cases = {
      {"no-sbatch", {}, {"PATH=/nonexistent"}, "no `sbatch` on PATH"},
      {"partition", {"--partition", "nosuchpartition"}, {}, "--partition = \"nosuchpartition\""},
      {"time-limit", {"--time", "2-00:00:00"}, {}, "sbatch refuses these options"},
      {"cpus", {"--slurm-arg=--cpus-per-task=4096"}, {}, "sbatch refuses these options"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    // A finished study: its results must stay as they are.
    const fs::path d = study_dir("slurm-bad-" + c.name);
    fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
    const auto before = fs::last_write_time(d / "tiny-results" / "results.sqlite");
    std::vector<std::string> args = {SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string(), "--executor", "slurm"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    fs::remove(d / "bad.out");
    EXPECT_EQ(wait_exit(spawn(args, (d / "bad.out").string(), c.env)), 2) << slurp_file(d / "bad.out");
    EXPECT_NE(slurp_file(d / "bad.out").find(c.said), std::string::npos) << slurp_file(d / "bad.out");
    EXPECT_NE(slurp_file(d / "bad.out").find("nothing submitted"), std::string::npos) << slurp_file(d / "bad.out");
    EXPECT_FALSE(fs::exists(d / "tiny-results" / "slurm"));
    EXPECT_EQ(fs::last_write_time(d / "tiny-results" / "results.sqlite"), before);
  }
  EXPECT_EQ(queue().size(), queued_before);
}
