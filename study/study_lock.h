// One `study` process at a time per study (run, reindex, status's ingest, import): an flock on
// <output>/study.lock. The kernel drops it when the holder dies, so it can never go stale; the
// pid inside is only for the message.
#pragma once

#include <filesystem>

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

}  // namespace segwave
