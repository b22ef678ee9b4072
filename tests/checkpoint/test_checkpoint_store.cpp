// CheckpointStore: names, keeping the newest K, skipping damaged files, ignoring temporary
// leftovers, refusing another run's checkpoints, and a crash in the middle of a write.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>

#include "checkpoint.h"
#include "checkpoint_helpers.h"
#include "shared_fs.h"

using namespace segwave;
using namespace segwave::checkpoint_test;

namespace {

class Store : public ScratchDir {
 protected:
  // One small state; copies at other steps stand for later checkpoints of the same run.
  static const SimulationState& base() {
    static const SimulationState s = [] {
      Simulation sim(place_particles(small_drum()));
      advance(sim, 80);
      return sim.state();
    }();
    return s;
  }
  static SimulationState at_step(int64_t step) {
    SimulationState s = base();
    s.step = step;
    return s;
  }
  std::vector<std::string> names(const std::vector<fs::path>& paths) const {
    std::vector<std::string> out;
    for (const auto& p : paths) out.push_back(p.filename().string());
    return out;
  }
  std::string hash() const { return params_hash(base().params); }
};

void truncate_half(const fs::path& file) {
  const std::vector<char> bytes = read_bytes(file);
  write_bytes(file, std::vector<char>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(bytes.size() / 2)));
}

// A process id that certainly belongs to no running process: a child that has exited.
pid_t dead_pid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

}  // namespace

TEST_F(Store, WriteNamesFilesByTwelveDigitStep) {
  CheckpointStore store(dir_);
  const fs::path path = store.write(at_step(1234));
  EXPECT_EQ(path, dir_ / "checkpoint-000000001234.h5");
  EXPECT_EQ(names(store.list()), std::vector<std::string>{"checkpoint-000000001234.h5"});
}

TEST_F(Store, WriteCreatesTheDirectory) {
  CheckpointStore store(dir_ / "runs" / "abc");
  store.write(at_step(5));
  EXPECT_EQ(store.list().size(), 1u);
}

TEST_F(Store, KeepsTheNewestThree) {
  CheckpointStore store(dir_);
  for (int64_t step : {100, 200, 300, 400, 500}) store.write(at_step(step));
  EXPECT_EQ(names(store.list()), (std::vector<std::string>{"checkpoint-000000000300.h5", "checkpoint-000000000400.h5",
                                                           "checkpoint-000000000500.h5"}));
}

TEST_F(Store, ListOrdersByStepNumberNotByName) {
  CheckpointStore store(dir_, 5);
  store.write(at_step(999999999999));
  store.write(at_step(1000000000000));  // 13 digits: sorts before the 12-digit name as text
  EXPECT_EQ(names(store.list()), (std::vector<std::string>{"checkpoint-999999999999.h5", "checkpoint-1000000000000.h5"}));
}

TEST_F(Store, KeepMustBePositive) { EXPECT_THROW(CheckpointStore(dir_, 0), std::invalid_argument); }

TEST_F(Store, LoadNewestReturnsTheNewest) {
  CheckpointStore store(dir_);
  for (int64_t step : {100, 200, 300}) store.write(at_step(step));
  std::vector<std::string> warnings;
  const auto s = store.load_newest(hash(), warnings);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->step, 300);
  EXPECT_TRUE(warnings.empty());
  expect_identical(*s, at_step(300));
}

TEST_F(Store, LoadNewestSkipsADamagedNewestFileWithAWarning) {
  CheckpointStore store(dir_);
  for (int64_t step : {100, 200, 300}) store.write(at_step(step));
  const fs::path newest = store.list().back();
  truncate_half(newest);
  std::vector<std::string> warnings;
  const auto s = store.load_newest(hash(), warnings);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->step, 200);
  ASSERT_EQ(warnings.size(), 1u);
  const std::string& w = warnings[0];
  EXPECT_EQ(w.rfind("checkpoint " + newest.string() + " is damaged (", 0), 0u) << w;
  EXPECT_NE(w.find("); using the previous one"), std::string::npos) << w;
}

TEST_F(Store, LoadNewestSkipsABitFlippedNewestFile) {
  CheckpointStore store(dir_);
  for (int64_t step : {100, 200}) store.write(at_step(step));
  std::vector<char> bytes = read_bytes(store.list().back());
  const SimulationState& s = base();
  const std::size_t at = find_bytes(bytes, s.velocity.data(), 8 * sizeof(Vec3));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 40] ^= 0x01;
  write_bytes(store.list().back(), bytes);
  std::vector<std::string> warnings;
  const auto loaded = store.load_newest(hash(), warnings);
  ASSERT_TRUE(loaded.has_value());
  EXPECT_EQ(loaded->step, 100);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("checksum mismatch"), std::string::npos) << warnings[0];
}

TEST_F(Store, NothingUsableGivesNulloptAndAWarningPerFile) {
  CheckpointStore store(dir_);
  std::vector<std::string> warnings;
  EXPECT_FALSE(store.load_newest(hash(), warnings).has_value());
  EXPECT_TRUE(warnings.empty());
  for (int64_t step : {100, 200}) store.write(at_step(step));
  for (const auto& f : store.list()) truncate_half(f);
  EXPECT_FALSE(store.load_newest(hash(), warnings).has_value());
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[1].find("no earlier checkpoint is left"), std::string::npos) << warnings[1];
}

TEST_F(Store, AnotherRunsCheckpointIsRefusedNotSkipped) {
  CheckpointStore store(dir_);
  for (int64_t step : {100, 200}) store.write(at_step(step));
  SimulationParams other = base().params;
  other.scene.seed = 2;
  std::vector<std::string> warnings;
  EXPECT_THROW(store.load_newest(params_hash(other), warnings), CheckpointMismatch);
}

TEST_F(Store, LeftoverTemporaryFilesAreIgnoredAndCleanedUp) {
  CheckpointStore store(dir_);
  store.write(at_step(100));
  const std::string here = host_tag();
  const fs::path dead = dir_ / ("checkpoint-000000000200.h5.tmp-" + here + "-" + std::to_string(dead_pid()));
  const fs::path live = dir_ / ("checkpoint-000000000200.h5.tmp-" + here + "-" + std::to_string(::getppid()));
  std::ofstream(dead) << "half a file";
  std::ofstream(live) << "being written by a live process";
  EXPECT_EQ(names(store.list()), std::vector<std::string>{"checkpoint-000000000100.h5"});
  std::vector<std::string> warnings;
  const auto s = store.load_newest(hash(), warnings);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->step, 100);
  EXPECT_TRUE(warnings.empty());
  store.write(at_step(150));
  EXPECT_FALSE(fs::exists(dead)) << "a dead writer's temporary file is removed by the next write";
  EXPECT_TRUE(fs::exists(live)) << "a live process's temporary file is left alone";
}

// A run directory on a file system that several hosts share: a temporary file named by another
// host's process, whose pid means nothing here (a dead pid here may be a live writer there),
// and one of a writer that did not say its host, are left alone.
TEST_F(Store, AnotherHostsTemporaryFileIsLeftAlone) {
  CheckpointStore store(dir_);
  store.write(at_step(100));
  const std::string dead = std::to_string(dead_pid());
  const fs::path other = dir_ / ("checkpoint-000000000200.h5.tmp-" + host_tag() + "x.cluster-" + dead);
  const fs::path unnamed = dir_ / ("checkpoint-000000000200.h5.tmp-" + dead);
  std::ofstream(other) << "being written on node-17";
  std::ofstream(unnamed) << "written by an older segwave, host unknown";
  store.write(at_step(150));
  EXPECT_TRUE(fs::exists(other)) << "another host's temporary file was deleted for a pid of this host";
  EXPECT_TRUE(fs::exists(unnamed));
  EXPECT_EQ(names(store.list()), (std::vector<std::string>{"checkpoint-000000000100.h5", "checkpoint-000000000150.h5"}));
}

TEST_F(Store, WritingAfterSkippingADamagedFileSupersedesIt) {
  CheckpointStore store(dir_);
  for (int64_t step : {100, 200, 300}) store.write(at_step(step));
  truncate_half(store.list().back());
  std::vector<std::string> warnings;
  ASSERT_EQ(store.load_newest(hash(), warnings)->step, 200);
  store.write(at_step(250));  // the run resumed from 200 and went on
  EXPECT_EQ(names(store.list()), (std::vector<std::string>{"checkpoint-000000000100.h5", "checkpoint-000000000200.h5",
                                                           "checkpoint-000000000250.h5"}));
  warnings.clear();
  EXPECT_EQ(store.load_newest(hash(), warnings)->step, 250);
  EXPECT_TRUE(warnings.empty());
}

// The test-only hook: a crash half-way through writing the temporary file loses nothing.
TEST_F(Store, CrashInTheMiddleOfAWriteKeepsThePreviousCheckpoint) {
  CheckpointStore store(dir_);
  store.write(at_step(100));
  const SimulationState next = at_step(200);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::setenv("SEGWAVE_TEST_ABORT_DURING_CHECKPOINT", "1", 1);
    try {
      store.write(next);
    } catch (...) {
    }
    ::_exit(0);  // not reached: the hook aborts
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGABRT) << "the writer should have died of SIGABRT";

  std::vector<std::string> leftovers;
  for (const auto& e : fs::directory_iterator(dir_))
    if (e.path().filename().string().find(".tmp-") != std::string::npos)
      leftovers.push_back(e.path().filename().string());
  ASSERT_EQ(leftovers,
            std::vector<std::string>{"checkpoint-000000000200.h5.tmp-" + host_tag() + "-" + std::to_string(child)})
      << "the aborted writer leaves its half-written temporary file";
  EXPECT_GT(fs::file_size(dir_ / leftovers[0]), 0u);
  EXPECT_THROW(read_checkpoint(dir_ / leftovers[0]), CheckpointError) << "half a file is never read as a checkpoint";
  EXPECT_EQ(names(store.list()), std::vector<std::string>{"checkpoint-000000000100.h5"});
  std::vector<std::string> warnings;
  const auto s = store.load_newest(hash(), warnings);
  ASSERT_TRUE(s.has_value());
  expect_identical(*s, at_step(100));
  EXPECT_TRUE(warnings.empty());
  // The next write finishes the job and removes the dead writer's leftover.
  store.write(next);
  EXPECT_FALSE(fs::exists(dir_ / leftovers[0]));
  EXPECT_EQ(store.list().size(), 2u);
}
