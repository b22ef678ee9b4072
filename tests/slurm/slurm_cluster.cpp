#include "slurm_cluster.h"

#include "study_helpers.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace segwave::e2e {

namespace fs = std::filesystem;

namespace {

constexpr const char* kNode = "segwave-node";

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A TCP port on 127.0.0.1 that nobody listens on now.
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
    throw std::runtime_error("cannot find a free port on 127.0.0.1");
  const int port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

bool port_open(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

// Starts `args` (looked up on PATH) with stdout and stderr to `log`; returns its pid.
pid_t start(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    setpgid(0, 0);  // a ^C at the terminal goes to the test, which stops the daemons itself
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    execvp(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int run(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = start(args, log);
  int st = 0;
  while (waitpid(pid, &st, 0) < 0) {
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

pid_t pid_in(const fs::path& file) {
  const std::string text = slurp(file);
  return text.empty() ? -1 : static_cast<pid_t>(std::atol(text.c_str()));
}

void stop_pid(pid_t pid, double seconds) {
  if (pid <= 0 || kill(pid, 0) != 0) return;
  kill(pid, SIGTERM);
  if (!wait_until(seconds, [&] {
        waitpid(pid, nullptr, WNOHANG);  // our own child (mariadbd): reap it
        return kill(pid, 0) != 0;
      })) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
  }
}

}  // namespace

SlurmCluster::SlurmCluster() {
  const auto t0 = std::chrono::steady_clock::now();
  char name[] = "/tmp/segwave-slurm-XXXXXX";  // short: the sockets' paths must stay short
  if (!mkdtemp(name)) throw std::runtime_error("cannot create a temporary directory for the Slurm cluster");
  dir_ = name;
  fs::permissions(dir_, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                            fs::perms::others_read | fs::perms::others_exec);
  for (const char* sub : {"munge", "state", "spool", "log", "db"}) fs::create_directories(dir_ / sub);
  fs::permissions(dir_ / "munge", fs::perms::owner_all);
  const fs::path log = dir_ / "log";
  const auto fail = [&](const std::string& what, const fs::path& daemon_log) {
    const std::string text = slurp(daemon_log);
    stop();
    throw std::runtime_error("Slurm test cluster: " + what + "; " + daemon_log.string() + ":\n" +
                             text.substr(text.size() > 3000 ? text.size() - 3000 : 0));
  };

  // munged, with a key of its own.
  {
    std::random_device rd;
    std::string key(1024, '\0');
    for (char& c : key) c = static_cast<char>(rd());
    std::ofstream(dir_ / "munge" / "munge.key", std::ios::binary) << key;
    fs::permissions(dir_ / "munge" / "munge.key", fs::perms::owner_read);
  }
  const fs::path munge_socket = dir_ / "munge" / "munge.sock";
  if (run({"munged", "--force", "--socket=" + munge_socket.string(), "--key-file=" + (dir_ / "munge/munge.key").string(),
           "--log-file=" + (log / "munged.log").string(), "--pid-file=" + (dir_ / "munge/munged.pid").string(),
           "--seed-file=" + (dir_ / "munge/munged.seed").string()},
          log / "munged.out") != 0)
    fail("munged did not start", log / "munged.out");

  // MariaDB for slurmdbd: its own data directory, loopback only, no grant tables (nobody else
  // can reach it, and it is gone with the test).
  const int db_port = free_port(), dbd_port = free_port(), ctld_port = free_port(), slurmd_port = free_port();
  if (run({"mariadb-install-db", "--no-defaults", "--datadir=" + (dir_ / "db").string(), "--user=root",
           "--auth-root-authentication-method=normal", "--skip-test-db"},
          log / "mariadb-install.log") != 0)
    fail("mariadb-install-db failed", log / "mariadb-install.log");
  foreground_.push_back(start({"mariadbd", "--no-defaults", "--datadir=" + (dir_ / "db").string(), "--user=root",
                               "--socket=" + (dir_ / "mysql.sock").string(), "--port=" + std::to_string(db_port),
                               "--bind-address=127.0.0.1", "--skip-grant-tables", "--skip-log-bin",
                               "--innodb-buffer-pool-size=16M", "--innodb-log-file-size=8M",
                               "--pid-file=" + (dir_ / "mariadbd.pid").string()},
                              log / "mariadbd.log"));
  if (!wait_until(30, [&] { return port_open(db_port); })) fail("mariadbd did not listen", log / "mariadbd.log");

  const std::string auth = "AuthType=auth/munge\nAuthInfo=socket=" + munge_socket.string() + "\n";
  {
    std::ofstream dbd(dir_ / "slurmdbd.conf");
    dbd << auth << "DbdHost=localhost\nDbdPort=" << dbd_port << "\nSlurmUser=root\n"
        << "StorageType=accounting_storage/mysql\nStorageHost=127.0.0.1\nStoragePort=" << db_port
        << "\nStorageUser=root\nStorageLoc=slurm_acct_db\nPidFile=" << (dir_ / "slurmdbd.pid").string()
        << "\nLogFile=" << (log / "slurmdbd.log").string() << "\n";
  }
  fs::permissions(dir_ / "slurmdbd.conf", fs::perms::owner_read | fs::perms::owner_write);
  {
    const long cpus = std::max(1L, sysconf(_SC_NPROCESSORS_ONLN));
    std::ofstream c(conf());
    c << "ClusterName=segwave\nSlurmctldHost=localhost\nSlurmctldPort=" << ctld_port << "\nSlurmdPort=" << slurmd_port
      << "\nSlurmUser=root\nSlurmdUser=root\n"
      << auth << "CredType=cred/munge\n"
      << "StateSaveLocation=" << (dir_ / "state").string() << "\nSlurmdSpoolDir=" << (dir_ / "spool").string()
      << "\nSlurmctldPidFile=" << (dir_ / "slurmctld.pid").string() << "\nSlurmdPidFile="
      << (dir_ / "slurmd.pid").string() << "\nSlurmctldLogFile=" << (log / "slurmctld.log").string()
      << "\nSlurmdLogFile=" << (log / "slurmd.log").string() << "\n"
      << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\n"
      << "SelectTypeParameters=CR_Core\nMpiDefault=none\nJobAcctGatherType=jobacct_gather/none\n"
      << "AccountingStorageType=accounting_storage/slurmdbd\nAccountingStorageHost=localhost\n"
      << "AccountingStoragePort=" << dbd_port << "\nAccountingStoragePass=" << munge_socket.string() << "\n"
      << "ReturnToService=2\nSchedulerType=sched/backfill\nSchedulerParameters=sched_interval=1\n"
      << "SlurmctldTimeout=30\nSlurmdTimeout=30\nInactiveLimit=0\nKillWait=10\nMinJobAge=300\n"
      << "NodeName=" << kNode << " NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=" << cpus << " State=UNKNOWN\n"
      << "EnforcePartLimits=ALL\n"
      << "PartitionName=debug Nodes=" << kNode << " Default=YES MaxTime=1-00:00:00 State=UP\n";
  }
  setenv("SLURM_CONF", conf().c_str(), 1);  // for this process and every `study` it starts
  if (run({"slurmdbd"}, log / "slurmdbd.out") != 0) fail("slurmdbd did not start", log / "slurmdbd.out");
  if (!wait_until(30, [&] { return port_open(dbd_port); })) fail("slurmdbd did not listen", log / "slurmdbd.log");
  if (run({"slurmctld"}, log / "slurmctld.out") != 0) fail("slurmctld did not start", log / "slurmctld.out");
  if (!wait_until(30, [&] { return port_open(ctld_port); })) fail("slurmctld did not listen", log / "slurmctld.log");
  if (run({"slurmd", "-N", kNode}, log / "slurmd.out") != 0) fail("slurmd did not start", log / "slurmd.out");
  if (!wait_until(60, [&] {
        const std::string state = command({"sinfo", "-h", "-n", kNode, "-o", "%T"});
        return state.rfind("idle", 0) == 0;
      }))
    fail("the node did not become idle", log / "slurmd.log");
  startup_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string SlurmCluster::command(const std::vector<std::string>& args, int* code) const {
  const fs::path out = dir_ / "command.out";
  fs::remove(out);
  const int rc = run(args, out);
  if (code) *code = rc;
  return slurp(out);
}

void SlurmCluster::stop() {
  if (dir_.empty()) return;
  if (fs::exists(conf())) {
    // Every job of the cluster cancelled and gone before its daemons stop.
    std::istringstream ids(command({"squeue", "-h", "-o", "%A"}));
    for (std::string id; ids >> id;) command({"scancel", id});
    wait_until(30, [&] { return command({"squeue", "-h", "-o", "%A"}).empty(); });
    command({"scontrol", "shutdown"});
  }
  // Every daemon asked to stop at once, then waited for (SIGKILL after a while).
  std::vector<pid_t> pids = {pid_in(dir_ / "slurmd.pid"), pid_in(dir_ / "slurmctld.pid"),
                             pid_in(dir_ / "slurmdbd.pid"), pid_in(dir_ / "munge" / "munged.pid")};
  pids.insert(pids.end(), foreground_.begin(), foreground_.end());
  foreground_.clear();
  for (pid_t pid : pids)
    if (pid > 0) kill(pid, SIGTERM);
  for (pid_t pid : pids) stop_pid(pid, 20);
  if (!std::getenv("SEGWAVE_KEEP_SLURM_DIR")) fs::remove_all(dir_);
  dir_.clear();
}

SlurmCluster::~SlurmCluster() { stop(); }

}  // namespace segwave::e2e
