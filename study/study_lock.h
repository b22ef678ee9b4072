// One `study` process at a time per study (run, reindex, status's ingest, import): an flock on
// <output>/study.lock. The kernel drops it when the holder dies, so it can never go stale; the
// pid and host inside are only for the message. On a network file system, one host per study
// (check_study_host), since neither that lock nor SQLite's write-ahead log may reach across hosts.
#pragma once

#include <filesystem>
#include <string>

namespace segwave {

class StudyLock {
 public:
  // Throws std::invalid_argument (exit 2) naming the holder when another process has it.
  explicit StudyLock(const std::filesystem::path& output_dir);
  ~StudyLock();
  StudyLock(const StudyLock&) = delete;
  StudyLock& operator=(const StudyLock&) = delete;

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

inline constexpr const char* kStudyHostFile = "study.host";

// A study whose output directory is on a network file system (network_fs_at: NFS, SMB, Lustre,
// GPFS, CephFS, 9p, FUSE, ...) is used from one host: SQLite's write-ahead log works only among
// processes of one host (they share its index in memory), and flock may lock only among them
// too (Lustre's localflock, NFS's local_lock). So the first command that `writes` (run, status,
// reindex, import, export) records its host in <output>/study.host, and a command on another
// host is refused (std::invalid_argument, exit 2: the recorded host and the remedies in the
// message) unless `take_over`, which records this host instead. Reading commands (query, plan)
// record nothing. Does nothing on a local file system. Returns a note for the user ("" if none).
std::string check_study_host(const std::filesystem::path& output_dir, bool writes, bool take_over);

}  // namespace segwave
