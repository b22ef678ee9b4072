// The study manager as a user drives it: `study run SWEEP`, interrupted at any moment and run
// again, gives the same results to the last digit; `study reindex` rebuilds them exactly.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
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

#include "checkpoint.h"
#include "run_dir.h"
#include "process.h"
#include "shared_fs.h"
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

// Issue 14, defect 7: reindex opened the old file first, so a damaged header ("is not an SQLite
// database", exit 2) stopped the one command meant to repair it. It must rebuild without
// reading the old file (only its first 100 bytes, to refuse what must not be replaced).
TEST(Study, ReindexRepairsADatabaseWhoseHeaderOrPagesAreDamaged) {
  const Reference& r = reference();
  struct Damage {
    const char* name;
    const char* replaced;  // what reindex must say the old file was
    std::function<void(const fs::path&)> apply;
  };
  const auto overwrite = [](const fs::path& f, std::size_t at, std::size_t n, char byte) {
    std::fstream io(f, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(static_cast<std::streamoff>(at));
    const std::string bytes(n, byte);
    io.write(bytes.data(), static_cast<std::streamsize>(n));
  };
  const std::vector<Damage> damages = {
      {"zeroed-header", "replaced not an SQLite database", [&](const fs::path& f) { overwrite(f, 0, 100, '\0'); }},
      {"junk", "replaced not an SQLite database",
       [](const fs::path& f) {
         std::ofstream out(f, std::ios::binary | std::ios::trunc);
         for (int i = 0; i < 20000; ++i) out.put(static_cast<char>((i * 7919 + 13) % 251));
       }},
      {"truncated", "replaced not an SQLite database", [](const fs::path& f) { fs::resize_file(f, 50); }},
      {"empty", "replaced an empty file", [](const fs::path& f) { fs::resize_file(f, 0); }},
      // The header intact, the pages after it overwritten: SQLite would call it malformed.
      {"pages", "replaced a segwave results database of schema version 3",
       [&](const fs::path& f) { overwrite(f, 100, static_cast<std::size_t>(fs::file_size(f)) - 100, 'x'); }},
  };
  for (const Damage& damage : damages) {
    SCOPED_TRACE(damage.name);
    const fs::path d = study_dir(std::string("repair-") + damage.name);
    fs::copy(r.dir, d, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
    const fs::path file = d / "tiny-results" / "results.sqlite";
    // The copy's write-ahead log folded into the file first (the last connection's close deletes
    // it), so that the damage below is all of the old database.
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "PRAGMA wal_checkpoint(TRUNCATE);", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
    ASSERT_FALSE(fs::exists(file.string() + "-wal"));
    damage.apply(file);
    // A stale write-ahead log of the old file (junk) must not be applied to the new one.
    std::ofstream(file.string() + "-wal", std::ios::binary) << std::string(4096, '\x5a');
    // A reindex killed on this host left its temporary database (its pid is dead: removed); one
    // of another host may be a live reindex there (kept).
    const pid_t dead = fork();
    if (dead == 0) _exit(0);
    ASSERT_GT(dead, 0);
    ASSERT_EQ(waitpid(dead, nullptr, 0), dead);
    const std::string mine = file.string() + ".rebuild.tmp-" + host_tag() + "-" + std::to_string(dead);
    const std::string theirs = file.string() + ".rebuild.tmp-elsewhere-1";
    for (const std::string& f : {mine, mine + "-wal", theirs}) std::ofstream(f) << "left over\n";
    EXPECT_EQ(study(d, {"query", "fig2", (d / "tiny.toml").string()}, "before.out"), 2)
        << "the damage must be one that the queries refuse: " << slurp(d / "before.out");
    ASSERT_EQ(study(d, {"reindex", (d / "tiny.toml").string()}), 0) << slurp(d / "study.out");
    EXPECT_NE(slurp(d / "study.out").find(damage.replaced), std::string::npos) << slurp(d / "study.out");
    EXPECT_FALSE(fs::exists(file.string() + "-wal"));
    EXPECT_EQ(all_queries(d), r.queries);
    EXPECT_FALSE(fs::exists(mine));
    EXPECT_FALSE(fs::exists(mine + "-wal"));
    EXPECT_EQ(slurp(theirs), "left over\n");
    fs::remove(theirs);
    for (const auto& e : fs::directory_iterator(d / "tiny-results"))
      EXPECT_EQ(e.path().filename().string().find(".rebuild"), std::string::npos) << "left behind: " << e.path();
  }
}

// What reindex must not replace: a segwave database of a newer schema (upgrade segwave) and
// another program's SQLite database (move it away). Refused with exit 2, byte for byte untouched.
TEST(Study, ReindexRefusesANewerSchemaOrAnotherProgramsDatabaseUntouched) {
  const Reference& r = reference();
  const struct {
    const char* name;
    const char* sql;
    const char* message;
  } cases[] = {
      {"newer", "PRAGMA application_id = 1397184342; PRAGMA user_version = 99;", "schema version 99"},
      {"foreign", "PRAGMA application_id = 12345; PRAGMA user_version = 1;", "another program's SQLite database"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path d = study_dir(std::string("reindex-refused-") + c.name);
    fs::copy(r.dir, d, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
    const fs::path file = d / "tiny-results" / "results.sqlite";
    fs::remove(file);
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE future(x); INSERT INTO future VALUES (42);", nullptr, nullptr, nullptr),
              SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, c.sql, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
    const std::string before = slurp(file);
    const auto listing = [&] {
      std::string names;
      for (const auto& e : fs::directory_iterator(d / "tiny-results")) names += e.path().filename().string() + "\n";
      return names;
    };
    const std::string files = listing();
    EXPECT_EQ(study(d, {"reindex", (d / "tiny.toml").string()}), 2);
    const std::string err = slurp(d / "study.out");
    EXPECT_NE(err.find(c.message), std::string::npos) << err;
    EXPECT_NE(err.find(file.string()), std::string::npos) << "the message names the file: " << err;
    EXPECT_EQ(slurp(file), before);
    EXPECT_EQ(listing(), files) << "nothing created or removed beside it";
  }
}

// Issue 14, defect 10: reindex skipped damaged checkpoints without a word. It names each one and
// what it used instead, and the run's row says where it really is.
TEST(Study, ReindexNamesEveryDamagedCheckpointItSkips) {
  const Reference& r = reference();
  const fs::path d = study_dir("reindex-damaged-checkpoint");
  fs::copy(r.dir, d, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  std::vector<fs::path> runs;
  for (const auto& e : fs::directory_iterator(d / "tiny-results" / "runs")) runs.push_back(e.path());
  std::sort(runs.begin(), runs.end());
  ASSERT_EQ(runs.size(), 3u);
  const std::vector<fs::path> files = CheckpointStore(runs[0]).list();
  ASSERT_GE(files.size(), 2u) << "the tiny study keeps an earlier checkpoint to fall back to";
  const fs::path damaged = files.back();
  {
    std::fstream io(damaged, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(static_cast<std::streamoff>(fs::file_size(damaged) / 2));
    io.write("DAMAGED!", 8);
  }
  ASSERT_EQ(study(d, {"reindex", (d / "tiny.toml").string()}), 0) << slurp(d / "study.out");
  const std::string out = slurp(d / "study.out");
  EXPECT_NE(out.find("warning: checkpoint " + damaged.string() + " is damaged ("), std::string::npos) << out;
  EXPECT_NE(out.find("using the previous one"), std::string::npos) << out;
  EXPECT_NE(out.find("1 damaged checkpoint(s) skipped"), std::string::npos) << out;
  // The run is back at its previous checkpoint: interrupted, the other two done.
  ASSERT_EQ(study(d, {"query", "status", (d / "tiny.toml").string(), "--format", "csv"}, "status.out"), 0);
  const std::string status = slurp(d / "status.out");
  EXPECT_EQ(e2e::count_of(status, ",done,"), 2) << status;
  EXPECT_EQ(e2e::count_of(status, ",interrupted,"), 1) << status;
  EXPECT_NE(status.find(runs[0].filename().string() + ","), std::string::npos) << status;
  // An undamaged study reindexes without a warning.
  const fs::path clean = study_dir("reindex-clean");
  fs::copy(r.dir, clean, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  ASSERT_EQ(study(clean, {"reindex", (clean / "tiny.toml").string()}), 0);
  EXPECT_EQ(slurp(clean / "study.out").find("warning"), std::string::npos) << slurp(clean / "study.out");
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

TEST(Study, ReplicasAddedToAFinishedSweepRunAfterEveryPointHasOneAndTheOldRunsStayDone) {
  // The finished tiny study (0.5, 1, 2; one replica each), then a ratio and a second replica of
  // 0.5 and of the new ratio: three runs to do. Breadth first over the replicas, one at a time:
  // ratio 3's first replica, then the second replicas in the sweep's order.
  const Reference& r = reference();
  const fs::path d = study_dir("more-replicas", "density_ratio = [0.5, 1.0, 2.0]",
                               "density_ratio = [0.5, 1.0, 2.0, 3.0]\nmore_replicas = 1\nmore_replicas_at = [3, 0.5]");
  fs::copy(r.dir / "tiny-results", d / "tiny-results", fs::copy_options::recursive);
  ASSERT_EQ(study(d, {"run", (d / "tiny.toml").string(), "--jobs", "1"}), 0) << slurp(d / "study.out");
  const std::string out = slurp(d / "study.out");
  std::vector<std::string> started;
  const std::regex line("started run [0-9a-f]{16} \\((ratio [0-9.]+, replica [0-9]+)\\)");
  for (auto it = std::sregex_iterator(out.begin(), out.end(), line); it != std::sregex_iterator(); ++it)
    started.push_back((*it)[1]);
  EXPECT_EQ(started, (std::vector<std::string>{"ratio 3, replica 0", "ratio 0.5, replica 1", "ratio 3, replica 1"}))
      << out;
  // The runs that were done are the same runs, not run again: their rows as before.
  ASSERT_EQ(study(d, {"query", "status", (d / "tiny.toml").string(), "--format", "csv"}, "status.out"), 0);
  const std::string status = slurp(d / "status.out");
  EXPECT_EQ(std::count(status.begin(), status.end(), '\n'), 1 + 6) << status;
  EXPECT_EQ(std::count(status.begin(), status.end(), ',') / 12 - 1, 6) << status;
  for (const char* ratio_replica : {",0.5,0,done,", ",0.5,1,done,", ",1,0,done,", ",2,0,done,", ",3,0,done,", ",3,1,done,"})
    EXPECT_NE(status.find(ratio_replica), std::string::npos) << ratio_replica << "\n" << status;
  // The reference's three runs keep their keys (more replicas change no run key).
  ASSERT_EQ(study(d, {"query", "status", (r.dir / "tiny.toml").string(), "--format", "csv"}, "ref-status.out"), 0);
  std::istringstream ref(slurp(d / "ref-status.out"));
  std::string row;
  std::getline(ref, row);  // header
  int keys = 0;
  while (std::getline(ref, row)) {
    const std::string key = row.substr(0, row.find(','));
    EXPECT_EQ(key.size(), 16u) << row;
    EXPECT_NE(status.find('\n' + key + ','), std::string::npos) << row << "\n" << status;
    ++keys;
  }
  EXPECT_EQ(keys, 3);
}

// The tail: when one run is left and a slot idles, the manager has it checkpoint and resume on
// the idle thread too; its results are the bits of the same run on one thread throughout.
TEST(Study, ALoneRunAtTheTailResumesOnTheIdleThreadsToTheSameBits) {
  // Ratio 3 has 3.5x fewer steps than ratio 0.25 (dt grows with the small mass): it ends first,
  // and ratio 0.25 has most of its way to go.
  const fs::path d = study_dir("widen", "density_ratio = [0.5, 1.0, 2.0]", "density_ratio = [0.25, 3.0]");
  std::string text = slurp(d / "tiny.toml");
  text.replace(text.find("duration = 0.05"), 15, "duration = 0.4");
  std::ofstream(d / "tiny.toml") << text;
  ASSERT_EQ(study(d, {"run", (d / "tiny.toml").string(), "--jobs", "2", "--threads", "1", "--widen-min", "0"}), 0)
      << slurp(d / "study.out");
  const std::string out = slurp(d / "study.out");
  EXPECT_EQ(e2e::count_of(out, "widening run "), 1) << out;
  EXPECT_NE(out.find("(ratio 0.25, replica 0): 1 idle thread(s) and about "), std::string::npos) << out;
  EXPECT_EQ(e2e::count_of(out, "resuming run "), 1) << out;
  EXPECT_NE(out.find("(ratio 0.25, replica 0) on 2 threads"), std::string::npos) << out;
  EXPECT_LT(out.find("done run"), out.find("widening run")) << out;  // ratio 3 first, then the tail
  EXPECT_EQ(out.find("stopped from outside"), std::string::npos) << out;
  // The widened run: its log shows the checkpoint and the resume; its final state is the bits of
  // the same run stepped on one thread from start to end (study drum replays it).
  fs::path run;
  for (const auto& e : fs::directory_iterator(d / "tiny-results" / "runs"))
    if (read_params_file(e.path() / "params.txt").scene.species[0].density == 0.25 * 1300.0) run = e.path();
  ASSERT_FALSE(run.empty());
  const std::string log = slurp(run / "run.log");
  EXPECT_NE(log.find("interrupted: SIGUSR1"), std::string::npos) << log;
  EXPECT_NE(log.find("resumed from step"), std::string::npos) << log;
  const SimulationParams params = read_params_file(run / "params.txt");
  const SimulationState final_state = read_checkpoint(CheckpointStore(run).list().back(), params_hash(params));
  EXPECT_NEAR(final_state.time, 0.4, 1e-4) << "a done run ends at its duration";
  ASSERT_EQ(study(d, {"drum", "--params", (run / "params.txt").string(), "--time", "0.4", "--threads", "1"}, "drum.out"),
            0)
      << slurp(d / "drum.out");
  EXPECT_NE(slurp(d / "drum.out").find("state_hash " + hex64(state_hash(final_state))), std::string::npos)
      << hex64(state_hash(final_state)) << "\n" << slurp(d / "drum.out");
  // The database records the widened writer (2 threads, from the newest checkpoint), the other 1.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((d / "tiny-results" / "results.sqlite").c_str(), &db), SQLITE_OK);
  sqlite3_stmt* q = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT key, threads, status FROM runs ORDER BY density_ratio", -1, &q, nullptr),
            SQLITE_OK);
  std::vector<std::string> rows;
  while (sqlite3_step(q) == SQLITE_ROW)
    rows.push_back(std::string(reinterpret_cast<const char*>(sqlite3_column_text(q, 0))) + " " +
                   std::to_string(sqlite3_column_int(q, 1)) + " " + reinterpret_cast<const char*>(sqlite3_column_text(q, 2)));
  sqlite3_finalize(q);
  sqlite3_close(db);
  EXPECT_EQ(rows, (std::vector<std::string>{run.filename().string() + " 2 done", rows.size() > 1 ? rows[1] : ""}));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].substr(16), " 1 done");
  // Bad values are refused before anything runs.
  EXPECT_EQ(study(d, {"run", (d / "tiny.toml").string(), "--widen-min", "-1"}, "bad.out"), 2);
  EXPECT_NE(slurp(d / "bad.out").find("--widen-min = -1: must be >= 0 [s] (inf = never widen)"), std::string::npos)
      << slurp(d / "bad.out");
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

// `study drum --initial`: another code's bed (a LAMMPS data file, atom_style sphere) stepped as
// it is in the preset's drum (the LAMMPS side-by-side of the angle of repose, docs/results.md).
TEST(StudyDrum, StartsFromALammpsDataFileAsItIsAndDeterministically) {
  const fs::path d = study_dir("drum-initial");
  // 24 spheres of two sizes and densities in the demo drum (radius 17.5 mm), on a grid in the
  // lower half, at rest but for one falling at 0.3 m/s; ids written out of order.
  std::ostringstream atoms, velocities;
  int n = 0;
  double ke = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 2; ++k) {
        const bool large = (i + j + k) % 2 == 1;
        const double diameter = large ? 0.003 : 0.002, density = large ? 1300.0 : 650.0;
        const int id = 100 - n;
        atoms << id << " " << (large ? 2 : 1) << " " << diameter << " " << density << " " << -0.006 + 0.004 * i << " "
              << -0.012 + 0.004 * k << " " << -0.004 + 0.004 * j << "\n";
        const double vy = n == 5 ? -0.3 : 0.0;
        velocities << id << " 0 " << vy << " 0 0 0 0\n";
        ke += 0.5 * density * M_PI / 6 * diameter * diameter * diameter * vy * vy;
        ++n;
      }
  std::ofstream(d / "bed.data") << "a test bed\n\n" << n << " atoms\n2 atom types\n\n-0.02 0.02 xlo xhi\n"
                                  << "-0.02 0.02 ylo yhi\n-0.02 0.02 zlo zhi\n\nAtoms # sphere\n\n"
                                  << atoms.str() << "\nVelocities\n\n" << velocities.str();
  std::string first;
  for (const char* threads : {"1", "2"}) {
    SCOPED_TRACE(std::string("threads ") + threads);
    ASSERT_EQ(study(d, {"drum", "--preset", "demo", "--initial", (d / "bed.data").string(), "--time", "0.02",
                        "--sample", "0.01", "--threads", threads}),
              0)
        << slurp(d / "study.out");
    const std::string out = slurp(d / "study.out");
    EXPECT_NE(out.find("as it is (no settling): 12 small, 12 large, densities 650 and 1300 kg/m^3"), std::string::npos)
        << out;
    EXPECT_EQ(out.find("settled in"), std::string::npos) << out;
    // The first row is the file's state: its kinetic energy per particle (4 significant digits).
    char expected[64];
    std::snprintf(expected, sizeof expected, "   0.000 %11.4g", ke / n);
    EXPECT_NE(out.find(expected), std::string::npos) << expected << "\n" << out;
    const std::string hash = out.substr(out.rfind("state_hash"));
    if (first.empty())
      first = hash;
    else
      EXPECT_EQ(hash, first);  // the same bits on 1 and 2 threads
  }
  // --profile: every sample's slices; the t = 0 rows are the data file's, exactly as `study
  // observe` reads the same file (the same seed and step for the floor).
  ASSERT_EQ(study(d, {"drum", "--preset", "demo", "--initial", (d / "bed.data").string(), "--time", "0.02", "--sample",
                      "0.01", "--threads", "1", "--profile", (d / "profile.csv").string()}),
            0)
      << slurp(d / "study.out");
  ASSERT_EQ(study(d, {"observe", (d / "bed.data").string(), "--drum-radius", "0.0175", "--drum-length", "0.035",
                      "--format", "csv"},
                  "observe.out"),
            0)
      << slurp(d / "observe.out");
  std::istringstream profile(slurp(d / "profile.csv")), observed(slurp(d / "observe.out"));
  std::string header, row, expected_header;
  std::getline(profile, header);
  std::getline(observed, expected_header);
  EXPECT_EQ(header, "t," + expected_header);  // t, z, then the per-slice observables in the registry's order
  int rows = 0, at_zero = 0;
  for (std::string want; std::getline(profile, row); ++rows)
    if (row.rfind("0,", 0) == 0) {
      ASSERT_TRUE(std::getline(observed, want)) << row;
      EXPECT_EQ(row.substr(2), want);
      ++at_zero;
    }
  EXPECT_EQ(at_zero, 7);     // the demo drum's 35 mm in 5 mm slices
  EXPECT_EQ(rows, 3 * 7);    // samples at 0, 0.01, 0.02 s
  EXPECT_EQ(study(d, {"drum", "--initial", (d / "bed.data").string(), "--profile", (d / "none" / "p.csv").string()},
                  "bad.out"),
            2);
  EXPECT_NE(slurp(d / "bad.out").find("--profile = " + (d / "none" / "p.csv").string() + ": cannot be written"),
            std::string::npos)
      << slurp(d / "bad.out");
  // Bad input: exit 2, naming the option and the file.
  const std::pair<std::vector<std::string>, std::string> bad[] = {
      {{"--ratio", "2"}, "--ratio with --initial: the data file gives the particles"},
      {{"--seed", "3"}, "--seed with --initial: the data file gives the particles"},
      {{"--params", (d / "none.txt").string()}, "--initial with --params"},
  };
  for (const auto& [options, message] : bad) {
    std::vector<std::string> a = {"drum", "--initial", (d / "bed.data").string()};
    a.insert(a.end(), options.begin(), options.end());
    EXPECT_EQ(study(d, a, "bad.out"), 2) << slurp(d / "bad.out");
    EXPECT_NE(slurp(d / "bad.out").find(message), std::string::npos) << slurp(d / "bad.out");
  }
  EXPECT_EQ(study(d, {"drum", "--initial", (d / "missing.data").string()}, "bad.out"), 2);
  EXPECT_NE(slurp(d / "bad.out").find("--initial = " + (d / "missing.data").string() + ": "), std::string::npos)
      << slurp(d / "bad.out");
  // A centre beyond the mantle (x = 30 mm in a drum of radius 17.5 mm).
  std::ofstream(d / "far.data") << "far\n\n2 atoms\n2 atom types\n\n-0.04 0.04 xlo xhi\n"
                                << "-0.04 0.04 ylo yhi\n-0.04 0.04 zlo zhi\n\nAtoms # sphere\n\n"
                                << "1 1 0.002 650 0.03 0 0\n2 2 0.003 1300 0 0 0\n";
  EXPECT_EQ(study(d, {"drum", "--preset", "demo", "--initial", (d / "far.data").string()}, "bad.out"), 2);
  EXPECT_NE(slurp(d / "bad.out").find("lies outside the drum of --preset demo (radius 0.0175 m"), std::string::npos)
      << slurp(d / "bad.out");
}

// Issue 10: `study drum` steps with the worker's loop (study/run_loop.h), so a study's run
// replayed by `study drum --params` records the same samples and ends in the same bits.
TEST(StudyDrum, ReplaysAStudyRunToTheSameStateHash) {
  const Reference& r = reference();
  std::vector<fs::path> runs;
  for (const auto& e : fs::directory_iterator(r.dir / "tiny-results" / "runs")) runs.push_back(e.path());
  std::sort(runs.begin(), runs.end());
  ASSERT_FALSE(runs.empty());
  const fs::path run = runs.back();
  const SimulationParams params = read_params_file(run / "params.txt");
  const SimulationState final_state = read_checkpoint(CheckpointStore(run).list().back(), params_hash(params));
  const fs::path d = study_dir("drum-replay");
  for (const char* threads : {"1", "2"}) {
    SCOPED_TRACE(std::string("threads ") + threads);
    ASSERT_EQ(study(d, {"drum", "--params", (run / "params.txt").string(), "--time", "0.05", "--threads", threads}), 0)
        << slurp(d / "study.out");
    const std::string out = slurp(d / "study.out");
    EXPECT_NE(out.find("step " + std::to_string(final_state.step) + ", state_hash " + hex64(state_hash(final_state))),
              std::string::npos)
        << "expected the run's final checkpoint, step " << final_state.step << ", state_hash "
        << hex64(state_hash(final_state)) << "; got\n" << out;
    // One row per sample, t = 0 included, as many as the run recorded (every time here is < 0.1 s).
    EXPECT_EQ(e2e::count_of(out, "\n   0.0"), static_cast<int>(final_state.observations.samples())) << out;
  }
  // The parameter file sets the whole run: a scene option beside it is a usage error.
  EXPECT_EQ(study(d, {"drum", "--params", (run / "params.txt").string(), "--ratio", "3"}, "bad.out"), 2);
  EXPECT_NE(slurp(d / "bad.out").find("--ratio with --params"), std::string::npos) << slurp(d / "bad.out");
  std::ofstream(d / "broken.txt") << "drum.radius = x\n";
  EXPECT_EQ(study(d, {"drum", "--params", (d / "broken.txt").string()}, "broken.out"), 2);
  EXPECT_NE(slurp(d / "broken.out").find((d / "broken.txt").string()), std::string::npos) << slurp(d / "broken.out");
}
