// The results database of a study, <output>/results.sqlite: the catalogue of runs and their
// observations (the run directories are the truth; everything here can be rebuilt from them).
// Schema, units and migrations: docs/database.md. Only the study manager writes; readers (queries,
// plots) may read while it does (WAL). Every write runs in a BEGIN IMMEDIATE transaction.
#pragma once

#include <chrono>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "analysis.h"
#include "format.h"
#include "records.h"
#include "state.h"

struct sqlite3;  // sqlite3.h stays inside database.cpp

namespace segwave::db {

// The database cannot be opened or used: the message says why (file, schema version, SQLite's
// error). A newer schema than this code knows is refused before anything touches the file.
class DatabaseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class OpenMode : int {
  read_write,  // create the file if missing, migrate an older schema (the manager)
  read_only,   // the file must exist with the current schema; nothing is written (queries)
};

// Restricts a query to these run keys (e.g. the runs of the current sweep); nullopt = all runs.
using RunKeys = std::optional<std::vector<std::string>>;

// One SQLite connection: use a Database from one thread at a time (open one per process or
// thread that reads). Not copyable or movable (Transactions refer to it); hold it in a
// std::optional or std::unique_ptr to open it late.
class Database {
 public:
  static constexpr int kSchemaVersion = 3;
  static constexpr const char* kFileName = "results.sqlite";
  static constexpr std::chrono::milliseconds kBusyTimeout{10000};

  // `path` is the database file, or ":memory:" for a private in-memory database (tests).
  explicit Database(const std::filesystem::path& path, OpenMode mode = OpenMode::read_write);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // <output_dir>/results.sqlite
  static std::filesystem::path file_in(const std::filesystem::path& output_dir) { return output_dir / kFileName; }

  const std::filesystem::path& path() const { return path_; }
  int schema_version() const;

  // For `study reindex`, which replaces the file without opening it: reads only the first 100
  // bytes of `path` as plain bytes (SQLite is never given the file). Throws DatabaseError for a
  // file that must not be replaced: an intact header (SQLite's magic string) of a segwave
  // database of a newer schema than this code knows (its results would be rewritten in an older
  // schema: upgrade segwave), or of another program's database (application_id set and not
  // segwave's: move it away). Otherwise returns what the file is, for the user: "" when there is
  // none, else e.g. "a segwave results database of schema 3" or "not an SQLite database (its
  // header is damaged)".
  static std::string check_replaceable(const std::filesystem::path& path);

  // --- writes (each one transaction; inside an open Transaction they join it) ---
  // The study row (there is one): created on first call, then updated; created_at is kept.
  void upsert_study(const std::string& name, const std::string& sweep_path, const std::string& sweep_text);
  // Inserts or updates a run's row (status, progress...); its observations are not touched.
  void upsert_run(const RunRow& run);
  // Replaces the run's row, samples, profile and summary in one transaction. Idempotent: the
  // same arguments give the same rows. Throws std::invalid_argument for an inconsistent log or
  // window (nothing written).
  void ingest_run(const RunRow& run, const ObservationLog& log, const PlateauWindow& window);

  // --- reads ---
  std::optional<StudyRow> study() const;
  std::vector<RunRow> runs(const RunKeys& keys = std::nullopt) const;  // by density_ratio, replica, key
  std::optional<RunRow> run(const std::string& key) const;
  std::optional<SummaryRow> summary(const std::string& key) const;
  // The observation log as ingested (NULL reads back as NaN); an empty log if none.
  ObservationLog observations(const std::string& key) const;
  // Distinct density ratios of the runs, ascending.
  std::vector<double> density_ratios(const RunKeys& keys = std::nullopt) const;

  // Fig. 2: per density ratio (ascending, grouped by exact value) over done runs with a q_inf.
  std::vector<Fig2Row> query_fig2(const RunKeys& keys = std::nullopt) const;
  // Every sample of every run at this ratio (matched to a relative 1e-9), any status, ordered by
  // replica, key, time. Empty when no run matches.
  // Columns: front "t,z_front,penetration,replica,run_key" then the other per-sample observables
  // with a front column; profile "t,z,q,replica,run_key" then the other per-slice observables;
  // samples "t", every per-sample observable, "replica,run_key" (registry order).
  Table query_front(double density_ratio, const RunKeys& keys = std::nullopt) const;
  Table query_profile(double density_ratio, const RunKeys& keys = std::nullopt) const;
  Table query_samples(double density_ratio, const RunKeys& keys = std::nullopt) const;
  // Every run with progress and q_inf where known, ordered as runs().
  std::vector<StatusRow> query_status(const RunKeys& keys = std::nullopt) const;

  // Test only: called inside ingest_run at named stages ("run", "samples", "profile",
  // "summary"); an exception thrown from it must roll the whole ingest back.
  void set_fault_hook_for_tests(std::function<void(std::string_view stage)> hook) { fault_hook_ = std::move(hook); }

 private:
  friend class Transaction;
  void exec(const char* sql) const;    // throws DatabaseError
  void open_connection(int flags);
  void configure(OpenMode mode);
  void migrate();
  bool registry_columns_present() const;
  void add_registry_columns();
  void write_run_row(const RunRow& run);
  void fault(std::string_view stage) const {
    if (fault_hook_) fault_hook_(stage);
  }

  std::filesystem::path path_;
  sqlite3* db_ = nullptr;
  int transaction_depth_ = 0;          // open Transactions (nested ones are savepoints)
  std::function<void(std::string_view)> fault_hook_;
};

}  // namespace segwave::db
