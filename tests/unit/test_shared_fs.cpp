// Output directories that several hosts share: telling network file systems from local ones,
// temporary-file names that carry their host, and one host per study on a network file system.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "shared_fs.h"
#include "run_dir.h"
#include "study_lock.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// SEGWAVE_TEST_FS_TYPE set for the lifetime of the object: the output directory "is" on that
// file system.
class PretendFileSystem {
 public:
  explicit PretendFileSystem(const char* f_type) { ::setenv("SEGWAVE_TEST_FS_TYPE", f_type, 1); }
  ~PretendFileSystem() { ::unsetenv("SEGWAVE_TEST_FS_TYPE"); }
};

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("segwave-shared-fs-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(NetworkFileSystem, TheClusterAndNetworkFileSystemsAreNamedAndLocalOnesAreNot) {
  EXPECT_EQ(network_fs_name(0x6969), "nfs");
  EXPECT_EQ(network_fs_name(0xFF534D42), "cifs");
  EXPECT_EQ(network_fs_name(static_cast<int32_t>(0xFF534D42)), "cifs");  // f_type of 32 bits, sign-extended
  EXPECT_EQ(network_fs_name(0xFE534D42), "smb2");
  EXPECT_EQ(network_fs_name(0x517B), "smb");
  EXPECT_EQ(network_fs_name(0x0BD00BD0), "lustre");
  EXPECT_EQ(network_fs_name(0x47504653), "gpfs");
  EXPECT_EQ(network_fs_name(0x00C36400), "cephfs");
  EXPECT_EQ(network_fs_name(0x01021997), "9p");
  EXPECT_EQ(network_fs_name(0x65735546), "fuse");
  EXPECT_EQ(network_fs_name(0x19830326), "beegfs");
  for (int64_t local : {0xEF53LL /* ext2/3/4 */, 0x58465342LL /* xfs */, 0x9123683ELL /* btrfs */,
                        0x01021994LL /* tmpfs */, 0x794C7630LL /* overlayfs */, 0x2FC12FC1LL /* zfs */, 0LL})
    EXPECT_EQ(network_fs_name(local), "") << std::hex << local;
}

TEST(NetworkFileSystem, TheTestHookStandsInForStatfs) {
  const fs::path d = fresh_dir("hook");
  {
    PretendFileSystem nfs("0x6969");
    EXPECT_EQ(network_fs_at(d), "nfs");
    EXPECT_EQ(network_fs_at(d / "not" / "made" / "yet"), "nfs");
  }
  PretendFileSystem ext4("0xEF53");
  EXPECT_EQ(network_fs_at(d), "");
}

TEST(TemporaryNames, CarryTheHostAndThePid) {
  const std::string suffix = temporary_suffix();
  EXPECT_EQ(suffix, ".tmp-" + host_tag() + "-" + std::to_string(::getpid()));
  const auto me = temporary_owner(suffix.substr(5));
  ASSERT_TRUE(me);
  EXPECT_EQ(me->host, host_tag());
  EXPECT_EQ(me->pid, ::getpid());
  EXPECT_EQ(host_tag().find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-"),
            std::string::npos);

  const auto dashed = temporary_owner("node-17.cluster.example-4242");  // dashes in the host name
  ASSERT_TRUE(dashed);
  EXPECT_EQ(dashed->host, "node-17.cluster.example");
  EXPECT_EQ(dashed->pid, 4242);
  const auto legacy = temporary_owner("4242");  // written before host names were added
  ASSERT_TRUE(legacy);
  EXPECT_EQ(legacy->host, "");
  for (const char* bad : {"", "-4242", "node", "node-", "node-12x", "node-1234567890"})
    EXPECT_FALSE(temporary_owner(bad)) << bad;
}

TEST(TemporaryNames, OnlyADeadWritersFileOfThisHostIsStale) {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);  // `child` is a pid no process has now
  EXPECT_TRUE(temporary_is_stale({host_tag(), child}));
  EXPECT_FALSE(temporary_is_stale({host_tag(), ::getpid()}));
  EXPECT_FALSE(temporary_is_stale({host_tag(), ::getppid()}));
  EXPECT_FALSE(temporary_is_stale({host_tag() + "x", child})) << "another host's pid says nothing here";
  EXPECT_FALSE(temporary_is_stale({"", child})) << "a file whose host is unknown is never judged stale";
}

TEST(StudyHost, OnALocalFileSystemNothingIsRecordedOrRefused) {
  const fs::path d = fresh_dir("local");
  PretendFileSystem ext4("0xEF53");
  std::ofstream(d / kStudyHostFile) << "elsewhere\n";
  EXPECT_EQ(check_study_host(d, /*writes=*/true, /*take_over=*/false), "");
  EXPECT_EQ(slurp(d / kStudyHostFile), "elsewhere\n");
}

TEST(StudyHost, OnANetworkFileSystemTheFirstWriterRecordsItsHostAndOtherHostsAreRefused) {
  const fs::path d = fresh_dir("nfs");
  PretendFileSystem nfs("0x6969");
  // A reader records nothing; the first writer records this host, with a note that says so.
  EXPECT_EQ(check_study_host(d, /*writes=*/false, false), "");
  EXPECT_FALSE(fs::exists(d / kStudyHostFile));
  const std::string note = check_study_host(d, /*writes=*/true, false);
  EXPECT_NE(note.find("network file system (nfs)"), std::string::npos) << note;
  EXPECT_EQ(slurp(d / kStudyHostFile), host_tag() + "\n");
  EXPECT_EQ(check_study_host(d, true, false), "");  // the same host again: silent
  EXPECT_EQ(check_study_host(d, false, false), "");

  // Another host's study: refused for readers and writers alike, the file untouched.
  std::ofstream(d / kStudyHostFile) << "login2.cluster\n";
  for (const bool writes : {false, true}) {
    try {
      check_study_host(d, writes, false);
      ADD_FAILURE() << "not refused (writes = " << writes << ")";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(d.string() + " is on a network file system (nfs)"), std::string::npos) << what;
      EXPECT_NE(what.find("used from host login2.cluster"), std::string::npos) << what;
      EXPECT_NE(what.find("--take-over"), std::string::npos) << what;
      EXPECT_NE(what.find("local disk"), std::string::npos) << what;
    }
    EXPECT_EQ(slurp(d / kStudyHostFile), "login2.cluster\n");
  }
  // --take-over: this host from now on.
  const std::string taken = check_study_host(d, false, /*take_over=*/true);
  EXPECT_NE(taken.find("taken over from host login2.cluster"), std::string::npos) << taken;
  EXPECT_EQ(slurp(d / kStudyHostFile), host_tag() + "\n");
  EXPECT_EQ(check_study_host(d, true, false), "");
}

// The lock files say who holds them, host included: on a shared file system the pid alone does
// not say where to look.
TEST(LockFiles, SayWhichProcessOnWhichHostHoldsThem) {
  const fs::path d = fresh_dir("locks");
  const std::string holder = std::to_string(::getpid()) + " on " + host_tag();
  {
    const StudyLock lock(d);
    EXPECT_EQ(slurp(d / "study.lock"), holder);
    try {
      const StudyLock second(d);  // another open file description: refused like another process
      ADD_FAILURE() << "a second study lock was granted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("(pid " + holder + ")"), std::string::npos) << e.what();
    }
  }
  {
    const RunLock lock(d);
    ASSERT_TRUE(lock.acquired());
    EXPECT_EQ(slurp(d / "worker.lock"), holder + "\n");
  }
}
