#include "catalogue.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "database.h"
#include "format.h"
#include "progress.h"
#include "shared_fs.h"
#include "version.h"

namespace segwave {

namespace fs = std::filesystem;

namespace {

db::PlateauWindow window_of(const Sweep& sweep) { return {sweep.run.plateau_start, sweep.run.plateau_end}; }

std::vector<std::string> keys_of(const Sweep& sweep) {
  std::vector<std::string> keys;
  for (const RunSpec& r : sweep.runs) keys.push_back(r.key);
  return keys;
}

}  // namespace

Catalogue::Catalogue(const Sweep& sweep, bool create)
    : sweep_(sweep), status_(sweep.runs.size(), RunStatus::pending), error_(sweep.runs.size()), seen_(sweep.runs.size()) {
  const fs::path out = sweep.output_dir;
  const fs::path file = db::Database::file_in(out);
  if (create) {
    prepare_output(sweep);
    // The database first: one of a newer schema is refused before anything else is created.
    db_ = std::make_unique<db::Database>(file, db::OpenMode::read_write);
    remember_file();
    fs::create_directories(out / "runs");
  } else {
    if (!fs::exists(file))
      throw std::invalid_argument(file.string() + ": no results yet; run `study run " + sweep.file.string() +
                                  "` first");
    db_ = std::make_unique<db::Database>(file, db::OpenMode::read_only);
  }
}

Catalogue::Catalogue(const Sweep& sweep, const fs::path& file)
    : sweep_(sweep), status_(sweep.runs.size(), RunStatus::pending), error_(sweep.runs.size()), seen_(sweep.runs.size()) {
  prepare_output(sweep);
  db_ = std::make_unique<db::Database>(file, db::OpenMode::read_write);
  remember_file();
  fs::create_directories(sweep.output_dir / "runs");
}

Catalogue::~Catalogue() = default;

void Catalogue::prepare_output(const Sweep& sweep) {
  const fs::path out = sweep.output_dir;
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || ::access(out.c_str(), W_OK) != 0)
    throw std::invalid_argument(sweep.file.string() + ": [study] output = " + out.string() +
                                ": cannot create or write this directory (" +
                                (ec ? ec.message() : std::string("permission denied")) + ")");
}

void Catalogue::remember_file() {
  struct stat st {};
  opened_ = ::stat(db_->path().c_str(), &st) == 0 ? std::pair<uint64_t, uint64_t>(st.st_dev, st.st_ino)
                                                  : std::pair<uint64_t, uint64_t>(0, 0);
}

bool Catalogue::file_replaced() const {
  struct stat st {};
  if (::stat(db_->path().c_str(), &st) != 0) return true;
  return std::pair<uint64_t, uint64_t>(st.st_dev, st.st_ino) != opened_;
}

void Catalogue::reopen() {
  const fs::path file = db_->path();
  db_.reset();  // closes the old connection (and its write-ahead log) first
  db_ = std::make_unique<db::Database>(file, db::OpenMode::read_write);
  remember_file();
  for (auto& s : seen_) s.reset();  // the new file holds none of the observations
  record_study();
  for (std::size_t k = 0; k < sweep_.runs.size(); ++k) ingest(k);
}

fs::path Catalogue::run_dir(std::size_t run) const { return sweep_.output_dir / "runs" / sweep_.runs[run].key; }

void Catalogue::record_study() { db_->upsert_study(sweep_.name, sweep_.file.string(), sweep_.text); }

db::RunRow Catalogue::row(std::size_t k, const std::optional<Newest>& newest, int64_t total_steps, bool done) const {
  const RunSpec& spec = sweep_.runs[k];
  db::RunRow r;
  r.key = spec.key;
  r.density_ratio = spec.density_ratio;
  r.replica = spec.replica;
  r.seed = spec.params.scene.seed;
  r.axes_json = db::axes_json(spec.axes);
  r.params_text = canonical_text(spec.params);
  r.status = done ? RunStatus::done : status_[k];
  r.error = error_[k];
  r.total_steps = total_steps;
  r.duration = sweep_.run.duration;
  if (newest) {
    r.step = newest->step;
    r.time = newest->time;
    // The writer's provenance and the run's cost, from its newest checkpoint (not this process's).
    const CheckpointInfo& w = newest->info;
    r.engine_version = w.engine_version;
    r.git_commit = w.git_commit;
    r.build_flags = w.build_flags;
    r.host = w.cost.host;
    r.threads = w.cost.threads;
    r.wall_seconds = w.cost.wall_seconds;
    r.settle_wall_seconds = w.cost.settle_wall_seconds;
    const double rotating_wall = w.cost.wall_seconds - w.cost.settle_wall_seconds;
    if (newest->step > 0 && rotating_wall > 0)
      r.particle_steps_per_s = static_cast<double>(newest->step) * static_cast<double>(newest->particles) / rotating_wall;
  }
  // A run between checkpoints: the live speed of its worker.
  if (!std::isfinite(r.particle_steps_per_s))
    if (const auto progress = read_progress(run_dir(k))) r.particle_steps_per_s = progress->particle_steps_per_s;
  return r;
}

std::optional<std::vector<std::pair<std::string, FileStamp>>> Catalogue::checkpoint_stamps(std::size_t k) const {
  std::vector<std::pair<std::string, FileStamp>> out;
  for (const fs::path& f : CheckpointStore(run_dir(k)).list()) {
    const std::optional<FileStamp> stamp = file_stamp(f);
    if (!stamp) return std::nullopt;  // gone while listed: read the directory anew
    out.emplace_back(f.filename().string(), *stamp);
  }
  return out;
}

Ingested Catalogue::ingest(std::size_t k) {
  const RunSpec& spec = sweep_.runs[k];
  // The stamps before the read: a checkpoint that appears during the read changes them next time.
  const auto stamps = checkpoint_stamps(k);
  const bool unchanged = stamps && seen_[k] && seen_[k]->files == *stamps;
  Ingested out;
  std::optional<Newest> newest;
  int64_t total_steps = 0;
  std::optional<ObservationLog> observations;  // set when the checkpoints were read anew
  if (unchanged) {
    newest = seen_[k]->newest;
    out.done = seen_[k]->done;
    total_steps = run_total_steps(spec.params, sweep_.run.duration);
    std::error_code ec;
    if (fs::exists(run_dir(k) / kFailedFile, ec)) out.failure = read_text_file(run_dir(k) / kFailedFile);
  } else {
    seen_[k].reset();
    RunDirStatus dir = inspect_run_dir(run_dir(k), spec.params, sweep_.run.duration);
    if (dir.newest) {
      newest = Newest{dir.newest->step, dir.newest->time, dir.newest->size(), dir.newest_info};
      observations = std::move(dir.newest->observations);
    }
    out.done = dir.done;
    out.failure = dir.failure;
    out.warnings = std::move(dir.warnings);
    total_steps = dir.total_steps;
  }
  out.checkpointed = newest.has_value();
  if (!out.failure.empty() && !out.done && status_[k] == RunStatus::pending) {
    status_[k] = RunStatus::failed;
    error_[k] = out.failure;
    while (!error_[k].empty() && error_[k].back() == '\n') error_[k].pop_back();
  }
  const db::RunRow r = row(k, newest, total_steps, out.done);
  if (observations)
    db_->ingest_run(r, *observations, window_of(sweep_));
  else
    db_->upsert_run(r);  // no checkpoint, or its observations already ingested
  // Remembered only once the database holds what was read.
  if (!unchanged && stamps) seen_[k] = Seen{*stamps, newest, out.done};
  return out;
}

void Catalogue::set_status(std::size_t k, RunStatus status, const std::string& error) {
  status_[k] = status;
  error_[k] = error;
  ingest(k);
}

RunView Catalogue::view(std::size_t k) const {
  RunView v;
  const auto r = db_->run(sweep_.runs[k].key);
  if (!r) return v;
  v.status = r->status;
  v.progress = r->total_steps > 0 ? static_cast<double>(r->step) / static_cast<double>(r->total_steps) : 0.0;
  v.time = r->time;
  v.error = r->error;
  if (const auto s = db_->summary(sweep_.runs[k].key)) v.q_inf = s->q_inf().mean;
  return v;
}

namespace {

// `what` of the runs `keys` (nullopt: every run), whose density ratios are `ratios`.
std::string query_rows(const db::Database& db, const db::RunKeys& keys, const std::vector<double>& ratios,
                       const std::string& what, double ratio, const std::string& format, const std::string& scope) {
  if (what == "fig2") return db::format_rows(db.query_fig2(keys), format);
  if (what == "status") return db::format_rows(db.query_status(keys), format);
  bool known = false;
  std::string listed;
  for (const double r : ratios) {
    known = known || std::abs(r - ratio) <= 1e-9 * std::abs(ratio);
    listed += (listed.empty() ? "" : ", ") + db::format_number(r);
  }
  if (!known)
    throw std::invalid_argument("--ratio = " + db::format_number(ratio) + ": not a density ratio of " + scope + " (" +
                                (listed.empty() ? std::string("none") : listed) + ")");
  if (what == "front") return db::format_rows(db.query_front(ratio, keys), format);
  if (what == "samples") return db::format_rows(db.query_samples(ratio, keys), format);
  return db::format_rows(db.query_profile(ratio, keys), format);
}

}  // namespace

std::string Catalogue::query(const std::string& what, double ratio, const std::string& format) const {
  std::vector<double> ratios;
  for (const RunSpec& r : sweep_.runs) ratios.push_back(r.density_ratio);
  return query_rows(*db_, keys_of(sweep_), ratios, what, ratio, format, "this sweep");
}

std::string Catalogue::query_file(const fs::path& database, const std::string& what, double ratio,
                                  const std::string& format) {
  const db::Database db(database, db::OpenMode::read_only);
  return query_rows(db, std::nullopt, db.density_ratios(), what, ratio, format, database.string());
}

namespace {

void remove_file(const fs::path& path) {
  std::error_code ec;
  fs::remove(path, ec);
  if (ec) throw db::DatabaseError("cannot remove " + path.string() + ": " + ec.message());
}

void fsync_directory(const fs::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw db::DatabaseError("cannot open " + dir.string() + " to sync it: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throw db::DatabaseError("cannot sync " + dir.string() + ": " + std::strerror(err));
}

}  // namespace

Catalogue::Rebuilt Catalogue::rebuild(const Sweep& sweep) {
  prepare_output(sweep);
  const fs::path file = db::Database::file_in(sweep.output_dir);
  Rebuilt out;
  // The old file's first 100 bytes only: a damaged file is never given to SQLite.
  out.replaced = db::Database::check_replaceable(file);
  const std::string rebuild_prefix = file.filename().string() + ".rebuild.tmp-";
  const fs::path tmp = file.string() + ".rebuild" + temporary_suffix();
  // Leftovers of a reindex killed on this host (another host's may be live: left alone).
  {
    std::vector<fs::path> stale;
    std::error_code walk;
    for (fs::directory_iterator it(sweep.output_dir, walk), end; !walk && it != end; it.increment(walk)) {
      const std::string name = it->path().filename().string();
      if (name.rfind(rebuild_prefix, 0) != 0) continue;
      std::string owner = name.substr(rebuild_prefix.size());
      for (const char* ext : {"-wal", "-shm", "-journal"})
        if (owner.size() > std::strlen(ext) && owner.compare(owner.size() - std::strlen(ext), std::string::npos, ext) == 0)
          owner.resize(owner.size() - std::strlen(ext));
      const std::optional<TemporaryOwner> who = temporary_owner(owner);
      if (who && temporary_is_stale(*who)) stale.push_back(it->path());
    }
    for (const fs::path& f : stale) {
      std::error_code ignored;
      fs::remove(f, ignored);
    }
  }
  const auto remove_tmp = [&] {
    for (const char* ext : {"", "-wal", "-shm", "-journal"}) {
      std::error_code ignored;
      fs::remove(tmp.string() + ext, ignored);
    }
  };
  remove_tmp();
  try {
    {
      Catalogue fresh(sweep, tmp);
      fresh.record_study();
      for (std::size_t k = 0; k < sweep.runs.size(); ++k) {
        // Its status from what the directory holds (read once: the ingest reuses the read).
        fresh.status_[k] = RunStatus::interrupted;
        Ingested in = fresh.ingest(k);
        if (!in.checkpointed) fresh.set_status(k, RunStatus::pending, "");
        for (std::string& w : in.warnings) out.warnings.push_back(std::move(w));
      }
    }  // the last connection closes: SQLite folds its write-ahead log into the file and deletes it
    std::error_code ec;
    if (fs::exists(tmp.string() + "-wal", ec) || ec)
      throw db::DatabaseError(tmp.string() + "-wal is left after the rebuilt database was closed: its results are not "
                              "all in the file; nothing was replaced");
    // The old database's write-ahead log must not be applied to the new file.
    remove_file(file.string() + "-wal");
    remove_file(file.string() + "-shm");
    fs::rename(tmp, file, ec);
    if (ec) throw db::DatabaseError("cannot rename " + tmp.string() + " to " + file.string() + ": " + ec.message());
  } catch (...) {
    remove_tmp();
    throw;
  }
  fsync_directory(sweep.output_dir);
  return out;
}

}  // namespace segwave
