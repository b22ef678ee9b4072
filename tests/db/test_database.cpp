// db/database: schema and versions, ingest, transactions, queries, concurrent readers.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "database.h"
#include "format.h"
#include "synthetic.h"
#include "transaction.h"

namespace segwave::db {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// Big-endian 32-bit field of the SQLite file header (60: user_version, 68: application_id).
uint32_t header_field(const std::string& bytes, std::size_t offset) {
  uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(bytes.at(offset + i));
  return v;
}

void set_header_field(std::string& bytes, std::size_t offset, uint32_t v) {
  for (std::size_t i = 0; i < 4; ++i) bytes.at(offset + i) = static_cast<char>(v >> (8 * (3 - i)) & 0xff);
}

// Everything the queries show, in all formats, plus the stored logs: equal strings = equal data.
std::string dump(const Database& db) {
  std::string out;
  for (const char* f : {"table", "csv", "json"}) {
    out += format_rows(db.query_fig2(), f);
    for (const double r : db.density_ratios()) {
      out += format_rows(db.query_front(r), f);
      out += format_rows(db.query_profile(r), f);
    }
    out += format_rows(db.query_status(), f);
  }
  for (const RunRow& r : db.runs()) {
    out += r.key + r.axes_json + r.params_text + run_status_name(r.status) + r.error + r.updated_at + r.host +
           format_number(r.time) + format_number(r.wall_seconds) + "\n";
    if (const auto s = db.summary(r.key)) {
      for (const PlateauStats& p : s->plateau)
        out += format_number(p.mean) + format_number(p.standard_error) + format_number(p.block_standard_error);
      out += format_number(s->window_start) + format_number(s->window_end) + std::to_string(s->window_samples) +
             format_number(s->front_arrival_time) + format_number(s->front_high_arrival_time) +
             format_number(s->penetration_max) + std::to_string(s->samples) + format_number(s->last_time) + "\n";
    }
    for (const double r : db.density_ratios()) out += format_rows(db.query_samples(r), "csv");
  }
  return out;
}

class ScratchDir : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("segwave-db-" + std::string(info->test_suite_name()) + "-" + info->name() +
                                        "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

const PlateauWindow kWindow{40.0, 60.0};

void ingest(Database& db, double ratio, int64_t replica, int samples = 121) {
  const RunRow run = test::synthetic_run(ratio, replica, test::synthetic_key(ratio, replica));
  db.ingest_run(run, test::synthetic_log(ratio, run.seed, samples), kWindow);
}

// --- schema and versions ---

TEST(DatabaseSchema, NewDatabaseHasTheCurrentSchemaVersion) {
  Database db(":memory:");
  EXPECT_EQ(db.schema_version(), Database::kSchemaVersion);
  EXPECT_EQ(db.schema_version(), 3);
  EXPECT_TRUE(db.runs().empty());
  EXPECT_FALSE(db.study().has_value());
  EXPECT_TRUE(db.query_fig2().empty());
}

using DatabaseFile = ScratchDir;

TEST_F(DatabaseFile, FileCarriesUserVersionAndApplicationIdAndUsesWal) {
  const fs::path file = Database::file_in(dir_);
  EXPECT_EQ(file.filename(), "results.sqlite");
  {
    Database db(file);
    ingest(db, 2.0, 0);
    EXPECT_TRUE(fs::exists(dir_ / "results.sqlite-wal"));  // WAL mode while open
  }
  const std::string bytes = read_bytes(file);
  ASSERT_GE(bytes.size(), 100u);
  EXPECT_EQ(bytes.substr(0, 16), std::string("SQLite format 3\0", 16));
  EXPECT_EQ(header_field(bytes, 60), 3u);            // user_version
  EXPECT_EQ(header_field(bytes, 68), 0x53475756u);   // application_id "SGWV"
  EXPECT_EQ(bytes[18], 2);                           // file format 2 = WAL
  Database again(file);
  EXPECT_EQ(again.runs().size(), 1u);
}

TEST_F(DatabaseFile, NewerSchemaIsRefusedAndTheFileIsLeftUntouched) {
  const fs::path file = dir_ / "results.sqlite";
  {
    Database db(file);
    ingest(db, 2.0, 0);
  }
  std::string bytes = read_bytes(file);
  set_header_field(bytes, 60, 7);
  write_bytes(file, bytes);
  const auto mtime = fs::last_write_time(file);
  for (const OpenMode mode : {OpenMode::read_write, OpenMode::read_only}) {
    try {
      Database db(file, mode);
      FAIL() << "a schema version 7 database was opened";
    } catch (const DatabaseError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("results.sqlite has schema version 7; this segwave understands up to 3: upgrade segwave"),
                std::string::npos)
          << msg;
    }
  }
  EXPECT_EQ(read_bytes(file), bytes);
  EXPECT_EQ(fs::last_write_time(file), mtime);
  EXPECT_FALSE(fs::exists(dir_ / "results.sqlite-wal"));
}

TEST_F(DatabaseFile, AFileThatIsNotASegwaveDatabaseIsRefusedUntouched) {
  const fs::path text = dir_ / "results.sqlite";
  write_bytes(text, "[study]\nname = \"not a database\"\n" + std::string(200, 'x'));
  EXPECT_THROW(Database db(text), DatabaseError);
  EXPECT_EQ(read_bytes(text), "[study]\nname = \"not a database\"\n" + std::string(200, 'x'));

  // Another application's SQLite file: a segwave file with a foreign application_id.
  const fs::path other = dir_ / "other.sqlite";
  { Database db(other); }
  std::string bytes = read_bytes(other);
  set_header_field(bytes, 68, 12345);
  write_bytes(other, bytes);
  try {
    Database db(other);
    FAIL() << "opened";
  } catch (const DatabaseError& e) {
    EXPECT_NE(std::string(e.what()).find("not a segwave results database"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_bytes(other), bytes);
}

TEST_F(DatabaseFile, ReadOnlyOpenOfAMissingFileFailsWithoutCreatingIt) {
  const fs::path file = dir_ / "results.sqlite";
  EXPECT_THROW(Database db(file, OpenMode::read_only), DatabaseError);
  EXPECT_FALSE(fs::exists(file));
  EXPECT_THROW(Database db(dir_ / "no" / "such" / "dir" / "results.sqlite"), DatabaseError);
}

// --- migration from schema 1 (tests/db/data: a database written by segwave at schema 1) ---

const fs::path kData = fs::path(__FILE__).parent_path() / "data";

// The first `n` comma-separated fields of every line.
std::string first_fields(const std::string& csv, int n) {
  std::string out, line;
  std::stringstream in(csv);
  while (std::getline(in, line)) {
    std::size_t at = 0;
    for (int k = 0; k < n && at != std::string::npos; ++k) at = line.find(',', at == 0 && k == 0 ? 0 : at + 1);
    out += line.substr(0, at) + "\n";
  }
  return out;
}

TEST_F(DatabaseFile, ASchemaOneDatabaseReadsAsItWasAndMigratesWhenOpenedReadWrite) {
  const fs::path file = dir_ / "results.sqlite";
  fs::copy_file(kData / "schema1-tiny.sqlite", file);
  const std::string before = read_bytes(file);
  const std::string fig2 = read_bytes(kData / "schema1-tiny.fig2.csv");
  const std::string front = read_bytes(kData / "schema1-tiny.front-0.5.csv");
  const std::string profile = read_bytes(kData / "schema1-tiny.profile-2.csv");
  ASSERT_FALSE(fig2.empty());
  double kinetic_energy = 0.0;
  {
    // Read-only: read as it is, the columns it lacks as NULL; the file is not touched.
    Database old(file, OpenMode::read_only);
    EXPECT_EQ(old.schema_version(), 1);
    EXPECT_EQ(first_fields(format_rows(old.query_fig2(), OutputFormat::csv), 4), fig2);
    EXPECT_EQ(first_fields(format_rows(old.query_front(0.5), OutputFormat::csv), 5), front);
    EXPECT_EQ(first_fields(format_rows(old.query_profile(2.0), OutputFormat::csv), 5), profile);
    const ObservationLog log = old.observations("3798cff3f77c9fa2");
    ASSERT_EQ(log.samples(), 11u);
    kinetic_energy = log[obs("kinetic_energy")][0];
    EXPECT_GT(kinetic_energy, 0.0);
    EXPECT_TRUE(std::isnan(log[obs("q_excess_mean")][0]));  // not in schema 1
    EXPECT_EQ(log[obs("q_floor")].size(), 11u * log.slices());
    EXPECT_TRUE(std::isnan(log[obs("q_floor")][0]));
    EXPECT_TRUE(std::isnan(old.summary("3798cff3f77c9fa2")->front_high_arrival_time));
    EXPECT_EQ(old.summary("3798cff3f77c9fa2")->q_inf().mean, 0.0);
  }
  EXPECT_EQ(read_bytes(file), before);
  {
    // Read-write: migrated to the current schema in place, every old row kept.
    Database db(file);
    EXPECT_EQ(db.schema_version(), Database::kSchemaVersion);
    EXPECT_EQ(db.runs().size(), 3u);
    EXPECT_EQ(first_fields(format_rows(db.query_fig2(), OutputFormat::csv), 4), fig2);
    EXPECT_EQ(first_fields(format_rows(db.query_front(0.5), OutputFormat::csv), 5), front);
    EXPECT_EQ(first_fields(format_rows(db.query_profile(2.0), OutputFormat::csv), 5), profile);
    EXPECT_EQ(db.observations("3798cff3f77c9fa2")[obs("kinetic_energy")][0], kinetic_energy);
    const Table samples = db.query_samples(2.0);
    EXPECT_EQ(samples.rows.size(), 11u);
    // New runs go in beside the old ones, with every column.
    ingest(db, 0.75, 0);
    EXPECT_EQ(db.runs().size(), 4u);
    EXPECT_EQ(db.observations(test::synthetic_key(0.75, 0)).samples(), 121u);
  }
  EXPECT_EQ(header_field(read_bytes(file), 60), static_cast<uint32_t>(Database::kSchemaVersion));
  Database again(file, OpenMode::read_only);
  EXPECT_EQ(again.schema_version(), Database::kSchemaVersion);
}

TEST_F(DatabaseFile, ReadOnlyDatabaseRefusesWrites) {
  const fs::path file = dir_ / "results.sqlite";
  {
    Database db(file);
    ingest(db, 2.0, 0);
  }
  Database reader(file, OpenMode::read_only);
  EXPECT_EQ(reader.runs().size(), 1u);
  EXPECT_THROW(reader.upsert_run(test::synthetic_run(1.0, 0, "k")), DatabaseError);
}

// --- ingest ---

TEST(DatabaseIngest, IngestingTwiceGivesIdenticalRows) {
  Database db(":memory:");
  ingest(db, 0.5, 0);
  ingest(db, 2.0, 0);
  const std::string once = dump(db);
  ingest(db, 0.5, 0);
  ingest(db, 2.0, 0);
  EXPECT_EQ(dump(db), once);
  EXPECT_EQ(db.runs().size(), 2u);
}

TEST(DatabaseIngest, IngestOrderDoesNotChangeAnyQueryOutput) {
  // What `study reindex` relies on: the same runs ingested in another order, into a new
  // database, give byte-identical output.
  Database a(":memory:");
  Database b(":memory:");
  for (const double r : {0.5, 1.0, 2.0})
    for (int64_t k = 0; k < 3; ++k) ingest(a, r, k);
  for (const double r : {2.0, 1.0, 0.5})
    for (int64_t k = 2; k >= 0; --k) ingest(b, r, k);
  EXPECT_EQ(dump(a), dump(b));
}

TEST(DatabaseIngest, ReingestingAShorterLogLeavesNoStaleRows) {
  Database db(":memory:");
  const RunRow run = test::synthetic_run(2.0, 0, "run");
  db.ingest_run(run, test::synthetic_log(2.0, 1, 121), kWindow);
  db.ingest_run(run, test::synthetic_log(2.0, 1, 11), kWindow);
  EXPECT_EQ(db.observations("run").samples(), 11u);
  EXPECT_EQ(db.query_profile(2.0).rows.size(), 11u * 14u);
  EXPECT_EQ(db.summary("run")->samples, 11);
  EXPECT_EQ(db.summary("run")->window_samples, 0);
  EXPECT_TRUE(std::isnan(db.summary("run")->q_inf().mean));
}

TEST(DatabaseIngest, StoredLogReadsBackBitForBit) {
  Database db(":memory:");
  const ObservationLog log = test::synthetic_log(0.5, 3);
  db.ingest_run(test::synthetic_run(0.5, 0, "run"), log, kWindow);
  const ObservationLog back = db.observations("run");
  EXPECT_EQ(back.step, log.step);
  EXPECT_EQ(back.time, log.time);
  EXPECT_EQ(back.slice_z, log.slice_z);
  for (std::size_t i = 0; i < kObservableCount; ++i) {  // NaN reads back as NaN, so compare bits
    ASSERT_EQ(back.columns[i].size(), log.columns[i].size()) << kObservables[i].name;
    EXPECT_EQ(std::memcmp(back.columns[i].data(), log.columns[i].data(), log.columns[i].size() * sizeof(double)), 0)
        << kObservables[i].name;
  }
}

TEST(DatabaseIngest, NaNObservablesAreStoredAsNullAndReadBackAsNaN) {
  Database db(":memory:");
  ObservationLog log = test::synthetic_log(2.0, 1, 3);
  log[obs("front")] = {kNaN, -0.01, kNaN};
  log[obs("angle_of_repose")] = {kNaN, 28.0, std::numeric_limits<double>::infinity()};
  log[obs("q")][1] = kNaN;
  db.ingest_run(test::synthetic_run(2.0, 0, "run"), log, PlateauWindow{0.0, 1.0});
  const ObservationLog back = db.observations("run");
  EXPECT_TRUE(std::isnan(back[obs("front")][0]));
  EXPECT_EQ(back[obs("front")][1], -0.01);
  EXPECT_TRUE(std::isnan(back[obs("front")][2]));
  EXPECT_TRUE(std::isnan(back[obs("angle_of_repose")][0]));
  EXPECT_EQ(back[obs("angle_of_repose")][1], 28.0);
  EXPECT_TRUE(std::isnan(back[obs("angle_of_repose")][2]));  // infinities are stored as NULL too
  EXPECT_TRUE(std::isnan(back[obs("q")][1]));
  const std::string csv = format_rows(db.query_front(2.0), OutputFormat::csv);
  EXPECT_EQ(csv.substr(0, csv.find(',', csv.find(',', csv.find(',', csv.find(',') + 1) + 1) + 1) + 8),
            "t,z_front,penetration,replica,run_key")
      << csv;
  EXPECT_NE(csv.find("\n0,,0,0,run,"), std::string::npos) << csv;
  EXPECT_NE(format_rows(db.query_front(2.0), OutputFormat::json).find("\"z_front\": null"), std::string::npos);
  EXPECT_EQ(db.summary("run")->window_end, 1.0);
}

TEST(DatabaseIngest, OpenPlateauWindowIsStoredAsNullEnd) {
  Database db(":memory:");
  db.ingest_run(test::synthetic_run(2.0, 0, "run"), test::synthetic_log(2.0, 1), PlateauWindow{50.0});
  const SummaryRow s = *db.summary("run");
  EXPECT_EQ(s.window_start, 50.0);
  EXPECT_TRUE(std::isnan(s.window_end));
  EXPECT_EQ(s.window_samples, 21);  // 50, 50.5, ..., 60
  EXPECT_EQ(s.last_time, 60.0);
}

TEST(DatabaseIngest, SummaryHoldsTheAnalysisOfTheLog) {
  Database db(":memory:");
  const ObservationLog log = test::synthetic_log(0.5, 1);
  db.ingest_run(test::synthetic_run(0.5, 0, "run"), log, kWindow);
  const SummaryRow s = *db.summary("run");
  const PlateauStats p = plateau_average(log, kWindow);
  EXPECT_EQ(s.q_inf().mean, p.mean);
  EXPECT_EQ(s.q_inf().standard_error, p.standard_error);
  EXPECT_EQ(s.q_inf().block_standard_error, p.block_standard_error);
  const std::vector<PlateauStats> all = plateau_averages(log, kWindow);
  ASSERT_EQ(s.plateau.size(), all.size());
  for (std::size_t k = 0; k < all.size(); ++k) {
    EXPECT_EQ(format_number(s.plateau[k].mean), format_number(all[k].mean)) << k;
    EXPECT_EQ(format_number(s.plateau[k].block_standard_error), format_number(all[k].block_standard_error)) << k;
  }
  EXPECT_EQ(format_number(s.plateau_of("q_excess_inf").mean),
            format_number(plateau_average(log.time, log[obs("q_excess_mean")], 40.0, 60.0).mean));
  EXPECT_EQ(format_number(s.front_high_arrival_time), format_number(front_high_arrival_time(log)));
  EXPECT_EQ(s.window_samples, 41);
  EXPECT_EQ(s.front_arrival_time, front_arrival_time(log));
  EXPECT_FALSE(std::isnan(s.front_arrival_time));  // the synthetic region-B wave reaches the cap
  EXPECT_EQ(s.penetration_max, penetration_max(log));
}

TEST(DatabaseIngest, InconsistentLogOrWindowWritesNothing) {
  Database db(":memory:");
  ObservationLog log = test::synthetic_log(2.0, 1, 5);
  log[obs("q")].pop_back();
  EXPECT_THROW(db.ingest_run(test::synthetic_run(2.0, 0, "run"), log, kWindow), std::invalid_argument);
  EXPECT_THROW(db.ingest_run(test::synthetic_run(2.0, 0, "run"), test::synthetic_log(2.0, 1, 5), PlateauWindow{2, 1}),
               std::invalid_argument);
  EXPECT_TRUE(db.runs().empty());
}

TEST(DatabaseRuns, UpsertRunUpdatesProgressAndKeepsObservations) {
  Database db(":memory:");
  RunRow run = test::synthetic_run(2.0, 0, "run");
  db.ingest_run(run, test::synthetic_log(2.0, 1), kWindow);
  run.status = RunStatus::failed;
  run.error = "blow-up at step 7";
  run.step = 123;
  run.updated_at.clear();  // the database stamps the time
  db.upsert_run(run);
  const RunRow back = *db.run("run");
  EXPECT_EQ(back.status, RunStatus::failed);
  EXPECT_EQ(back.error, "blow-up at step 7");
  EXPECT_EQ(back.step, 123);
  EXPECT_EQ(back.updated_at.size(), 24u) << back.updated_at;  // 2024-01-01T00:00:00.000Z
  EXPECT_EQ(db.observations("run").samples(), 121u);
  EXPECT_TRUE(db.summary("run").has_value());
}

TEST(DatabaseRuns, RunRowRoundTripsEveryField) {
  Database db(":memory:");
  RunRow run = test::synthetic_run(0.25, 4, "abc");
  run.seed = 0xfedcba9876543210ULL;  // above 2^63: stored as its bit pattern
  run.axes_json = axes_json({{"drum.omega", 1.5}});
  run.status = RunStatus::interrupted;
  run.particle_steps_per_s = kNaN;
  db.upsert_run(run);
  const RunRow b = *db.run("abc");
  EXPECT_EQ(b.key, run.key);
  EXPECT_EQ(b.density_ratio, run.density_ratio);
  EXPECT_EQ(b.replica, 4);
  EXPECT_EQ(b.seed, run.seed);
  EXPECT_EQ(b.axes_json, "{\"drum.omega\":1.5}");
  EXPECT_EQ(b.params_text, run.params_text);
  EXPECT_EQ(b.status, RunStatus::interrupted);
  EXPECT_EQ(b.error, "");
  EXPECT_EQ(b.total_steps, run.total_steps);
  EXPECT_EQ(b.duration, run.duration);
  EXPECT_TRUE(std::isnan(b.particle_steps_per_s));
  EXPECT_EQ(b.wall_seconds, run.wall_seconds);
  EXPECT_EQ(b.engine_version, run.engine_version);
  EXPECT_EQ(b.git_commit, run.git_commit);
  EXPECT_EQ(b.host, run.host);
  EXPECT_EQ(b.updated_at, run.updated_at);
  RunRow bad = run;
  bad.axes_json = "{not json";
  EXPECT_THROW(db.upsert_run(bad), DatabaseError);
}

TEST(DatabaseStudy, UpsertStudyKeepsOneRowAndItsCreationTime) {
  Database db(":memory:");
  db.upsert_study("quick", "examples/quick.toml", "a = 1\n");
  const StudyRow first = *db.study();
  db.upsert_study("quick", "examples/quick.toml", "a = 2\n");
  const StudyRow second = *db.study();
  EXPECT_EQ(second.sweep_text, "a = 2\n");
  EXPECT_EQ(second.created_at, first.created_at);
  EXPECT_EQ(second.name, "quick");
  EXPECT_EQ(second.sweep_path, "examples/quick.toml");
}

// --- transactions ---

TEST(DatabaseTransaction, FailureInsideIngestRollsTheWholeIngestBack) {
  for (const char* stage : {"run", "samples", "profile", "summary"}) {
    Database db(":memory:");
    RunRow run = test::synthetic_run(2.0, 0, "run");
    db.ingest_run(run, test::synthetic_log(2.0, 1), kWindow);
    const std::string before = dump(db);
    db.set_fault_hook_for_tests([&](std::string_view s) {
      if (s == stage) throw std::runtime_error("injected");
    });
    run.status = RunStatus::failed;
    EXPECT_THROW(db.ingest_run(run, test::synthetic_log(2.0, 9, 30), PlateauWindow{0, 10}), std::runtime_error)
        << stage;
    EXPECT_EQ(dump(db), before) << "after a failure at " << stage;
    db.set_fault_hook_for_tests(nullptr);
    db.ingest_run(run, test::synthetic_log(2.0, 9, 30), kWindow);  // the database still works
    EXPECT_EQ(db.run("run")->status, RunStatus::failed);
  }
}

TEST(DatabaseTransaction, RollsBackInItsDestructorUnlessCommitted) {
  Database db(":memory:");
  try {
    Transaction tx(db);
    db.upsert_run(test::synthetic_run(2.0, 0, "a"));  // joins tx as a savepoint
    ingest(db, 1.0, 0);
    throw std::runtime_error("caller fails before commit");
  } catch (const std::runtime_error&) {
  }
  EXPECT_TRUE(db.runs().empty());
  {
    Transaction tx(db);
    db.upsert_run(test::synthetic_run(2.0, 0, "a"));
    db.upsert_run(test::synthetic_run(2.0, 1, "b"));
    tx.commit();
  }
  EXPECT_EQ(db.runs().size(), 2u);
}

TEST(DatabaseTransaction, FailedNestedWriteRollsBackOnlyItself) {
  Database db(":memory:");
  {
    Transaction tx(db);
    db.upsert_run(test::synthetic_run(2.0, 0, "a"));
    RunRow bad = test::synthetic_run(2.0, 1, "b");
    bad.axes_json = "[oops";
    EXPECT_THROW(db.upsert_run(bad), DatabaseError);
    tx.commit();
  }
  ASSERT_EQ(db.runs().size(), 1u);
  EXPECT_EQ(db.runs()[0].key, "a");
}

// --- queries ---

TEST(DatabaseQuery, Fig2AveragesDoneReplicasPerRatio) {
  Database db(":memory:");
  const auto add = [&](const std::string& key, double ratio, int64_t replica, RunStatus status,
                       const std::vector<double>& q) {
    RunRow run = test::synthetic_run(ratio, replica, key);
    run.status = status;
    ObservationLog log = test::synthetic_log(ratio, 1, static_cast<int>(q.size()));
    log[obs("q_mean")] = q;
    db.ingest_run(run, log, PlateauWindow{0.0, 100.0});
  };
  add("a0", 0.5, 0, RunStatus::done, {0.1, 0.1});
  add("a1", 0.5, 1, RunStatus::done, {0.2, 0.2});
  add("a2", 0.5, 2, RunStatus::done, {0.3, 0.3});
  add("a3", 0.5, 3, RunStatus::running, {0.9, 0.9});  // not done: left out
  add("b0", 2.0, 0, RunStatus::done, {0.5, 0.7});     // single run: its own stderr
  add("c0", 3.0, 0, RunStatus::failed, {0.5, 0.7});   // no done run: no row
  const std::vector<Fig2Row> rows = db.query_fig2();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].density_ratio, 0.5);
  EXPECT_EQ(rows[0].runs, 3);
  EXPECT_NEAR(rows[0].q_inf, 0.2, 1e-15);
  EXPECT_NEAR(rows[0].q_inf_stderr, 0.1 / std::sqrt(3.0), 1e-15);  // sd 0.1 across replicas
  EXPECT_EQ(rows[1].density_ratio, 2.0);
  EXPECT_EQ(rows[1].runs, 1);
  EXPECT_NEAR(rows[1].q_inf, 0.6, 1e-15);
  EXPECT_NEAR(rows[1].q_inf_stderr, std::sqrt(0.02) / std::sqrt(2.0), 1e-15);  // sd of 0.5, 0.7 / sqrt(2)

  const std::string csv = format_rows(rows, OutputFormat::csv);
  EXPECT_EQ(csv.substr(0, csv.find('\n')).rfind("density_ratio,q_inf,q_inf_stderr,runs,", 0), 0u) << csv;

  // Restricted to some keys (the current sweep's runs).
  const std::vector<Fig2Row> some = db.query_fig2(std::vector<std::string>{"a0", "a1", "c0"});
  ASSERT_EQ(some.size(), 1u);
  EXPECT_EQ(some[0].runs, 2);
  EXPECT_NEAR(some[0].q_inf, 0.15, 1e-15);
  EXPECT_TRUE(db.query_fig2(std::vector<std::string>{}).empty());
}

TEST(DatabaseQuery, FrontAndProfileListEveryReplicaInOrder) {
  Database db(":memory:");
  ingest(db, 0.5, 1);
  ingest(db, 0.5, 0);
  ingest(db, 2.0, 0);
  const Table front = db.query_front(0.5);
  ASSERT_EQ(front.rows.size(), 2u * 121u);
  ASSERT_GE(front.columns.size(), 5u);
  EXPECT_EQ(std::vector<std::string>(front.columns.begin(), front.columns.begin() + 5),
            (std::vector<std::string>{"t", "z_front", "penetration", "replica", "run_key"}));
  const auto num = [](const Cell& c) { return std::get<double>(c); };
  EXPECT_EQ(std::get<int64_t>(front.rows[0][3]), 0);
  EXPECT_EQ(num(front.rows[0][0]), 0.0);
  EXPECT_EQ(num(front.rows[120][0]), 60.0);
  EXPECT_EQ(std::get<int64_t>(front.rows[121][3]), 1);
  const ObservationLog log = test::synthetic_log(0.5, 1);  // replica 0 has seed 1
  std::size_t peak_column = 0;
  for (std::size_t c = 0; c < front.columns.size(); ++c)
    if (front.columns[c] == "peak_q_excess") peak_column = c;
  ASSERT_GT(peak_column, 4u) << "front lists the wave's peak";
  bool some_front = false;
  for (std::size_t i = 0; i < 121; ++i) {
    EXPECT_EQ(format_number(num(front.rows[i][1])), format_number(log[obs("front")][i])) << i;
    EXPECT_EQ(num(front.rows[i][2]), log[obs("penetration")][i]);
    EXPECT_EQ(format_number(num(front.rows[i][peak_column])), format_number(log[obs("front_peak")][i])) << i;
    some_front = some_front || std::isfinite(log[obs("front")][i]);
  }
  EXPECT_TRUE(some_front);
  const Table profile = db.query_profile(0.5);
  ASSERT_EQ(profile.rows.size(), 2u * 121u * 14u);
  const std::vector<Cell>& row = profile.rows[14 * 3 + 5];
  EXPECT_EQ(num(row[0]), 1.5);
  EXPECT_EQ(num(row[1]), log.slice_z[5]);
  EXPECT_EQ(num(row[2]), log[obs("q")][14 * 3 + 5]);
  const std::string csv = format_rows(profile, OutputFormat::csv);
  EXPECT_EQ(csv.substr(0, csv.find('\n')).rfind("t,z,q,replica,run_key,", 0), 0u);
  for (const char* column : {"q_floor", "q_floor_sd", "q_excess", "c_large", "mixing_index", "n_small", "n_large"})
    EXPECT_NE(std::find(profile.columns.begin(), profile.columns.end(), column), profile.columns.end()) << column;
  EXPECT_TRUE(db.query_front(0.7).rows.empty());
  EXPECT_EQ(db.density_ratios(), (std::vector<double>{0.5, 2.0}));
}

TEST(DatabaseQuery, SamplesListEveryPerSampleObservable) {
  Database db(":memory:");
  ingest(db, 2.0, 0);
  const Table samples = db.query_samples(2.0);
  ASSERT_EQ(samples.rows.size(), 121u);
  std::vector<std::string> expected = {"t"};
  for (const ObservableSpec& o : kObservables)
    if (o.shape == ObservableShape::per_sample) expected.emplace_back(o.name);
  expected.insert(expected.end(), {"replica", "run_key"});
  EXPECT_EQ(samples.columns, expected);
  const ObservationLog log = test::synthetic_log(2.0, 1);
  const std::size_t width = find_observable("interface_width");
  std::size_t column = 0;
  for (std::size_t c = 0; c < samples.columns.size(); ++c)
    if (samples.columns[c] == "interface_width") column = c;
  EXPECT_EQ(std::get<double>(samples.rows[7][column]), log.columns[width][7]);
}

TEST(DatabaseQuery, RatioMatchesTheNumberAUserTypes) {
  Database db(":memory:");
  ingest(db, 0.1 + 0.2, 0);  // a ratio from a range, 0.30000000000000004
  EXPECT_EQ(db.query_front(0.3).rows.size(), 121u);
  EXPECT_EQ(db.query_profile(0.3).rows.size(), 121u * 14u);
  EXPECT_TRUE(db.query_front(0.31).rows.empty());
}

TEST(DatabaseQuery, StatusListsEveryRunWithQInfWhereKnown) {
  Database db(":memory:");
  ingest(db, 2.0, 0);
  RunRow pending = test::synthetic_run(0.5, 0, "p");
  pending.status = RunStatus::pending;
  pending.step = 0;
  db.upsert_run(pending);
  const std::vector<StatusRow> rows = db.query_status();
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].key, "p");
  EXPECT_EQ(rows[0].status, RunStatus::pending);
  EXPECT_TRUE(std::isnan(rows[0].q_inf));
  EXPECT_EQ(rows[1].status, RunStatus::done);
  EXPECT_FALSE(std::isnan(rows[1].q_inf));
  EXPECT_EQ(format_rows(rows, OutputFormat::csv).substr(0, 4), "key,");
}

// --- concurrency ---

TEST_F(DatabaseFile, ReaderQueriesWhileAWriterHoldsATransaction) {
  const fs::path file = dir_ / "results.sqlite";
  Database writer(file);
  ingest(writer, 2.0, 0);
  const std::string committed = dump(writer);
  {
    Transaction tx(writer);
    RunRow run = test::synthetic_run(2.0, 0, test::synthetic_key(2.0, 0));
    run.status = RunStatus::failed;
    writer.upsert_run(run);
    ingest(writer, 0.5, 0);

    const auto t0 = std::chrono::steady_clock::now();
    Database reader(file, OpenMode::read_only);
    EXPECT_EQ(dump(reader), committed);  // the last committed state, not the open transaction's
    Database reader_rw(file);            // a read-write open of an up-to-date database takes no lock
    EXPECT_EQ(dump(reader_rw), committed);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));  // never waited on the lock
    tx.commit();
    EXPECT_EQ(reader.runs().size(), 2u);
    EXPECT_EQ(reader.run(test::synthetic_key(2.0, 0))->status, RunStatus::failed);
  }
}

}  // namespace
}  // namespace segwave::db
