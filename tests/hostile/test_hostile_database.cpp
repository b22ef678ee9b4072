// Hostile results databases: a valid results.sqlite truncated at many offsets, with bits flipped
// in its 100-byte header and in its pages, its header zeroed, another application_id, a table
// without one of its columns, junk. Each open (read-only, as queries do; read-write, as the
// manager does) and every query on it either works or throws DatabaseError naming the file;
// never a crash or a sanitizer report.
#include <gtest/gtest.h>

#include <sqlite3.h>

#include <cstdio>

#include "corpus.h"
#include "database.h"
#include "format.h"
#include "synthetic.h"

using namespace segwave;
using namespace segwave::hostile;

namespace {

// Every query the study offers (the long tables in one format): what a damaged file could
// trip over.
void query_everything(const db::Database& d) {
  for (const char* f : {"table", "csv", "json"}) {
    db::format_rows(d.query_fig2(), f);
    db::format_rows(d.query_status(), f);
  }
  for (const double r : d.density_ratios()) {
    db::format_rows(d.query_front(r), "csv");
    db::format_rows(d.query_profile(r), "csv");
    db::format_rows(d.query_samples(r), "csv");
  }
  for (const db::RunRow& r : d.runs()) {
    d.summary(r.key);
    d.observations(r.key);
  }
  d.study();
}

class HostileDatabase : public Scratch {
 protected:
  void SetUp() override {
    Scratch::SetUp();
    valid_ = dir_ / "valid.sqlite";
    {
      db::Database d(valid_);
      d.upsert_study("hostile", "/nowhere/hostile.toml", "[study]\nname = \"hostile\"\n");
      for (const double ratio : {0.5, 2.0}) {
        const db::RunRow run = db::test::synthetic_run(ratio, 0, db::test::synthetic_key(ratio, 0));
        d.ingest_run(run, db::test::synthetic_log(ratio, run.seed, 30), {5.0, 15.0});
      }
    }  // closed: the write-ahead log is checkpointed into the file and removed
    ASSERT_FALSE(fs::exists(valid_.string() + "-wal"));
    bytes_ = read_bytes(valid_);
    file_ = dir_ / "results.sqlite";
  }

  // Opens `file_` holding `bytes` read-only and read-write and queries everything. Returns
  // the first error ("" when both worked); fails the test on anything but a DatabaseError
  // naming the file.
  std::string outcome(const std::vector<char>& bytes) {
    std::string first;
    // What `study reindex` reads of the old file (its header bytes alone): it either lets the
    // file be replaced or refuses naming the file, as a newer schema or a foreign database.
    write_bytes(file_, bytes);
    try {
      db::Database::check_replaceable(file_);
    } catch (const db::DatabaseError& e) {
      EXPECT_TRUE(has(e.what(), file_.string())) << e.what();
      EXPECT_TRUE(has(e.what(), "upgrade segwave") || has(e.what(), "another program's")) << e.what();
      ++replace_refused_;
    }
    for (const db::OpenMode mode : {db::OpenMode::read_only, db::OpenMode::read_write}) {
      for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(file_.string() + suffix);
      write_bytes(file_, bytes);
      try {
        const db::Database d(file_, mode);
        query_everything(d);
      } catch (const db::DatabaseError& e) {
        EXPECT_TRUE(has(e.what(), file_.string())) << "the message does not name the file: " << e.what();
        if (first.empty()) first = e.what();
      } catch (const std::exception& e) {
        ADD_FAILURE() << "not a DatabaseError: " << e.what();
        if (first.empty()) first = e.what();
      }
    }
    return first;
  }

  fs::path valid_, file_;
  std::vector<char> bytes_;
  int replace_refused_ = 0;  // files `study reindex` would not replace
};

}  // namespace

TEST_F(HostileDatabase, TheValidFileOpensAndQueries) { EXPECT_EQ(outcome(bytes_), ""); }

TEST_F(HostileDatabase, TruncationAtManyOffsetsIsAnErrorOrAnEmptierDatabase) {
  int errors = 0;
  for (const std::size_t n : truncation_lengths(bytes_.size(), 120, 60)) {
    SCOPED_TRACE("truncated to " + std::to_string(n) + " of " + std::to_string(bytes_.size()) + " bytes");
    errors += !outcome(std::vector<char>(bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(n))).empty();
  }
  EXPECT_GT(errors, 100);
  EXPECT_EQ(replace_refused_, 0) << "a truncated segwave database is always rebuilt by `study reindex`";
}

TEST_F(HostileDatabase, ZeroedHeaderIsNotAnSqliteDatabase) {
  std::vector<char> b = bytes_;
  std::fill(b.begin(), b.begin() + 100, '\0');
  EXPECT_TRUE(has(outcome(b), "is not an SQLite database"));
  EXPECT_EQ(replace_refused_, 0);
  EXPECT_EQ(db::Database::check_replaceable(file_), "not an SQLite database (its header is damaged or it holds something else)");
}

TEST_F(HostileDatabase, BitFlipsInTheHeaderAreErrorsOrHarmless) {
  int errors = 0;
  for (const Flipped& f : bit_flips(bytes_, 150, 100, 2, 100)) {
    SCOPED_TRACE(f.where);
    errors += !outcome(f.bytes).empty();
  }
  EXPECT_GT(errors, 15);
}

TEST_F(HostileDatabase, BitFlipsInThePagesAreErrorsOrHarmless) {
  int errors = 0;
  for (const Flipped& f : bit_flips(bytes_, 150, 4096, 4)) {
    SCOPED_TRACE(f.where);
    errors += !outcome(f.bytes).empty();
  }
  std::printf("150 damaged databases: %d refused\n", errors);
  EXPECT_EQ(replace_refused_, 0) << "damage past the header never stops `study reindex`";
}

TEST_F(HostileDatabase, AnotherApplicationIdIsRefused) {
  std::vector<char> b = bytes_;
  b[68] = 0x12;  // application_id, big-endian at offset 68
  EXPECT_TRUE(has(outcome(b), "is not a segwave results database"));
  EXPECT_EQ(replace_refused_, 1) << "an intact header of another program: `study reindex` leaves it alone";
}

// A table of the current schema version without one of its columns (or a table missing): a clear error at the query
// that needs it, not a crash or a wrong answer.
TEST_F(HostileDatabase, ATableMissingAColumnIsAnError) {
  struct Case {
    const char* table;
    const char* column;
  };
  for (const Case c : {Case{"runs", "status"}, Case{"runs", "seed"}, Case{"runs", "params_text"}, Case{"samples", "time"},
                        Case{"summary", "q_inf"}, Case{"profile", "z"},
                        Case{"samples", "kinetic_energy"}, Case{"summary", nullptr}, Case{"samples", nullptr}}) {
    SCOPED_TRACE(std::string(c.table) + "." + (c.column ? c.column : "(the whole table)"));
    fs::remove(file_);
    fs::copy_file(valid_, file_);
    {
      sqlite3* raw = nullptr;
      ASSERT_EQ(sqlite3_open(file_.c_str(), &raw), SQLITE_OK);
      const std::string sql = std::string("PRAGMA foreign_keys = OFF; ") +
                              (c.column ? std::string("ALTER TABLE ") + c.table + " DROP COLUMN " + c.column
                                        : std::string("DROP TABLE ") + c.table) +
                              ";";
      char* err = nullptr;
      const int rc = sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, &err);
      const std::string why = err ? err : "";
      sqlite3_free(err);
      sqlite3_close(raw);
      ASSERT_EQ(rc, SQLITE_OK) << why;
    }
    const std::vector<char> b = read_bytes(file_);
    const std::string why = outcome(b);
    if (c.column && std::string(c.column) == "kinetic_energy") {
      // A registry column (one per observable): read as NULL where missing, added back by a
      // read-write open (docs/database.md).
      EXPECT_EQ(why, "");
    } else {
      EXPECT_TRUE(has(why, c.column ? c.column : c.table)) << why;
    }
  }
}

// Values outside their column's domain (written past the CHECK constraints, as a damaged page
// or another program could): a DatabaseError naming the file and the column.
TEST_F(HostileDatabase, AValueOutsideItsColumnsDomainIsAnError) {
  struct Case {
    const char* sql;
    const char* named;
  };
  for (const Case c : {Case{"UPDATE runs SET status = 'sleeping'", "status"},
                       Case{"UPDATE runs SET status = x'00ff'", "status"}}) {
    SCOPED_TRACE(c.sql);
    fs::remove(file_);
    fs::copy_file(valid_, file_);
    {
      sqlite3* raw = nullptr;
      ASSERT_EQ(sqlite3_open(file_.c_str(), &raw), SQLITE_OK);
      const std::string sql = std::string("PRAGMA ignore_check_constraints = ON; ") + c.sql + ";";
      ASSERT_EQ(sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
      sqlite3_close(raw);
    }
    const std::string why = outcome(read_bytes(file_));
    EXPECT_TRUE(has(why, c.named)) << why;
  }
}

TEST_F(HostileDatabase, JunkIsNotAnSqliteDatabase) {
  std::vector<char> junk(5000);
  uint64_t x = 88172645463325252ULL;
  for (char& c : junk) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    c = static_cast<char>(x);
  }
  EXPECT_TRUE(has(outcome(junk), "is not an SQLite database"));
  std::vector<char> sqlite_junk = junk;
  std::copy_n(bytes_.begin(), 100, sqlite_junk.begin());  // a valid header over junk pages
  EXPECT_NE(outcome(sqlite_junk), "");
}
