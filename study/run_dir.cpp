#include "run_dir.h"

#include <fcntl.h>
#include <sys/file.h>

#include <cerrno>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "checkpoint.h"
#include "shared_fs.h"
#include "simulation.h"
#include "worker.h"

namespace segwave {

RunLock::RunLock(const std::filesystem::path& run_dir, const std::function<bool()>& give_up) {
  const std::filesystem::path path = run_dir / "worker.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error(path.string() + ": cannot create the run lock");
  while (::flock(fd_, give_up ? LOCK_EX | LOCK_NB : LOCK_EX) != 0) {
    if (errno == EWOULDBLOCK && give_up) {
      if (give_up()) {
        ::close(fd_);
        fd_ = -1;
        return;
      }
      ::usleep(50 * 1000);
      continue;
    }
    if (errno != EINTR) throw std::runtime_error(path.string() + ": cannot take the run lock");
  }
  // Who holds it, for a person looking (on a shared file system: on which node): "<pid> on <host>".
  const std::string holder = std::to_string(getpid()) + " on " + host_tag() + "\n";
  if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, holder.data(), holder.size(), 0) < 0) {
  }
}

bool RunLock::held(const std::filesystem::path& run_dir) {
  const int fd = ::open((run_dir / "worker.lock").c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool busy = ::flock(fd, LOCK_SH | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  ::close(fd);  // drops the shared lock if it was taken
  return busy;
}

RunLock::~RunLock() {
  if (fd_ >= 0) ::close(fd_);
}

void write_file_atomic(const std::filesystem::path& path, const std::string& text) {
  // Host and pid in the temporary name: two writers never share it, on one host or several.
  const std::filesystem::path tmp = path.string() + temporary_suffix();
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    throw std::runtime_error(path.string() + ": cannot create the temporary file " + tmp.string() + ": " +
                             std::strerror(errno));
  // Every way out below closes the descriptor once, and on failure removes the temporary file.
  std::string error;
  std::size_t done = 0;
  while (error.empty() && done < text.size()) {
    const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0)
      error = "cannot write " + tmp.string() + ": " + (w < 0 ? std::strerror(errno) : "nothing written");
    else
      done += static_cast<std::size_t>(w);
  }
  if (error.empty() && ::fsync(fd) != 0) error = "cannot fsync " + tmp.string() + ": " + std::strerror(errno);
  if (::close(fd) != 0 && error.empty()) error = "cannot close " + tmp.string() + ": " + std::strerror(errno);
  if (error.empty() && ::rename(tmp.c_str(), path.c_str()) != 0)
    error = "cannot rename " + tmp.string() + " into place: " + std::strerror(errno);
  if (!error.empty()) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(path.string() + ": " + error);
  }
  const int dir = ::open(path.parent_path().empty() ? "." : path.parent_path().c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
}

std::string read_text_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot read file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

SimulationParams read_params_file(const std::filesystem::path& path) {
  const std::string where = path.string() + ": ";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw std::invalid_argument(where + (std::filesystem::exists(path, ec) ? "not a regular file" : "no such file") +
                                "; expected the run's parameter file");
  std::ifstream in(path, std::ios::binary);
  std::string text(kMaxParamsFileBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad() || (!in && !in.eof())) throw std::invalid_argument(where + "cannot read the run's parameter file");
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxParamsFileBytes)
    throw std::invalid_argument(where + "larger than " + std::to_string(kMaxParamsFileBytes) +
                                " bytes; a parameter file is a few kilobytes of canonical parameter text");
  try {
    SimulationParams p = params_from_canonical_text(text);
    validate(p);
    return p;
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + e.what());
  }
}

void prepare_run_dir(const std::filesystem::path& run_dir, const SimulationParams& params) {
  const std::filesystem::path file = run_dir / kParamsFile;
  const std::string text = canonical_text(params);
  std::filesystem::create_directories(run_dir);
  if (std::filesystem::exists(file)) {
    if (read_text_file(file) != text)
      throw std::runtime_error(file.string() + ": holds other parameters than this run's (run key " +
                               params_hash(params) + "); the run directory was altered by hand");
    return;
  }
  write_file_atomic(file, text);
}

int64_t run_total_steps(const SimulationParams& params, double duration) {
  bool present[kNumSpecies] = {true, true};
  return std::llround(duration / derive_constants(params, present).dt);
}

RunDirStatus inspect_run_dir(const std::filesystem::path& run_dir, const SimulationParams& params, double duration) {
  RunDirStatus st;
  st.total_steps = run_total_steps(params, duration);
  if (!std::filesystem::exists(run_dir)) return st;
  st.newest = CheckpointStore(run_dir).load_newest(params_hash(params), st.warnings, &st.newest_info);
  st.done = st.newest && st.newest->step >= st.total_steps;
  if (std::filesystem::exists(run_dir / kFailedFile)) st.failure = read_text_file(run_dir / kFailedFile);
  return st;
}

}  // namespace segwave
