// Files on a file system that several hosts may share (a study's output directory on NFS,
// Lustre, ... seen from a login node and the compute nodes): which file systems those are, and
// temporary-file names that say which host wrote them, so that a host judges only its own
// leftovers by their process id (a pid is meaningless on another host). docs/cluster.md,
// "Shared file systems".
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace segwave {

// The name of a network or cluster file system from its statfs(2) f_type ("nfs", "cifs",
// "lustre", "gpfs", "cephfs", "9p", "fuse", ...); "" for any other (a local one).
std::string network_fs_name(int64_t f_type);

// The network file system under `path` (or under its nearest existing parent), "" if it is
// local or cannot be told. SEGWAVE_TEST_FS_TYPE (a number, e.g. 0x6969) stands in for the
// f_type statfs reports: a test-only hook, so that the handling of a network file system can
// be tested on a local one.
std::string network_fs_at(const std::filesystem::path& path);

// This host's name as it appears in file names: gethostname(), characters other than letters,
// digits, '.', '_' and '-' replaced by '_' ("unknown-host" if it has none).
std::string host_tag();

// ".tmp-<host_tag()>-<pid>": the suffix of this process's temporary files.
std::string temporary_suffix();

// The writer of a temporary file, from the part of its name after ".tmp-": "<host>-<pid>", or
// "<pid>" as written before host names were added (host ""), nullopt for anything else.
struct TemporaryOwner {
  std::string host;  // "" when the name does not say
  long pid = 0;
};
std::optional<TemporaryOwner> temporary_owner(const std::string& after_tmp);

// Whether the temporary file of `owner` is a dead writer's leftover that may be deleted: only a
// file of this host (its pid names a process here) whose process no longer exists. A file of
// another host, or of an unknown one, is never judged stale.
bool temporary_is_stale(const TemporaryOwner& owner);

// What tells a file's content apart without reading it: a file rewritten (a new inode, by an
// atomic rename), grown, truncated or touched gets another stamp. Used to skip re-reading files
// that have not changed since they were last read.
struct FileStamp {
  uint64_t device = 0, inode = 0, size = 0;
  int64_t mtime_ns = 0;
  bool operator==(const FileStamp&) const = default;
};
// nullopt when the file cannot be stat()ed.
std::optional<FileStamp> file_stamp(const std::filesystem::path& path);

}  // namespace segwave
