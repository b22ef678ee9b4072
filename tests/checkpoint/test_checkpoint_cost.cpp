// Size and write time of a paper-scene checkpoint (13,300 particles), printed for
// docs/file-formats.md. Times are reported, never asserted; the size is a property of the
// layout (contiguous, uncompressed) and is checked against the 10 MB budget.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "checkpoint.h"
#include "checkpoint_helpers.h"

using namespace segwave;
using namespace segwave::checkpoint_test;

namespace {
class CheckpointCost : public ScratchDir {};
}  // namespace

TEST_F(CheckpointCost, PaperSceneCheckpointSizeAndWriteTime) {
  SimulationParams p;  // the paper's scene: 13,300 particles in the 70 mm drum
  p.numerics.threads = 1;
  Simulation sim(place_particles(p));
  sim.run(20);
  record_sample(sim);
  // A long run's log: 600 samples (300 s at the default 0.5 s interval).
  for (int k = 1; k < 600; ++k) record_sample(sim);
  const SimulationState& s = sim.state();
  ASSERT_EQ(s.size(), 13300u);

  CheckpointStore store(dir_);
  std::vector<double> write_s, read_s;
  fs::path last;
  for (int rep = 0; rep < 5; ++rep) {
    SimulationState copy = s;
    copy.step += rep;
    const auto t0 = std::chrono::steady_clock::now();
    last = store.write(copy);
    const auto t1 = std::chrono::steady_clock::now();
    const SimulationState back = read_checkpoint(last, params_hash(p));
    const auto t2 = std::chrono::steady_clock::now();
    write_s.push_back(std::chrono::duration<double>(t1 - t0).count());
    read_s.push_back(std::chrono::duration<double>(t2 - t1).count());
    EXPECT_EQ(state_hash(back), state_hash(copy));
  }
  std::sort(write_s.begin(), write_s.end());
  std::sort(read_s.begin(), read_s.end());
  const auto bytes = fs::file_size(last);
  std::printf("paper scene: %zu particles, %zu samples x %zu slices\n", s.size(), s.observations.samples(),
              s.observations.slices());
  std::printf("checkpoint size: %ju bytes (%.2f MB)\n", static_cast<uintmax_t>(bytes), bytes / 1e6);
  std::printf("write (CheckpointStore::write, incl. fsync + rename + dir fsync): median %.4f s, min %.4f s, max %.4f s\n",
              write_s[2], write_s[0], write_s[4]);
  std::printf("read + verify: median %.4f s\n", read_s[2]);
  RecordProperty("checkpoint_bytes", std::to_string(bytes));
  RecordProperty("write_seconds_median", std::to_string(write_s[2]));
  EXPECT_LT(bytes, 10'000'000u);
}
