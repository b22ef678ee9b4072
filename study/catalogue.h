// The study's side of the results database: run directories <output>/runs/<key>/ in, rows of
// <output>/results.sqlite out. The manager, `study reindex`, `study import` and `study status`
// (when it can take the study lock, i.e. no manager runs) write; queries read.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "records.h"
#include "run_dir.h"
#include "shared_fs.h"
#include "sweep.h"

namespace segwave {

namespace db {
class Database;
}
using db::RunStatus;

// What an ingest found in a run directory.
struct Ingested {
  bool done = false;     // its newest intact checkpoint reached the run's duration
  bool checkpointed = false;  // it has an intact checkpoint
  std::string failure;   // failed.txt, if any
  std::vector<std::string> warnings;  // damaged checkpoints skipped (read anew this time only)
};

struct RunView {
  RunStatus status = RunStatus::pending;
  double progress = 0;      // step / total steps
  double time = 0;          // simulated time reached [s]
  double q_inf = db::kNull;
  std::string error;
};

class Catalogue {
 public:
  // Opens <output>/results.sqlite. With `create`, makes the output directory (refusing one that
  // cannot be written) and the database; without, both must exist. Throws std::invalid_argument
  // (exit 2) for an unusable directory and DatabaseError for a database of a newer schema.
  Catalogue(const Sweep& sweep, bool create);
  ~Catalogue();

  // Creates the output directory, refusing one that cannot be written (std::invalid_argument).
  // Called before the study lock is taken, so that the database is opened only under the lock.
  static void prepare_output(const Sweep& sweep);

  // Whether <output>/results.sqlite is no longer the file this catalogue opened (deleted or
  // replaced under a running manager); reopen() then opens (or creates) the file now there and
  // ingests every run again from the run directories.
  bool file_replaced() const;
  void reopen();

  std::filesystem::path run_dir(std::size_t run) const;
  void record_study();
  // Reads the run directory and replaces the run's rows (status, progress, observations,
  // q_inf) in one transaction. Returns what the directory says. The checkpoints are read again
  // only when they changed since this catalogue's last ingest of the run (a file of another name,
  // size, mtime or inode; the manager ingests running runs every 5 s): otherwise only the run's
  // row is rewritten (status, live speed), its observations are already in the database.
  Ingested ingest(std::size_t run);
  void set_status(std::size_t run, RunStatus status, const std::string& error);
  RunView view(std::size_t run) const;
  // "fig2", "status", "front", "profile" or "samples" (the last three for one density ratio) as
  // table, csv or json.
  std::string query(const std::string& what, double ratio, const std::string& format) const;

  // What `study reindex` did.
  struct Rebuilt {
    std::string replaced;               // what the old file was ("" if there was none)
    std::vector<std::string> warnings;  // every damaged checkpoint skipped, naming its file
  };
  // Builds a fresh database from the run directories alone, in a temporary file next to
  // results.sqlite, and puts it in place atomically (rename, directory fsync). The old file is
  // never opened, so a damaged one is repaired; only its first 100 bytes are read, to refuse
  // (DatabaseError, nothing touched) a segwave database of a newer schema or another program's
  // database (db::Database::check_replaceable). Its old write-ahead log is removed, not applied.
  static Rebuilt rebuild(const Sweep& sweep);

  // The same queries on a results database without its sweep file (a study's output directory
  // or a copy such as results/paper/): every run in the file, the ratios those runs have.
  static std::string query_file(const std::filesystem::path& database, const std::string& what, double ratio,
                                const std::string& format);

 private:
  // What the catalogue keeps of a run's newest intact checkpoint (not its particles).
  struct Newest {
    int64_t step = 0;
    double time = 0;
    std::size_t particles = 0;
    CheckpointInfo info;
  };
  // The checkpoint files of a run at its last ingest, and what they said.
  struct Seen {
    std::vector<std::pair<std::string, FileStamp>> files;
    std::optional<Newest> newest;
    bool done = false;
  };
  db::RunRow row(std::size_t run, const std::optional<Newest>& newest, int64_t total_steps, bool done) const;
  std::optional<std::vector<std::pair<std::string, FileStamp>>> checkpoint_stamps(std::size_t run) const;
  void remember_file();

  // A catalogue on the database file `file` (created), for rebuild().
  Catalogue(const Sweep& sweep, const std::filesystem::path& file);

  const Sweep& sweep_;
  std::unique_ptr<db::Database> db_;
  std::vector<RunStatus> status_;
  std::vector<std::string> error_;
  std::vector<std::optional<Seen>> seen_;  // per run: its checkpoints at the last ingest
  std::pair<uint64_t, uint64_t> opened_{0, 0};  // device and inode of the opened database file
};

}  // namespace segwave
