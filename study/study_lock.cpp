#include "study_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <stdexcept>
#include <string>

namespace segwave {

StudyLock::StudyLock(const std::filesystem::path& output) : path_(output / "study.lock") {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);  // workers must not inherit it
  if (fd_ < 0) throw std::invalid_argument(path_.string() + ": cannot create the study lock");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    char buf[32] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
    ::close(fd_);
    throw std::invalid_argument(path_.string() + ": another `study` process" +
                                (n > 0 ? " (pid " + std::string(buf, static_cast<std::size_t>(n)) + ")" : "") +
                                " is working on this study; wait for it or stop it first");
  }
  const std::string pid = std::to_string(getpid());
  if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
  }
}

StudyLock::~StudyLock() { ::close(fd_); }

}  // namespace segwave
