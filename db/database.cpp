// The one file that talks to SQLite.
#include "database.h"

#include <sqlite3.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>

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
      throw DatabaseError(path.string() + " is not an SQLite database (a segwave results database was expected)");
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
    throw DatabaseError(path.string() + " is not a readable SQLite database: " + e.what());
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

constexpr const char* kRunColumns =
    "r.key, r.density_ratio, r.replica, r.seed, r.axes, r.params_text, r.status, r.error, r.step, r.total_steps, "
    "r.time, r.duration, r.particle_steps_per_s, r.wall_seconds, r.engine_version, r.git_commit, r.host, "
    "r.updated_at";

RunRow read_run(const Statement& s) {
  RunRow r;
  r.key = s.text(0);
  r.density_ratio = s.real(1);
  r.replica = s.integer(2);
  r.seed = static_cast<uint64_t>(s.integer(3));
  r.axes_json = s.text(4);
  r.params_text = s.text(5);
  r.status = run_status_from_name(s.text(6));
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
  return r;
}

}  // namespace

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
      if (version != kSchemaVersion)
        throw DatabaseError(path.string() + " has schema version " + std::to_string(version) + ", expected " +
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

void Database::migrate() {
  // Cheap check first: an up-to-date database needs no write lock (readers open read-write too).
  if (schema_version() == kSchemaVersion) return;
  Transaction tx(*this);
  const int version = schema_version();  // again, under the write lock: another process may have migrated
  if (version > kKnownVersion)
    throw DatabaseError(path_.string() + " has schema version " + std::to_string(version) +
                        "; this segwave understands up to " + std::to_string(kKnownVersion) + ": upgrade segwave");
  for (int v = version + 1; v <= kKnownVersion; ++v) {
    exec(kMigrations[v - 1]);
    exec(("PRAGMA user_version = " + std::to_string(v)).c_str());
  }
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
                           "git_commit, host, updated_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, "
                           "?13, ?14, ?15, ?16, ?17, COALESCE(?18, ") +
               kNow +
               ")) ON CONFLICT (key) DO UPDATE SET density_ratio = excluded.density_ratio, replica = "
               "excluded.replica, seed = excluded.seed, axes = excluded.axes, params_text = excluded.params_text, "
               "status = excluded.status, error = excluded.error, step = excluded.step, total_steps = "
               "excluded.total_steps, time = excluded.time, duration = excluded.duration, particle_steps_per_s = "
               "excluded.particle_steps_per_s, wall_seconds = excluded.wall_seconds, engine_version = "
               "excluded.engine_version, git_commit = excluded.git_commit, host = excluded.host, updated_at = "
               "excluded.updated_at")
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
      .bind_text_or_null(18, r.updated_at);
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

  Statement sample(db_,
                   "INSERT INTO samples (run_key, idx, step, time, kinetic_energy, max_overlap, "
                   "contacts_per_particle, wall_contacts_per_particle, angle_of_repose, q_mean, front, penetration) "
                   "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)",
                   path_);
  for (std::size_t i = 0; i < log.samples(); ++i) {
    sample.bind(1, run.key)
        .bind(2, static_cast<int64_t>(i))
        .bind(3, log.step[i])
        .bind(4, log.time[i])
        .bind(5, log.kinetic_energy[i])
        .bind(6, log.max_overlap[i])
        .bind(7, log.contacts_per_particle[i])
        .bind(8, log.wall_contacts_per_particle[i])
        .bind(9, log.angle_of_repose[i])
        .bind(10, log.q_mean[i])
        .bind(11, log.front[i])
        .bind(12, log.penetration[i])
        .run();
  }
  fault("samples");

  Statement profile(db_, "INSERT INTO profile (run_key, sample_idx, slice_idx, z, q) VALUES (?1, ?2, ?3, ?4, ?5)",
                    path_);
  const std::size_t slices = log.slices();
  for (std::size_t i = 0; i < log.samples(); ++i)
    for (std::size_t k = 0; k < slices; ++k)
      profile.bind(1, run.key)
          .bind(2, static_cast<int64_t>(i))
          .bind(3, static_cast<int64_t>(k))
          .bind(4, log.slice_z[k])
          .bind(5, log.q[i * slices + k])
          .run();
  fault("profile");

  Statement del_summary(db_, "DELETE FROM summary WHERE run_key = ?1", path_);
  del_summary.bind(1, run.key).run();
  Statement summary(db_,
                    "INSERT INTO summary (run_key, q_inf, q_inf_stderr, q_inf_block_stderr, window_start, "
                    "window_end, window_samples, front_arrival_time, penetration_max, samples, last_time) "
                    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
                    path_);
  summary.bind(1, run.key)
      .bind(2, plateau.mean)
      .bind(3, plateau.standard_error)
      .bind(4, plateau.block_standard_error)
      .bind(5, window.start)
      .bind(6, window.end)
      .bind(7, plateau.samples)
      .bind(8, front_arrival_time(log))
      .bind(9, penetration_max(log))
      .bind(10, static_cast<int64_t>(log.samples()))
      .bind(11, log.samples() ? log.time.back() : kNaN)
      .run();
  fault("summary");
  tx.commit();
}

bool Database::delete_run(const std::string& key) {
  Transaction tx(*this);
  Statement s(db_, "DELETE FROM runs WHERE key = ?1", path_);  // cascades to samples, profile, summary
  s.bind(1, key).run();
  const bool deleted = sqlite3_changes(db_) > 0;
  tx.commit();
  return deleted;
}

std::optional<StudyRow> Database::study() const {
  Statement s(db_, "SELECT name, sweep_path, sweep_text, created_at, updated_at FROM study WHERE id = 1", path_);
  if (!s.step()) return std::nullopt;
  return StudyRow{s.text(0), s.text(1), s.text(2), s.text(3), s.text(4)};
}

std::vector<RunRow> Database::runs(const RunKeys& keys) const {
  Statement s(db_,
              (std::string("SELECT ") + kRunColumns + " FROM runs r WHERE " + keys_clause("r.key", 1) +
               " ORDER BY r.density_ratio, r.replica, r.key")
                  .c_str(),
              path_);
  bind_keys(s, 1, keys);
  std::vector<RunRow> rows;
  while (s.step()) rows.push_back(read_run(s));
  return rows;
}

std::optional<RunRow> Database::run(const std::string& key) const {
  Statement s(db_, (std::string("SELECT ") + kRunColumns + " FROM runs r WHERE r.key = ?1").c_str(), path_);
  s.bind(1, key);
  if (!s.step()) return std::nullopt;
  return read_run(s);
}

std::optional<SummaryRow> Database::summary(const std::string& key) const {
  Statement s(db_,
              "SELECT run_key, q_inf, q_inf_stderr, q_inf_block_stderr, window_start, window_end, window_samples, "
              "front_arrival_time, penetration_max, samples, last_time FROM summary WHERE run_key = ?1",
              path_);
  s.bind(1, key);
  if (!s.step()) return std::nullopt;
  SummaryRow r;
  r.run_key = s.text(0);
  r.q_inf = s.real(1);
  r.q_inf_stderr = s.real(2);
  r.q_inf_block_stderr = s.real(3);
  r.window_start = s.real(4);
  r.window_end = s.real(5);
  r.window_samples = s.integer(6);
  r.front_arrival_time = s.real(7);
  r.penetration_max = s.real(8);
  r.samples = s.integer(9);
  r.last_time = s.real(10);
  return r;
}

ObservationLog Database::observations(const std::string& key) const {
  ReadSnapshot snapshot(*this, transaction_depth_, &Database::exec);
  ObservationLog log;
  Statement s(db_,
              "SELECT step, time, kinetic_energy, max_overlap, contacts_per_particle, wall_contacts_per_particle, "
              "angle_of_repose, q_mean, front, penetration FROM samples WHERE run_key = ?1 ORDER BY idx",
              path_);
  s.bind(1, key);
  while (s.step()) {
    log.step.push_back(s.integer(0));
    log.time.push_back(s.real(1));
    log.kinetic_energy.push_back(s.real(2));
    log.max_overlap.push_back(s.real(3));
    log.contacts_per_particle.push_back(s.real(4));
    log.wall_contacts_per_particle.push_back(s.real(5));
    log.angle_of_repose.push_back(s.real(6));
    log.q_mean.push_back(s.real(7));
    log.front.push_back(s.real(8));
    log.penetration.push_back(s.real(9));
  }
  Statement p(db_, "SELECT sample_idx, slice_idx, z, q FROM profile WHERE run_key = ?1 ORDER BY sample_idx, slice_idx",
              path_);
  p.bind(1, key);
  while (p.step()) {
    if (p.integer(0) == 0) log.slice_z.push_back(p.real(2));
    log.q.push_back(p.real(3));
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
  Statement s(db_,
              ("SELECT r.density_ratio, s.q_inf, s.q_inf_stderr FROM runs r JOIN summary s ON s.run_key = r.key "
               "WHERE r.status = 'done' AND s.q_inf IS NOT NULL AND " +
               keys_clause("r.key", 1) + " ORDER BY r.density_ratio, r.replica, r.key")
                  .c_str(),
              path_);
  bind_keys(s, 1, keys);
  struct Group {
    double ratio;
    std::vector<double> q_inf;
    double own_stderr;
  };
  std::vector<Group> groups;
  while (s.step()) {
    const double ratio = s.real(0);
    if (groups.empty() || groups.back().ratio != ratio) groups.push_back({ratio, {}, s.real(2)});
    groups.back().q_inf.push_back(s.real(1));
  }
  std::vector<Fig2Row> rows;
  for (const Group& g : groups) {
    const auto n = static_cast<double>(g.q_inf.size());
    double sum = 0.0;
    for (const double q : g.q_inf) sum += q;  // in replica order: the same bits every time
    Fig2Row row{g.ratio, sum / n, g.own_stderr, static_cast<int64_t>(g.q_inf.size())};
    if (g.q_inf.size() >= 2) {
      double ss = 0.0;
      for (const double q : g.q_inf) ss += (q - row.q_inf) * (q - row.q_inf);
      row.q_inf_stderr = std::sqrt(ss / (n - 1.0)) / std::sqrt(n);
    }
    rows.push_back(row);
  }
  return rows;
}

std::vector<FrontRow> Database::query_front(double density_ratio, const RunKeys& keys) const {
  Statement s(db_,
              ("SELECT sa.time, sa.front, sa.penetration, r.replica, r.key FROM runs r JOIN samples sa ON "
               "sa.run_key = r.key WHERE " +
               ratio_clause(1) + " AND " + keys_clause("r.key", 2) + " ORDER BY r.replica, r.key, sa.idx")
                  .c_str(),
              path_);
  s.bind(1, density_ratio);
  bind_keys(s, 2, keys);
  std::vector<FrontRow> rows;
  while (s.step()) rows.push_back({s.real(0), s.real(1), s.real(2), s.integer(3), s.text(4)});
  return rows;
}

std::vector<ProfileRow> Database::query_profile(double density_ratio, const RunKeys& keys) const {
  Statement s(db_,
              ("SELECT sa.time, p.z, p.q, r.replica, r.key FROM runs r JOIN samples sa ON sa.run_key = r.key "
               "JOIN profile p ON p.run_key = sa.run_key AND p.sample_idx = sa.idx WHERE " +
               ratio_clause(1) + " AND " + keys_clause("r.key", 2) +
               " ORDER BY r.replica, r.key, p.sample_idx, p.slice_idx")
                  .c_str(),
              path_);
  s.bind(1, density_ratio);
  bind_keys(s, 2, keys);
  std::vector<ProfileRow> rows;
  while (s.step()) rows.push_back({s.real(0), s.real(1), s.real(2), s.integer(3), s.text(4)});
  return rows;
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
    r.status = run_status_from_name(s.text(3));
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
