#include "study_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <fstream>
#include <stdexcept>
#include <string>

#include "run_dir.h"
#include "shared_fs.h"

namespace segwave {

StudyLock::StudyLock(const std::filesystem::path& output) : path_(output / "study.lock") {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);  // workers must not inherit it
  if (fd_ < 0) throw std::invalid_argument(path_.string() + ": cannot create the study lock");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    char buf[320] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
    ::close(fd_);
    throw std::invalid_argument(path_.string() + ": another `study` process" +
                                (n > 0 ? " (pid " + std::string(buf, static_cast<std::size_t>(n)) + ")" : "") +
                                " is working on this study; wait for it or stop it first");
  }
  const std::string pid = std::to_string(getpid()) + " on " + host_tag();
  if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
  }
}

StudyLock::~StudyLock() { ::close(fd_); }

namespace {

// The host recorded in study.host ("" if none): its first line, at most 255 characters.
std::string recorded_host(const std::filesystem::path& file) {
  std::ifstream in(file);
  char buf[256] = {};
  in.getline(buf, sizeof buf);
  std::string host = buf;
  while (!host.empty() && (host.back() == ' ' || host.back() == '\r')) host.pop_back();
  return host;
}

}  // namespace

std::string check_study_host(const std::filesystem::path& output, bool writes, bool take_over) {
  const std::string fs_name = network_fs_at(output);
  if (fs_name.empty()) return "";
  const std::filesystem::path file = output / kStudyHostFile;
  const std::string here = host_tag(), there = recorded_host(file);
  const std::string where = output.string() + " is on a network file system (" + fs_name + ")";
  if (there == here) return "";
  if (!there.empty() && !take_over)
    throw std::invalid_argument(
        where + ", and this study is used from host " + there + " (" + file.string() +
        "): SQLite's write-ahead log of its results database, and possibly its study lock, work only among the "
        "processes of one host, so a `study` command here (" + here +
        ") could read the database half-written or damage it. Run this study's `study` commands on " + there +
        "; if none runs there any more, pass --take-over to use it from " + here +
        " from now on; or put [study] output on a local disk (docs/cluster.md, \"Shared file systems\")");
  if (!writes && there.empty()) return "";
  try {
    write_file_atomic(file, here + "\n");
  } catch (const std::runtime_error&) {
    return "";  // a directory this process cannot write (a read-only copy): nothing it does here writes
  }
  return "note: " + where + ": " +
         (there.empty() ? "this study is now used from this host (" + here + ") only"
                        : "taken over from host " + there + " (--take-over): this study is now used from " + here +
                              " only") +
         "; `study` commands on another host are refused (SQLite's write-ahead log does not reach across hosts; "
         "docs/cluster.md, \"Shared file systems\")\n";
}

}  // namespace segwave
