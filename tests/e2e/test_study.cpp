// The study manager as a user drives it: `study run SWEEP`, interrupted at any moment and run
// again, gives the same results to the last digit; `study reindex` rebuilds them exactly.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <thread>

#include <sqlite3.h>

#include "process.h"
#include "study_helpers.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) { return e2e::slurp(p.string()); }
using e2e::all_queries;
using e2e::find_worker;
using e2e::reference;
using e2e::Reference;
using e2e::study;
using e2e::study_dir;

}  // namespace

TEST(Study, RunsEverySweepRunAndAnswersTheQueries) {
  const Reference& r = reference();
  EXPECT_NE(r.queries.find("density_ratio,q_inf,q_inf_stderr,runs,q_excess_inf,"), std::string::npos) << r.queries;
  EXPECT_NE(r.queries.find("t,z_front,penetration,replica,run_key,"), std::string::npos);
  EXPECT_NE(r.queries.find("t,z,q,replica,run_key,"), std::string::npos);
  EXPECT_NE(r.queries.find("t,kinetic_energy,"), std::string::npos);
  EXPECT_NE(slurp(r.dir / "study.out").find("all 3 runs done"), std::string::npos) << slurp(r.dir / "study.out");
  EXPECT_EQ(study(r.dir, {"status", (r.dir / "tiny.toml").string()}, "status.out"), 0);
  const std::string status = slurp(r.dir / "status.out");
  EXPECT_EQ(std::count(status.begin(), status.end(), '\n'), 4) << status;  // header + 3 runs
  EXPECT_EQ(status.find("pending"), std::string::npos) << status;
}

TEST(Study, ManagerKilledAtThreeMomentsAndRestartedGivesIdenticalResults) {
  // The manager is SIGKILLed at points of the study's progress, not after wall-clock times
  // (which depend on the machine's load): while a worker settles, after one and after two more
  // checkpoints, and once a run is done.
  const Reference& r = reference();
  const fs::path d = study_dir("killed");
  const std::string sweep = (d / "tiny.toml").string();
  const auto logs = [&] {
    std::string all;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(d / "tiny-results" / "runs", ec)) all += slurp(e.path() / "run.log");
    return all;
  };
  const auto settling = [&] {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(d / "tiny-results" / "runs", ec))
      if (e2e::count_of(slurp(e.path() / "progress.txt"), "status = settling") > 0) return true;
    return false;
  };
  int kills = 0;
  for (int k = 0; k < 4; ++k) {
    const int checkpoints = e2e::count_of(logs(), "\ncheckpoint "), done = e2e::count_of(logs(), "\ndone: ");
    const std::function<bool()> trigger = [&, k] {
      if (k == 0) return settling();
      if (k == 3) return e2e::count_of(logs(), "\ndone: ") > done;
      return e2e::count_of(logs(), "\ncheckpoint ") >= checkpoints + k;
    };
    e2e::Child c = e2e::spawn({SEGWAVE_STUDY_BINARY, "run", sweep}, (d / "killed.out").string());
    int code = 0;
    bool ended = false;
    while (!(ended = e2e::wait_exit_for(c, 0.001, code)) && !trigger()) {
    }
    if (ended) break;  // finished before this kill
    kill(c.pid, SIGKILL);  // the manager dies at once; its workers checkpoint and stop
    e2e::wait_exit(c);
    ++kills;
    // The next manager waits for the old workers' run locks anyway; waiting here keeps each
    // attempt's trigger to the attempt's own progress.
    ASSERT_TRUE(e2e::wait_until(30, [&] { return e2e::find_workers(d).empty(); }));
  }
  EXPECT_EQ(kills, 4) << slurp(d / "killed.out");
  ASSERT_EQ(study(d, {"run", sweep}), 0) << slurp(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}

TEST(Study, SigintStopsCleanlyWith130AndTheSameCommandFinishesIdentically) {
  const Reference& r = reference();
  const fs::path d = study_dir("sigint");
  const std::string sweep = (d / "tiny.toml").string();
  e2e::Child c = e2e::spawn({SEGWAVE_STUDY_BINARY, "run", sweep}, (d / "first.out").string());
  // Once a worker has written a checkpoint while rotating: the study is far from done.
  ASSERT_TRUE(e2e::wait_until(60, [&] {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(d / "tiny-results" / "runs", ec))
      if (e2e::count_of(slurp(e.path() / "run.log"), "\ncheckpoint ") > 0) return true;
    return false;
  }));
  kill(c.pid, SIGINT);
  const int code = e2e::wait_exit(c);
  EXPECT_EQ(code, 130) << slurp(d / "first.out");
  EXPECT_NE(slurp(d / "first.out").find("interrupted"), std::string::npos) << slurp(d / "first.out");
  ASSERT_EQ(study(d, {"run", sweep}), 0) << slurp(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}

TEST(Study, ReindexReproducesEveryQueryOutputExactly) {
  const Reference& r = reference();
  const fs::path d = study_dir("reindex");
  fs::copy(r.dir, d, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  fs::remove(d / "tiny-results" / "results.sqlite");
  fs::remove(d / "tiny-results" / "results.sqlite-wal");
  fs::remove(d / "tiny-results" / "results.sqlite-shm");
  ASSERT_EQ(study(d, {"reindex", (d / "tiny.toml").string()}), 0) << slurp(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}

TEST(Study, QueriesOfACopiedResultsDatabaseAloneEqualThoseOfItsSweep) {
  const Reference& r = reference();
  const fs::path d = study_dir("copied");
  fs::copy(r.dir / "tiny-results", d / "paper", fs::copy_options::recursive);  // no sweep file beside it
  EXPECT_EQ(all_queries(d, d / "paper"), r.queries);
  EXPECT_EQ(all_queries(d, d / "paper" / "results.sqlite"), r.queries);
  EXPECT_EQ(study(d, {"query", "front", (d / "paper").string(), "--ratio", "0.7"}, "bad.out"), 2);
  EXPECT_NE(slurp(d / "bad.out").find("--ratio = 0.7: not a density ratio of " + (d / "paper" / "results.sqlite").string() +
                                      " (0.5, 1, 2)"),
            std::string::npos)
      << slurp(d / "bad.out");
  // The run list with status, machine-readable, of the sweep and of the copy alike.
  ASSERT_EQ(study(d, {"query", "status", (r.dir / "tiny.toml").string(), "--format", "csv"}, "status.out"), 0);
  const std::string status = slurp(d / "status.out");
  EXPECT_EQ(status.rfind("key,density_ratio,replica,status,", 0), 0u) << status;
  EXPECT_EQ(std::count(status.begin(), status.end(), '\n'), 4) << status;  // header + 3 runs
  EXPECT_EQ(std::count(status.begin(), status.end(), ','), 4 * 12) << status;
  EXPECT_NE(status.find(",done,"), std::string::npos) << status;
  ASSERT_EQ(study(d, {"query", "status", (d / "paper").string(), "--format", "csv"}, "status-copy.out"), 0);
  EXPECT_EQ(slurp(d / "status-copy.out"), status);
  EXPECT_EQ(study(d, {"query", "fig2", (d / "nowhere").string() + ".sqlite"}, "missing.out"), 2);
  EXPECT_NE(slurp(d / "missing.out").find("no results database at"), std::string::npos) << slurp(d / "missing.out");
}

TEST(Study, AddingARatioToAFinishedSweepRunsOnlyThatRatio) {
  const Reference& r = reference();
  const fs::path d = study_dir("added", "density_ratio = [0.5, 1.0, 2.0]", "density_ratio = [0.5, 1.0, 2.0, 3.0]");
  fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
  ASSERT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 0) << slurp(d / "study.out");
  const std::string out = slurp(d / "study.out");
  const std::regex started("started run");
  EXPECT_EQ(std::distance(std::sregex_iterator(out.begin(), out.end(), started), std::sregex_iterator()), 1) << out;
  EXPECT_NE(out.find("ratio 3,"), std::string::npos) << out;
}

TEST(Study, BadSweepIsExit2AndLeavesResultsUntouched) {
  const Reference& r = reference();
  const fs::path d = study_dir("bad", "duration = 0.05", "duraton = 0.05");
  fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
  const auto before = fs::last_write_time(d / "tiny-results" / "results.sqlite");
  EXPECT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 2);
  const std::string err = slurp(d / "study.out");
  EXPECT_NE(err.find("duraton"), std::string::npos) << err;
  EXPECT_NE(err.find("duration"), std::string::npos) << err;  // the suggestion
  EXPECT_EQ(fs::last_write_time(d / "tiny-results" / "results.sqlite"), before);
}

TEST(Study, UnwritableOutputDirectoryIsExit2) {
  // A path through a plain file can never be created, whoever runs the test (root included).
  const fs::path d = study_dir("unwritable", "output = \"tiny-results\"", "output = \"blocker/tiny-results\"");
  std::ofstream(d / "blocker") << "a file, not a directory\n";
  EXPECT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 2);
  const std::string err = slurp(d / "study.out");
  EXPECT_NE(err.find("blocker/tiny-results"), std::string::npos) << err;
  EXPECT_EQ(slurp(d / "blocker"), "a file, not a directory\n");
}

TEST(Study, DatabaseOfANewerSchemaIsExit2AndUntouched) {
  const fs::path d = study_dir("newer-schema");
  fs::create_directories(d / "tiny-results");
  const fs::path file = d / "tiny-results" / "results.sqlite";
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE future(x); PRAGMA user_version = 99;", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  const std::string before = slurp(file);
  EXPECT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 2);
  const std::string err = slurp(d / "study.out");
  EXPECT_NE(err.find("schema version 99"), std::string::npos) << err;
  EXPECT_EQ(slurp(file), before);
  EXPECT_FALSE(fs::exists(d / "tiny-results" / "runs")) << "nothing may be created next to it either";
}

TEST(Study, AFailingRunKeepsItsErrorAndTheOthersStillRun) {
  // An overlap limit no contact can meet: every run stops with a blow-up error at its first
  // contact; the manager records each failure and still runs the others.
  const fs::path d = study_dir("failing", "[run]", "[numerics]\nblowup_overlap_fraction = 1e-9\n\n[run]");
  EXPECT_EQ(study(d, {"run", (d / "tiny.toml").string()}), 1) << slurp(d / "study.out");
  EXPECT_EQ(study(d, {"status", (d / "tiny.toml").string()}, "status.out"), 0);
  const std::string status = slurp(d / "status.out");
  const std::regex failed(" failed ");
  EXPECT_EQ(std::distance(std::sregex_iterator(status.begin(), status.end(), failed), std::sregex_iterator()), 3)
      << status;
  EXPECT_NE(status.find("blew up"), std::string::npos) << status;
}

TEST(Study, AWorkerKilledBehindTheManagersBackIsResumed) {
  const Reference& r = reference();
  const fs::path d = study_dir("dead-worker");
  e2e::Child c = e2e::spawn({SEGWAVE_STUDY_BINARY, "run", (d / "tiny.toml").string()}, (d / "study.out").string());
  pid_t victim = -1;
  for (int k = 0; k < 2000 && victim < 0; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    victim = find_worker(d);
  }
  ASSERT_GT(victim, 0) << "no worker appeared";
  // Killed once it has written a checkpoint while rotating (it is still far from done).
  const auto run_of = [&] {
    const std::string cmd = slurp("/proc/" + std::to_string(victim) + "/cmdline");
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(d / "tiny-results" / "runs", ec))
      if (cmd.find(e.path().string()) != std::string::npos) return e.path();
    return fs::path();
  };
  const fs::path run = run_of();
  ASSERT_FALSE(run.empty());
  ASSERT_TRUE(e2e::wait_until(60, [&] { return e2e::count_of(slurp(run / "run.log"), "\ncheckpoint ") > 0; }));
  kill(victim, SIGKILL);
  EXPECT_EQ(e2e::wait_exit(c), 0) << slurp(d / "study.out");
  EXPECT_NE(slurp(d / "study.out").find("died (signal 9); resuming it"), std::string::npos) << slurp(d / "study.out");
  EXPECT_EQ(all_queries(d), r.queries);
}
