// A real single-node Slurm cluster on loopback for the tests: munged, MariaDB + slurmdbd (so that
// sacct answers as on a real cluster), slurmctld and slurmd, with their configuration, state,
// spool, logs and sockets in a fresh temporary directory and ports picked free at start. The
// constructor returns when the node is idle; the destructor cancels every job and stops every
// daemon. Needs root (CI and the developer machines run as root) and the Debian packages
// slurm-wlm, slurmdbd, munge and mariadb-server (scripts/setup installs them).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace segwave::e2e {

class SlurmCluster {
 public:
  SlurmCluster();   // throws std::runtime_error naming the daemon that did not come up and its log
  ~SlurmCluster();
  SlurmCluster(const SlurmCluster&) = delete;
  SlurmCluster& operator=(const SlurmCluster&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path conf() const { return dir_ / "slurm.conf"; }  // exported as SLURM_CONF
  double startup_seconds() const { return startup_seconds_; }

  // Runs a Slurm client command (squeue, scontrol, sacct ...) against this cluster; its stdout,
  // and its exit code in `code` when given.
  std::string command(const std::vector<std::string>& args, int* code = nullptr) const;

 private:
  void stop();
  std::filesystem::path dir_;
  std::vector<pid_t> foreground_;  // daemons that do not detach (mariadbd)
  double startup_seconds_ = 0;
};

}  // namespace segwave::e2e
