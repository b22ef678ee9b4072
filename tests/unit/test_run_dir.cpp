// The run directory's small files and the catalogue's reading of it: atomic writes that leave
// nothing behind when they fail, and an ingest that does not read an unchanged checkpoint again.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "catalogue.h"
#include "checkpoint.h"
#include "observations.h"
#include "run_dir.h"
#include "scene.h"
#include "simulation.h"
#include "sweep.h"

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

// The manager ingests its running runs every 5 s: an unchanged checkpoint is not read again,
// a new one is, and the database ends as one ingested from scratch.
TEST(CatalogueIngest, AnUnchangedCheckpointIsNotReadAgainAndANewOneIs) {
  const fs::path d = fresh_dir("ingest");
  std::ofstream(d / "tiny.toml") << "[study]\nname = \"tiny\"\noutput = \"out\"\n"
                                    "[drum]\nradius = 0.010\nlength = 0.020\n"
                                    "[particles]\nn_total = 0\n"
                                    "[run]\nduration = 0.05\nsample_interval = 0.005\n"
                                    "[sweep]\ndensity_ratio = [2.0]\n";
  const Sweep sweep = load_sweep(d / "tiny.toml");
  ASSERT_EQ(sweep.runs.size(), 1u);
  const RunSpec& spec = sweep.runs[0];
  std::string samples, profile;
  {
    Catalogue cat(sweep, /*create=*/true);
    cat.record_study();
    const fs::path run = cat.run_dir(0);
    prepare_run_dir(run, spec.params);
    Simulation sim(place_particles(spec.params));
    record_sample(sim);
    CheckpointStore store(run);
    store.write(sim.state());

    uint64_t reads = checkpoint_files_read();
    const auto new_reads = [&] {
      const uint64_t now = checkpoint_files_read(), n = now - reads;
      reads = now;
      return n;
    };
    EXPECT_TRUE(cat.ingest(0).checkpointed);
    EXPECT_EQ(new_reads(), 1u);
    EXPECT_FALSE(cat.ingest(0).done);
    EXPECT_EQ(new_reads(), 0u) << "an unchanged checkpoint was read again";
    cat.set_status(0, RunStatus::running, "");  // the row still follows the status
    EXPECT_EQ(new_reads(), 0u);
    EXPECT_EQ(cat.view(0).status, RunStatus::running);

    // A new checkpoint (the old ones kept): read.
    sim.run(40);
    record_sample(sim);
    store.write(sim.state());
    cat.ingest(0);
    EXPECT_EQ(new_reads(), 1u);
    EXPECT_GT(cat.view(0).progress, 0.0);
    cat.ingest(0);
    EXPECT_EQ(new_reads(), 0u);
    // The newest replaced in place by another file of the same name (a new inode): read.
    const fs::path newest = store.list().back();
    fs::copy_file(newest, d / "copy.h5");
    fs::rename(d / "copy.h5", newest);
    cat.ingest(0);
    EXPECT_EQ(new_reads(), 1u);
    // A failure recorded beside an unchanged checkpoint is still seen.
    std::ofstream(run / kFailedFile) << "study worker: error: the disk is full\n";
    cat.set_status(0, RunStatus::pending, "");
    EXPECT_EQ(new_reads(), 0u);
    EXPECT_EQ(cat.view(0).status, RunStatus::failed);
    EXPECT_EQ(cat.view(0).error, "study worker: error: the disk is full");
    samples = cat.query("samples", 2.0, "csv");
    profile = cat.query("profile", 2.0, "csv");
  }
  Catalogue::rebuild(sweep);  // from scratch
  const Catalogue fresh(sweep, /*create=*/false);
  EXPECT_EQ(fresh.query("samples", 2.0, "csv"), samples);
  EXPECT_EQ(fresh.query("profile", 2.0, "csv"), profile);
}
