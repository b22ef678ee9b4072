// The one file that talks to SQLite.
#include "database.h"

#include <sqlite3.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <initializer_list>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

#include "format.h"
#include "transaction.h"

namespace segwave::db {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kApplicationId = 0x53475756;  // "SGWV": marks a segwave results database

// Migration i (1-based) brings the schema from version i - 1 to i. Append, never edit.
const char* const kMigrations[] = {
    // v1
    R"sql(
CREATE TABLE study (
  id          INTEGER PRIMARY KEY CHECK (id = 1),
  name        TEXT NOT NULL,
  sweep_path  TEXT NOT NULL,
  sweep_text  TEXT NOT NULL,
  created_at  TEXT NOT NULL,
  updated_at  TEXT NOT NULL
);
CREATE TABLE runs (
  key                   TEXT PRIMARY KEY NOT NULL,
  density_ratio         REAL NOT NULL,
  replica               INTEGER NOT NULL,
  seed                  INTEGER NOT NULL,
  axes                  TEXT NOT NULL DEFAULT '{}' CHECK (json_valid(axes)),
  params_text           TEXT NOT NULL,
  status                TEXT NOT NULL CHECK (status IN ('pending', 'running', 'done', 'failed', 'interrupted')),
  error                 TEXT,
  step                  INTEGER NOT NULL DEFAULT 0,
  total_steps           INTEGER NOT NULL DEFAULT 0,
  time                  REAL,
  duration              REAL,
  particle_steps_per_s  REAL,
  wall_seconds          REAL,
  engine_version        TEXT,
  git_commit            TEXT,
  host                  TEXT,
  updated_at            TEXT NOT NULL
);
CREATE INDEX runs_by_ratio ON runs (density_ratio, replica, key);
CREATE TABLE samples (
  run_key                     TEXT NOT NULL REFERENCES runs (key) ON DELETE CASCADE,
  idx                         INTEGER NOT NULL,
  step                        INTEGER NOT NULL,
  time                        REAL NOT NULL,
  kinetic_energy              REAL,
  max_overlap                 REAL,
  contacts_per_particle       REAL,
  wall_contacts_per_particle  REAL,
  angle_of_repose             REAL,
  q_mean                      REAL,
  front                       REAL,
  penetration                 REAL,
  PRIMARY KEY (run_key, idx)
) WITHOUT ROWID;
CREATE TABLE profile (
  run_key     TEXT NOT NULL,
  sample_idx  INTEGER NOT NULL,
  slice_idx   INTEGER NOT NULL,
  z           REAL NOT NULL,
  q           REAL,
  PRIMARY KEY (run_key, sample_idx, slice_idx),
  FOREIGN KEY (run_key, sample_idx) REFERENCES samples (run_key, idx) ON DELETE CASCADE
) WITHOUT ROWID;
CREATE TABLE summary (
  run_key             TEXT PRIMARY KEY NOT NULL REFERENCES runs (key) ON DELETE CASCADE,
  q_inf               REAL,
  q_inf_stderr        REAL,
  q_inf_block_stderr  REAL,
  window_start        REAL,
  window_end          REAL,
  window_samples      INTEGER NOT NULL,
  front_arrival_time  REAL,
  penetration_max     REAL,
  samples             INTEGER NOT NULL,
  last_time           REAL
);
PRAGMA application_id = 1397184342;
)sql",
    // v2: the observable registry (engine/observable_registry.h). Its columns (samples: one per
    // per-sample observable; profile: one per per-slice observable; summary: <plateau>,
    // <plateau>_stderr, <plateau>_block_stderr per plateau observable) are added by
    // add_registry_columns(), which runs after the migrations on every read-write open, so that a
    // newly registered observable needs no schema version of its own.
    R"sql(
ALTER TABLE summary ADD COLUMN front_high_arrival_time REAL;
)sql",
    // v3: the writer's build flags and threads, and the settling share of the wall time, from the
    // run's newest checkpoint (wall_seconds, engine_version, git_commit and host are now the
    // writer's too, not the ingesting process's).
    R"sql(
ALTER TABLE runs ADD COLUMN build_flags TEXT;
ALTER TABLE runs ADD COLUMN threads INTEGER;
ALTER TABLE runs ADD COLUMN settle_wall_seconds REAL;
)sql",
};
constexpr int kKnownVersion = static_cast<int>(sizeof kMigrations / sizeof kMigrations[0]);
static_assert(kKnownVersion == Database::kSchemaVersion, "one migration per schema version");

constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

std::string where(const fs::path& path) { return " (" + path.string() + ")"; }

std::string error_text(sqlite3* db, int rc) {
  std::string msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  if ((rc & 0xff) == SQLITE_BUSY || (rc & 0xff) == SQLITE_LOCKED)
    msg += " (another process held the database for longer than the busy timeout: is another study manager running?)";
  return msg;
}

// A prepared statement, finalized on destruction. Doubles that are not finite bind as NULL;
// NULL reads back as NaN (real), 0 (integer) or "" (text).
class Statement {
 public:
  Statement(sqlite3* db, const char* sql, const fs::path& path) : db_(db), path_(path) {
    const int rc = sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr);
    if (rc != SQLITE_OK) throw DatabaseError("preparing SQL: " + error_text(db, rc) + where(path_));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, double v) {
    return check(std::isfinite(v) ? sqlite3_bind_double(stmt_, i, v) : sqlite3_bind_null(stmt_, i));
  }
  Statement& bind(int i, int64_t v) { return check(sqlite3_bind_int64(stmt_, i, v)); }
  Statement& bind(int i, const std::string& v) {
    return check(sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Statement& bind_text_or_null(int i, const std::string& v) {
    return v.empty() ? check(sqlite3_bind_null(stmt_, i)) : bind(i, v);
  }
  Statement& bind_null(int i) { return check(sqlite3_bind_null(stmt_, i)); }

  // true: a row is ready; false: done.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw DatabaseError(error_text(db_, rc) + where(path_));
  }
  void run() {
    while (step()) {
    }
    reset();
  }
  void reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }

  bool null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  double real(int col) const { return null(col) ? kNaN : sqlite3_column_double(stmt_, col); }
  int64_t integer(int col) const { return sqlite3_column_int64(stmt_, col); }
  std::string text(int col) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col))) : std::string();
  }
  // A runs.status column: a name outside the five (past the CHECK constraint: a damaged page,
  // another program) is a damaged file, reported as such, the value quoted cut short.
  RunStatus status(int col) const {
    const std::string name = text(col);
    try {
      return run_status_from_name(name);
    } catch (const std::invalid_argument&) {
      std::string shown = name.substr(0, 40);
      for (char& c : shown)
        if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
      throw DatabaseError("runs.status = '" + shown + (name.size() > 40 ? "...'" : "'") +
                          ": not a run status (allowed: pending, running, done, failed, interrupted): a damaged "
                          "database; `study reindex` rebuilds it" + where(path_));
    }
  }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) throw DatabaseError("binding a value: " + error_text(db_, rc) + where(path_));
    return *this;
  }
  sqlite3* db_;
  const fs::path& path_;
  sqlite3_stmt* stmt_ = nullptr;
};

int64_t pragma_int(sqlite3* db, const char* sql, const fs::path& path) {
  Statement s(db, sql, path);
  return s.step() ? s.integer(0) : 0;
}

void refuse_foreign_or_newer(const fs::path& path, int64_t app_id, int64_t version, int64_t objects) {
  if ((app_id != 0 && app_id != kApplicationId) || (app_id == 0 && (version != 0 || objects != 0)))
    throw DatabaseError(path.string() + " is not a segwave results database (application_id " +
                        std::to_string(app_id) + ", schema version " + std::to_string(version) + ")");
  // No segwave writes a negative version: a damaged header (migrating from it would index the
  // migrations out of range).
  if (version < 0)
    throw DatabaseError(path.string() + " has schema version " + std::to_string(version) +
                        ": not a version segwave writes (a damaged file; `study reindex` rebuilds it)");
  if (version > kKnownVersion)
    throw DatabaseError(path.string() + " has schema version " + std::to_string(version) +
                        "; this segwave understands up to " + std::to_string(kKnownVersion) + ": upgrade segwave");
}

// Checks an existing file before any read-write connection touches it (setting the journal
// mode alone writes to it): first its 100-byte header as plain bytes (user_version at offset
// 60, application_id at 68, big-endian), so that a file this code must refuse is not even
// opened by SQLite; then over a read-only connection, which also sees a version still in the WAL.
void probe_existing(const fs::path& path) {
  {
    std::ifstream in(path, std::ios::binary);
    char header[100] = {};
    in.read(header, sizeof header);
    if (in.gcount() < static_cast<std::streamsize>(sizeof header) ||
        std::memcmp(header, "SQLite format 3", 16) != 0)
      throw DatabaseError(path.string() +
                          " is not an SQLite database (a segwave results database was expected; if it is a damaged one, "
                          "`study reindex` rebuilds it from the run directories)");
    const auto field = [&](int offset) {
      uint32_t v = 0;
      for (int i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(header[offset + i]);
      return static_cast<int64_t>(static_cast<int32_t>(v));
    };
    refuse_foreign_or_newer(path, field(68), field(60), 0);
  }
  sqlite3* db = nullptr;
  int rc = sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  struct Close {
    sqlite3* db;
    ~Close() { sqlite3_close_v2(db); }
  } close{db};
  if (rc != SQLITE_OK) throw DatabaseError("cannot open " + path.string() + ": " + error_text(db, rc));
  sqlite3_busy_timeout(db, static_cast<int>(Database::kBusyTimeout.count()));
  int64_t version = 0;
  int64_t app_id = 0;
  int64_t objects = 0;
  try {
    version = pragma_int(db, "PRAGMA user_version", path);
    app_id = pragma_int(db, "PRAGMA application_id", path);
    objects = pragma_int(db, "SELECT count(*) FROM sqlite_schema", path);
  } catch (const DatabaseError& e) {
    throw DatabaseError(path.string() + " is not a readable SQLite database: " + e.what() +
                        "; `study reindex` rebuilds it from the run directories");
  }
  refuse_foreign_or_newer(path, app_id, version, objects);
}

std::string json_array(const std::vector<std::string>& items) {
  std::string out = "[";
  for (std::size_t i = 0; i < items.size(); ++i) {
    out += i ? ",\"" : "\"";
    for (const char ch : items[i]) {
      if (ch == '"' || ch == '\\') {
        out += '\\';
        out += ch;
      } else if (static_cast<unsigned char>(ch) < 0x20) {
        char esc[8];
        std::snprintf(esc, sizeof esc, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(ch)));
        out += esc;
      } else {
        out += ch;
      }
    }
    out += '"';
  }
  return out + "]";
}

// Binds the key filter of `keys_clause` to parameter i.
void bind_keys(Statement& s, int i, const RunKeys& keys) {
  if (keys) {
    s.bind(i, json_array(*keys));
  } else {
    s.bind_null(i);
  }
}

// "?i IS NULL OR <col> IN (the JSON array bound to ?i)"
std::string keys_clause(const char* column, int i) {
  const std::string p = std::to_string(i);
  std::string out = "(?";
  out += p;
  out += " IS NULL OR ";
  out += column;
  out += " IN (SELECT value FROM json_each(?";
  out += p;
  out += ")))";
  return out;
}

// Density ratio of parameter i, to a relative 1e-9 (sweep ranges may differ in the last bits
// from the number a user types).
std::string ratio_clause(int i) {
  const std::string p = std::to_string(i);
  std::string out = "abs(r.density_ratio - ?";
  out += p;
  out += ") <= 1e-9 * abs(?";
  out += p;
  out += ")";
  return out;
}

// Names of the columns of `table` (PRAGMA table_info).
std::set<std::string> table_columns(sqlite3* db, const char* table, const fs::path& path) {
  Statement s(db, (std::string("SELECT name FROM pragma_table_info('") + table + "')").c_str(), path);
  std::set<std::string> names;
  while (s.step()) names.insert(s.text(0));
  return names;
}

// "alias.name" where the table has the column, else "NULL" (a database of an older schema
// opened read-only reads the columns it lacks as NULL).
std::string column_or_null(const std::set<std::string>& have, const char* alias, std::string_view name) {
  const std::string n(name);
  return have.count(n) ? std::string(alias) + "." + n : std::string("NULL");
}

// The registry columns a table must have: (table, column) pairs.
std::vector<std::pair<const char*, std::string>> registry_columns() {
  std::vector<std::pair<const char*, std::string>> out;
  for (const ObservableSpec& o : kObservables)
    out.emplace_back(o.shape == ObservableShape::per_sample ? "samples" : "profile", std::string(o.name));
  for (const std::size_t i : plateau_observables()) {
    const std::string base(kObservables[i].plateau);
    for (const char* suffix : {"", "_stderr", "_block_stderr"}) out.emplace_back("summary", base + suffix);
  }
  return out;
}

std::string placeholders(int first, int count) {
  std::string out;
  for (int k = 0; k < count; ++k) out += (k ? ", ?" : "?") + std::to_string(first + k);
  return out;
}

// The runs columns read back; those a schema before v3 lacks read as NULL.
std::string run_columns(sqlite3* db, const fs::path& path) {
  const std::set<std::string> have = table_columns(db, "runs", path);
  return "r.key, r.density_ratio, r.replica, r.seed, r.axes, r.params_text, r.status, r.error, r.step, "
         "r.total_steps, r.time, r.duration, r.particle_steps_per_s, r.wall_seconds, r.engine_version, r.git_commit, "
         "r.host, r.updated_at, " +
         column_or_null(have, "r", "build_flags") + ", " + column_or_null(have, "r", "threads") + ", " +
         column_or_null(have, "r", "settle_wall_seconds");
}

RunRow read_run(const Statement& s) {
  RunRow r;
  r.key = s.text(0);
  r.density_ratio = s.real(1);
  r.replica = s.integer(2);
  r.seed = static_cast<uint64_t>(s.integer(3));
  r.axes_json = s.text(4);
  r.params_text = s.text(5);
  r.status = s.status(6);
  r.error = s.text(7);
  r.step = s.integer(8);
  r.total_steps = s.integer(9);
  r.time = s.real(10);
  r.duration = s.real(11);
  r.particle_steps_per_s = s.real(12);
  r.wall_seconds = s.real(13);
  r.engine_version = s.text(14);
  r.git_commit = s.text(15);
  r.host = s.text(16);
  r.updated_at = s.text(17);
  r.build_flags = s.text(18);
  r.threads = s.integer(19);
  r.settle_wall_seconds = s.real(20);
  return r;
}

}  // namespace

std::string Database::check_replaceable(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec) && !ec) return "";
  if (!fs::is_regular_file(path, ec))
    throw DatabaseError(path.string() + " is not a regular file: `study reindex` replaces only a results database file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DatabaseError("cannot read " + path.string() + ": " + std::strerror(errno));
  char header[100] = {};
  in.read(header, sizeof header);
  const std::streamsize got = in.gcount();
  if (got == 0) return "an empty file";
  if (got < static_cast<std::streamsize>(sizeof header) || std::memcmp(header, "SQLite format 3", 16) != 0)
    return "not an SQLite database (its header is damaged or it holds something else)";
  const auto field = [&](int offset) {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(header[offset + i]);
    return static_cast<int64_t>(static_cast<int32_t>(v));
  };
  const int64_t version = field(60);
  const int64_t app_id = field(68);
  if (app_id != 0 && app_id != kApplicationId)
    throw DatabaseError(path.string() + " is another program's SQLite database (application_id " +
                        std::to_string(app_id) + ", not segwave's " + std::to_string(kApplicationId) +
                        "): `study reindex` does not replace it; move it away and run the reindex again");
  if (app_id == kApplicationId && version > kKnownVersion)
    throw DatabaseError(path.string() + " is a segwave results database of schema version " + std::to_string(version) +
                        "; this segwave understands up to " + std::to_string(kKnownVersion) +
                        ": upgrade segwave (a reindex here would rewrite it in the older schema)");
  if (app_id == kApplicationId)
    return "a segwave results database of schema version " + std::to_string(version) +
           (version < 0 ? " (a damaged header)" : "");
  return "an SQLite file without segwave's application_id (empty, or its header is damaged)";
}

// A consistent snapshot for reads of several statements: a read transaction unless one is open.
class ReadSnapshot {
 public:
  ReadSnapshot(const Database& db, int depth, void (Database::*exec)(const char*) const)
      : db_(db), exec_(exec), own_(depth == 0) {
    if (own_) (db_.*exec_)("BEGIN");
  }
  ~ReadSnapshot() {
    if (!own_) return;
    try {
      (db_.*exec_)("COMMIT");
    } catch (...) {
    }
  }

 private:
  const Database& db_;
  void (Database::*exec_)(const char*) const;
  bool own_;
};

Database::Database(const fs::path& path, OpenMode mode) : path_(path) {
  const bool memory = path == ":memory:";
  if (!memory) {
    std::error_code ec;
    const bool exists = fs::exists(path, ec);
    if (!exists && mode == OpenMode::read_only)
      throw DatabaseError("no results database at " + path.string() + " (has the study been run?)");
    if (exists && fs::is_regular_file(path, ec) && fs::file_size(path, ec) > 0) probe_existing(path);
  }
  open_connection(mode == OpenMode::read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  try {
    configure(mode);
    if (mode == OpenMode::read_write) {
      migrate();
    } else {
      const int version = schema_version();
      // Older schemas are read as they are: the columns they lack read as NULL.
      if (version < 1 || version > kSchemaVersion)
        throw DatabaseError(path.string() + " has schema version " + std::to_string(version) + ", expected 1 to " +
                            std::to_string(kSchemaVersion) + (version == 0 ? " (an empty database)" : "") +
                            ": open it read-write (study run or study reindex) to create or migrate it");
    }
  } catch (...) {
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw;
  }
}

Database::~Database() { sqlite3_close_v2(db_); }

void Database::open_connection(int flags) {
  const int rc = sqlite3_open_v2(path_.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = error_text(db_, rc);
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw DatabaseError("cannot open " + path_.string() + ": " + msg);
  }
  sqlite3_extended_result_codes(db_, 1);
}

void Database::configure(OpenMode mode) {
  sqlite3_busy_timeout(db_, static_cast<int>(kBusyTimeout.count()));
  exec("PRAGMA foreign_keys = ON");
  if (mode == OpenMode::read_only) {
    exec("PRAGMA query_only = ON");
    return;
  }
  Statement wal(db_, "PRAGMA journal_mode = WAL", path_);
  const std::string journal = wal.step() ? wal.text(0) : std::string();
  if (journal != "wal" && journal != "memory")
    throw DatabaseError("cannot switch " + path_.string() + " to WAL mode (journal mode is '" + journal +
                        "'): is it on a network file system?");
  exec("PRAGMA synchronous = FULL");  // a committed transaction survives a power cut
}

void Database::exec(const char* sql) const {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    if ((rc & 0xff) == SQLITE_BUSY) msg = error_text(db_, rc);
    throw DatabaseError(msg + " [" + std::string(sql).substr(0, 40) + "]" + where(path_));
  }
}

int Database::schema_version() const { return static_cast<int>(pragma_int(db_, "PRAGMA user_version", path_)); }

bool Database::registry_columns_present() const {
  std::map<std::string, std::set<std::string>> have;
  for (const auto& [table, column] : registry_columns()) {
    auto it = have.find(table);
    if (it == have.end()) it = have.emplace(table, table_columns(db_, table, path_)).first;
    if (!it->second.count(column)) return false;
  }
  return true;
}

void Database::add_registry_columns() {
  std::map<std::string, std::set<std::string>> have;
  for (const auto& [table, column] : registry_columns()) {
    auto it = have.find(table);
    if (it == have.end()) it = have.emplace(table, table_columns(db_, table, path_)).first;
    if (it->second.count(column)) continue;
    exec(("ALTER TABLE " + std::string(table) + " ADD COLUMN " + column + " REAL").c_str());
    it->second.insert(column);
  }
}

void Database::migrate() {
  // Cheap check first: an up-to-date database needs no write lock (readers open read-write too).
  if (schema_version() == kSchemaVersion && registry_columns_present()) return;
  Transaction tx(*this);
  const int version = schema_version();  // again, under the write lock: another process may have migrated
  if (version < 0)
    throw DatabaseError(path_.string() + " has schema version " + std::to_string(version) +
                        ": not a version segwave writes (a damaged file; `study reindex` rebuilds it)");
  if (version > kKnownVersion)
    throw DatabaseError(path_.string() + " has schema version " + std::to_string(version) +
                        "; this segwave understands up to " + std::to_string(kKnownVersion) + ": upgrade segwave");
  for (int v = version + 1; v <= kKnownVersion; ++v) {
    exec(kMigrations[v - 1]);
    exec(("PRAGMA user_version = " + std::to_string(v)).c_str());
  }
  add_registry_columns();
  tx.commit();
}

void Database::upsert_study(const std::string& name, const std::string& sweep_path, const std::string& sweep_text) {
  Transaction tx(*this);
  Statement s(db_,
              (std::string("INSERT INTO study (id, name, sweep_path, sweep_text, created_at, updated_at) "
                           "VALUES (1, ?1, ?2, ?3, ") +
               kNow + ", " + kNow +
               ") ON CONFLICT (id) DO UPDATE SET name = excluded.name, sweep_path = excluded.sweep_path, "
               "sweep_text = excluded.sweep_text, updated_at = excluded.updated_at")
                  .c_str(),
              path_);
  s.bind(1, name).bind(2, sweep_path).bind(3, sweep_text).run();
  tx.commit();
}

void Database::write_run_row(const RunRow& r) {
  if (r.key.empty()) throw std::invalid_argument("run row without a key");
  Statement s(db_,
              (std::string("INSERT INTO runs (key, density_ratio, replica, seed, axes, params_text, status, error, "
                           "step, total_steps, time, duration, particle_steps_per_s, wall_seconds, engine_version, "
                           "git_commit, host, build_flags, threads, settle_wall_seconds, updated_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, "
                           "?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?19, ?20, ?21, COALESCE(?18, ") +
               kNow +
               ")) ON CONFLICT (key) DO UPDATE SET density_ratio = excluded.density_ratio, replica = "
               "excluded.replica, seed = excluded.seed, axes = excluded.axes, params_text = excluded.params_text, "
               "status = excluded.status, error = excluded.error, step = excluded.step, total_steps = "
               "excluded.total_steps, time = excluded.time, duration = excluded.duration, particle_steps_per_s = "
               "excluded.particle_steps_per_s, wall_seconds = excluded.wall_seconds, engine_version = "
               "excluded.engine_version, git_commit = excluded.git_commit, host = excluded.host, build_flags = "
               "excluded.build_flags, threads = excluded.threads, settle_wall_seconds = excluded.settle_wall_seconds, "
               "updated_at = excluded.updated_at")
                  .c_str(),
              path_);
  s.bind(1, r.key)
      .bind(2, r.density_ratio)
      .bind(3, r.replica)
      .bind(4, static_cast<int64_t>(r.seed))
      .bind(5, r.axes_json.empty() ? std::string("{}") : r.axes_json)
      .bind(6, r.params_text)
      .bind(7, std::string(run_status_name(r.status)))
      .bind_text_or_null(8, r.error)
      .bind(9, r.step)
      .bind(10, r.total_steps)
      .bind(11, r.time)
      .bind(12, r.duration)
      .bind(13, r.particle_steps_per_s)
      .bind(14, r.wall_seconds)
      .bind_text_or_null(15, r.engine_version)
      .bind_text_or_null(16, r.git_commit)
      .bind_text_or_null(17, r.host)
      .bind_text_or_null(18, r.updated_at)
      .bind_text_or_null(19, r.build_flags);
  if (r.threads > 0) s.bind(20, r.threads);  // unbound: NULL (not recorded)
  s.bind(21, r.settle_wall_seconds);
  try {
    s.run();
  } catch (const DatabaseError& e) {
    throw DatabaseError("writing run " + r.key + ": " + e.what());
  }
}

void Database::upsert_run(const RunRow& run) {
  Transaction tx(*this);
  write_run_row(run);
  tx.commit();
}

void Database::ingest_run(const RunRow& run, const ObservationLog& log, const PlateauWindow& window) {
  check_log(log);
  const PlateauStats plateau = plateau_average(log, window);  // validates the window
  Transaction tx(*this);
  write_run_row(run);
  fault("run");

  Statement del_profile(db_, "DELETE FROM profile WHERE run_key = ?1", path_);
  del_profile.bind(1, run.key).run();
  Statement del_samples(db_, "DELETE FROM samples WHERE run_key = ?1", path_);
  del_samples.bind(1, run.key).run();

  // Samples: step, time and one column per per-sample observable; profile: one row per slice
  // with one column per per-slice observable (registry order).
  std::vector<std::size_t> per_sample, per_slice;
  for (std::size_t i = 0; i < kObservableCount; ++i)
    (kObservables[i].shape == ObservableShape::per_sample ? per_sample : per_slice).push_back(i);
  std::string sample_sql = "INSERT INTO samples (run_key, idx, step, time";
  for (const std::size_t i : per_sample) sample_sql += ", " + std::string(kObservables[i].name);
  sample_sql += ") VALUES (" + placeholders(1, 4 + static_cast<int>(per_sample.size())) + ")";
  Statement sample(db_, sample_sql.c_str(), path_);
  for (std::size_t m = 0; m < log.samples(); ++m) {
    sample.bind(1, run.key).bind(2, static_cast<int64_t>(m)).bind(3, log.step[m]).bind(4, log.time[m]);
    for (std::size_t c = 0; c < per_sample.size(); ++c) sample.bind(5 + static_cast<int>(c), log.columns[per_sample[c]][m]);
    sample.run();
  }
  fault("samples");

  std::string profile_sql = "INSERT INTO profile (run_key, sample_idx, slice_idx, z";
  for (const std::size_t i : per_slice) profile_sql += ", " + std::string(kObservables[i].name);
  profile_sql += ") VALUES (" + placeholders(1, 4 + static_cast<int>(per_slice.size())) + ")";
  Statement profile(db_, profile_sql.c_str(), path_);
  const std::size_t slices = log.slices();
  for (std::size_t m = 0; m < log.samples(); ++m)
    for (std::size_t k = 0; k < slices; ++k) {
      profile.bind(1, run.key)
          .bind(2, static_cast<int64_t>(m))
          .bind(3, static_cast<int64_t>(k))
          .bind(4, log.slice_z[k]);
      for (std::size_t c = 0; c < per_slice.size(); ++c)
        profile.bind(5 + static_cast<int>(c), log.columns[per_slice[c]][m * slices + k]);
      profile.run();
    }
  fault("profile");

  Statement del_summary(db_, "DELETE FROM summary WHERE run_key = ?1", path_);
  del_summary.bind(1, run.key).run();
  const std::vector<PlateauStats> plateaus = plateau_averages(log, window);
  std::string summary_sql =
      "INSERT INTO summary (run_key, window_start, window_end, window_samples, front_arrival_time, "
      "front_high_arrival_time, penetration_max, samples, last_time";
  for (const std::size_t i : plateau_observables()) {
    const std::string base(kObservables[i].plateau);
    summary_sql += ", " + base + ", " + base + "_stderr, " + base + "_block_stderr";
  }
  summary_sql += ") VALUES (" + placeholders(1, 9 + 3 * static_cast<int>(plateaus.size())) + ")";
  Statement summary(db_, summary_sql.c_str(), path_);
  summary.bind(1, run.key)
      .bind(2, window.start)
      .bind(3, window.end)
      .bind(4, plateau.samples)
      .bind(5, front_arrival_time(log))
      .bind(6, front_high_arrival_time(log))
      .bind(7, penetration_max(log))
      .bind(8, static_cast<int64_t>(log.samples()))
      .bind(9, log.samples() ? log.time.back() : kNaN);
  for (std::size_t k = 0; k < plateaus.size(); ++k) {
    const int at = 10 + 3 * static_cast<int>(k);
    summary.bind(at, plateaus[k].mean).bind(at + 1, plateaus[k].standard_error).bind(at + 2, plateaus[k].block_standard_error);
  }
  summary.run();
  fault("summary");
  tx.commit();
}

std::optional<StudyRow> Database::study() const {
  Statement s(db_, "SELECT name, sweep_path, sweep_text, created_at, updated_at FROM study WHERE id = 1", path_);
  if (!s.step()) return std::nullopt;
  return StudyRow{s.text(0), s.text(1), s.text(2), s.text(3), s.text(4)};
}

std::vector<RunRow> Database::runs(const RunKeys& keys) const {
  Statement s(db_,
              ("SELECT " + run_columns(db_, path_) + " FROM runs r WHERE " + keys_clause("r.key", 1) +
               " ORDER BY r.density_ratio, r.replica, r.key")
                  .c_str(),
              path_);
  bind_keys(s, 1, keys);
  std::vector<RunRow> rows;
  while (s.step()) rows.push_back(read_run(s));
  return rows;
}

std::optional<RunRow> Database::run(const std::string& key) const {
  Statement s(db_, ("SELECT " + run_columns(db_, path_) + " FROM runs r WHERE r.key = ?1").c_str(), path_);
  s.bind(1, key);
  if (!s.step()) return std::nullopt;
  return read_run(s);
}

std::optional<SummaryRow> Database::summary(const std::string& key) const {
  const std::set<std::string> have = table_columns(db_, "summary", path_);
  std::string sql =
      "SELECT s.run_key, s.window_start, s.window_end, s.window_samples, s.front_arrival_time, " +
      column_or_null(have, "s", "front_high_arrival_time") + ", s.penetration_max, s.samples, s.last_time";
  for (const std::size_t i : plateau_observables()) {
    const std::string base(kObservables[i].plateau);
    for (const char* suffix : {"", "_stderr", "_block_stderr"}) sql += ", " + column_or_null(have, "s", base + suffix);
  }
  sql += " FROM summary s WHERE s.run_key = ?1";
  Statement s(db_, sql.c_str(), path_);
  s.bind(1, key);
  if (!s.step()) return std::nullopt;
  SummaryRow r;
  r.run_key = s.text(0);
  r.window_start = s.real(1);
  r.window_end = s.real(2);
  r.window_samples = s.integer(3);
  r.front_arrival_time = s.real(4);
  r.front_high_arrival_time = s.real(5);
  r.penetration_max = s.real(6);
  r.samples = s.integer(7);
  r.last_time = s.real(8);
  for (std::size_t k = 0; k < plateau_observables().size(); ++k) {
    const int at = 9 + 3 * static_cast<int>(k);
    PlateauStats p;
    p.mean = s.real(at);
    p.standard_error = s.real(at + 1);
    p.block_standard_error = s.real(at + 2);
    r.plateau.push_back(p);
  }
  if (!r.plateau.empty()) r.plateau[0].samples = r.window_samples;
  return r;
}

ObservationLog Database::observations(const std::string& key) const {
  ReadSnapshot snapshot(*this, transaction_depth_, &Database::exec);
  ObservationLog log;
  std::vector<std::size_t> per_sample, per_slice;
  for (std::size_t i = 0; i < kObservableCount; ++i)
    (kObservables[i].shape == ObservableShape::per_sample ? per_sample : per_slice).push_back(i);
  const std::set<std::string> sample_columns = table_columns(db_, "samples", path_);
  std::string sql = "SELECT sa.step, sa.time";
  for (const std::size_t i : per_sample) sql += ", " + column_or_null(sample_columns, "sa", kObservables[i].name);
  sql += " FROM samples sa WHERE sa.run_key = ?1 ORDER BY sa.idx";
  Statement s(db_, sql.c_str(), path_);
  s.bind(1, key);
  while (s.step()) {
    log.step.push_back(s.integer(0));
    log.time.push_back(s.real(1));
    for (std::size_t c = 0; c < per_sample.size(); ++c) log.columns[per_sample[c]].push_back(s.real(2 + static_cast<int>(c)));
  }
  const std::set<std::string> profile_columns = table_columns(db_, "profile", path_);
  std::string psql = "SELECT p.sample_idx, p.slice_idx, p.z";
  for (const std::size_t i : per_slice) psql += ", " + column_or_null(profile_columns, "p", kObservables[i].name);
  psql += " FROM profile p WHERE p.run_key = ?1 ORDER BY p.sample_idx, p.slice_idx";
  Statement p(db_, psql.c_str(), path_);
  p.bind(1, key);
  while (p.step()) {
    if (p.integer(0) == 0) log.slice_z.push_back(p.real(2));
    for (std::size_t c = 0; c < per_slice.size(); ++c) log.columns[per_slice[c]].push_back(p.real(3 + static_cast<int>(c)));
  }
  return log;
}

std::vector<double> Database::density_ratios(const RunKeys& keys) const {
  Statement s(db_,
              ("SELECT DISTINCT r.density_ratio FROM runs r WHERE " + keys_clause("r.key", 1) +
               " ORDER BY r.density_ratio")
                  .c_str(),
              path_);
  bind_keys(s, 1, keys);
  std::vector<double> ratios;
  while (s.step()) ratios.push_back(s.real(0));
  return ratios;
}

std::vector<Fig2Row> Database::query_fig2(const RunKeys& keys) const {
  const std::set<std::string> have = table_columns(db_, "summary", path_);
  const std::vector<std::size_t>& plateau = plateau_observables();
  std::string sql = "SELECT r.density_ratio";
  for (const std::size_t i : plateau) {
    const std::string base(kObservables[i].plateau);
    sql += ", " + column_or_null(have, "s", base) + ", " + column_or_null(have, "s", base + "_stderr");
  }
  sql += " FROM runs r JOIN summary s ON s.run_key = r.key WHERE r.status = 'done' AND s.q_inf IS NOT NULL AND " +
         keys_clause("r.key", 1) + " ORDER BY r.density_ratio, r.replica, r.key";
  Statement s(db_, sql.c_str(), path_);
  bind_keys(s, 1, keys);
  // Per ratio and plateau observable: the runs' values (NULL ones left out) and the first run's
  // own standard error (used when there is one run).
  struct Group {
    double ratio;
    int64_t runs = 0;
    std::vector<std::vector<double>> values;
    std::vector<double> own_stderr;
  };
  std::vector<Group> groups;
  while (s.step()) {
    const double ratio = s.real(0);
    if (groups.empty() || groups.back().ratio != ratio) {
      Group g{ratio, 0, std::vector<std::vector<double>>(plateau.size()), {}};
      for (std::size_t k = 0; k < plateau.size(); ++k) g.own_stderr.push_back(s.real(2 + 2 * static_cast<int>(k)));
      groups.push_back(std::move(g));
    }
    Group& g = groups.back();
    ++g.runs;
    for (std::size_t k = 0; k < plateau.size(); ++k) {
      const double v = s.real(1 + 2 * static_cast<int>(k));
      if (std::isfinite(v)) g.values[k].push_back(v);
    }
  }
  std::vector<Fig2Row> rows;
  for (const Group& g : groups) {
    Fig2Row row;
    row.density_ratio = g.ratio;
    row.runs = g.runs;
    for (std::size_t k = 0; k < plateau.size(); ++k) {
      const std::vector<double>& v = g.values[k];
      const auto n = static_cast<double>(v.size());
      double mean = kNaN, error = v.size() == 1 ? g.own_stderr[k] : kNaN;
      if (!v.empty()) {
        double sum = 0.0;
        for (const double q : v) sum += q;  // in replica order: the same bits every time
        mean = sum / n;
      }
      if (v.size() >= 2) {
        double ss = 0.0;
        for (const double q : v) ss += (q - mean) * (q - mean);
        error = std::sqrt(ss / (n - 1.0)) / std::sqrt(n);
      }
      if (k == 0) {
        row.q_inf = mean;
        row.q_inf_stderr = error;
      } else {
        row.mean.push_back(mean);
        row.standard_error.push_back(error);
      }
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

namespace {
// The per-sample or per-slice registry entries, in registry order, except those named in `skip`.
std::vector<std::size_t> registry_entries(ObservableShape shape, std::initializer_list<std::string_view> skip = {}) {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < kObservableCount; ++i)
    if (kObservables[i].shape == shape && std::find(skip.begin(), skip.end(), kObservables[i].name) == skip.end())
      out.push_back(i);
  return out;
}

// Reads every row of `s` into a table of `columns`: the first `text_column` (or none, -1) as
// text, the `integer_columns` as integers, the rest as numbers.
Table read_table(Statement& s, std::vector<std::string> columns, int text_column, std::set<int> integer_columns) {
  Table t{std::move(columns), {}};
  while (s.step()) {
    std::vector<Cell> row;
    for (int c = 0; c < static_cast<int>(t.columns.size()); ++c) {
      if (c == text_column) {
        row.emplace_back(s.text(c));
      } else if (integer_columns.count(c)) {
        row.emplace_back(s.integer(c));
      } else {
        row.emplace_back(s.real(c));
      }
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}
}  // namespace

Table Database::query_front(double density_ratio, const RunKeys& keys) const {
  const std::set<std::string> have = table_columns(db_, "samples", path_);
  std::vector<std::string> columns = {"t", "z_front", "penetration", "replica", "run_key"};
  std::string sql = "SELECT sa.time, sa.front, sa.penetration, r.replica, r.key";
  for (std::size_t i = 0; i < kObservableCount; ++i) {
    const ObservableSpec& o = kObservables[i];
    if (o.front_column.empty() || o.name == "front" || o.name == "penetration") continue;
    columns.emplace_back(o.front_column);
    sql += ", " + column_or_null(have, "sa", o.name);
  }
  sql += " FROM runs r JOIN samples sa ON sa.run_key = r.key WHERE " + ratio_clause(1) + " AND " +
         keys_clause("r.key", 2) + " ORDER BY r.replica, r.key, sa.idx";
  Statement s(db_, sql.c_str(), path_);
  s.bind(1, density_ratio);
  bind_keys(s, 2, keys);
  return read_table(s, std::move(columns), 4, {3});
}

Table Database::query_profile(double density_ratio, const RunKeys& keys) const {
  const std::set<std::string> have = table_columns(db_, "profile", path_);
  std::vector<std::string> columns = {"t", "z", "q", "replica", "run_key"};
  std::string sql = "SELECT sa.time, p.z, p.q, r.replica, r.key";
  for (const std::size_t i : registry_entries(ObservableShape::per_slice, {"q"})) {
    columns.emplace_back(kObservables[i].name);
    sql += ", " + column_or_null(have, "p", kObservables[i].name);
  }
  sql += " FROM runs r JOIN samples sa ON sa.run_key = r.key JOIN profile p ON p.run_key = sa.run_key AND "
         "p.sample_idx = sa.idx WHERE " +
         ratio_clause(1) + " AND " + keys_clause("r.key", 2) + " ORDER BY r.replica, r.key, p.sample_idx, p.slice_idx";
  Statement s(db_, sql.c_str(), path_);
  s.bind(1, density_ratio);
  bind_keys(s, 2, keys);
  return read_table(s, std::move(columns), 4, {3});
}

Table Database::query_samples(double density_ratio, const RunKeys& keys) const {
  const std::set<std::string> have = table_columns(db_, "samples", path_);
  std::vector<std::string> columns = {"t"};
  std::string sql = "SELECT sa.time";
  for (const std::size_t i : registry_entries(ObservableShape::per_sample)) {
    columns.emplace_back(kObservables[i].name);
    sql += ", " + column_or_null(have, "sa", kObservables[i].name);
  }
  columns.insert(columns.end(), {"replica", "run_key"});
  sql += ", r.replica, r.key FROM runs r JOIN samples sa ON sa.run_key = r.key WHERE " + ratio_clause(1) + " AND " +
         keys_clause("r.key", 2) + " ORDER BY r.replica, r.key, sa.idx";
  Statement s(db_, sql.c_str(), path_);
  s.bind(1, density_ratio);
  bind_keys(s, 2, keys);
  const int n = static_cast<int>(columns.size());
  return read_table(s, std::move(columns), n - 1, {n - 2});
}

std::vector<StatusRow> Database::query_status(const RunKeys& keys) const {
  Statement s(db_,
              ("SELECT r.key, r.density_ratio, r.replica, r.status, r.step, r.total_steps, r.time, r.duration, "
               "r.particle_steps_per_s, s.q_inf, s.q_inf_stderr, r.error FROM runs r LEFT JOIN summary s ON "
               "s.run_key = r.key WHERE " +
               keys_clause("r.key", 1) + " ORDER BY r.density_ratio, r.replica, r.key")
                  .c_str(),
              path_);
  bind_keys(s, 1, keys);
  std::vector<StatusRow> rows;
  while (s.step()) {
    StatusRow r;
    r.key = s.text(0);
    r.density_ratio = s.real(1);
    r.replica = s.integer(2);
    r.status = s.status(3);
    r.step = s.integer(4);
    r.total_steps = s.integer(5);
    r.time = s.real(6);
    r.duration = s.real(7);
    r.particle_steps_per_s = s.real(8);
    r.q_inf = s.real(9);
    r.q_inf_stderr = s.real(10);
    r.error = s.text(11);
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace segwave::db
