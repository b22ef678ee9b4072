// The run directory's small files: atomic writes that leave nothing behind when they fail.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "run_dir.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("segwave-run-dir-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::set<std::string> names_in(const fs::path& d) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(d)) out.insert(e.path().filename().string());
  return out;
}

std::size_t open_descriptors() {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

// Failures no permission can bypass (the tests may run as root): a rename onto a directory
// that is not empty, and a write past the file size limit.
TEST(WriteFileAtomic, ARenameThatFailsLeavesNoTemporaryFileAndNoOpenDescriptor) {
  const fs::path d = fresh_dir("rename");
  fs::create_directories(d / "target");
  std::ofstream(d / "target" / "inside") << "keeps the directory non-empty";
  const std::size_t fds = open_descriptors();
  try {
    write_file_atomic(d / "target", "text\n");
    ADD_FAILURE() << "renaming onto a non-empty directory succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find((d / "target").string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cannot rename"), std::string::npos) << e.what();
  }
  EXPECT_EQ(names_in(d), std::set<std::string>{"target"}) << "the temporary file was left behind";
  EXPECT_EQ(open_descriptors(), fds);
  EXPECT_EQ(slurp(d / "target" / "inside"), "keeps the directory non-empty");
}

TEST(WriteFileAtomic, AWriteThatFailsLeavesNoTemporaryFileAndNoOpenDescriptor) {
  const fs::path d = fresh_dir("write");
  std::ofstream(d / "file.txt") << "the old content\n";
  // In a child process: the file size limit applies to the whole process.
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::signal(SIGXFSZ, SIG_IGN);  // write() then fails with EFBIG instead of killing us
    const std::size_t fds = open_descriptors();
    const rlimit limit{16, 16};
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) ::_exit(10);
    int code = 0;
    try {
      write_file_atomic(d / "file.txt", std::string(1000, 'x'));
      code = 11;  // not refused
    } catch (const std::runtime_error& e) {
      if (std::string(e.what()).find("cannot write") == std::string::npos) code = 12;
    }
    if (open_descriptors() != fds) code = 13;
    ::_exit(code);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10: no limit, 11: not refused, 12: other message, 13: descriptor left open";
  EXPECT_EQ(names_in(d), std::set<std::string>{"file.txt"}) << "the temporary file was left behind";
  EXPECT_EQ(slurp(d / "file.txt"), "the old content\n");
}

TEST(WriteFileAtomic, APathUnderARegularFileIsRefusedNamingIt) {
  const fs::path d = fresh_dir("under-file");
  std::ofstream(d / "plain") << "a file\n";
  try {
    write_file_atomic(d / "plain" / "x.txt", "text\n");
    ADD_FAILURE() << "not refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find((d / "plain" / "x.txt").string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(names_in(d), std::set<std::string>{"plain"});
}
