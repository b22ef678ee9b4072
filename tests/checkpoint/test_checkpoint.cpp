// write_checkpoint / read_checkpoint: bit-exact round trip, exact continuation, and every
// kind of damaged or foreign file refused with a CheckpointError or CheckpointMismatch.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <optional>

#include "checkpoint.h"
#include "checkpoint_helpers.h"

using namespace segwave;
using namespace segwave::checkpoint_test;

namespace {

// A falling, rotating bed with a few observation samples: every array filled.
SimulationState small_run_state(int64_t steps = 200) {
  Simulation sim(place_particles(small_drum()));
  advance(sim, steps);
  return sim.state();
}

class Checkpoint : public ScratchDir {};

bool message_has(const std::exception& e, const std::string& part) {
  return std::string(e.what()).find(part) != std::string::npos;
}

}  // namespace

TEST_F(Checkpoint, RoundTripPreservesEveryFieldBitForBit) {
  SimulationState s = small_run_state();
  ASSERT_GE(s.observations.samples(), 3u);
  ASSERT_GT(s.observations.slices(), 0u);
  // Values that text or a careless conversion would lose: NaNs with payloads and both signs,
  // negative zero, the smallest subnormal, an all-ones RNG state.
  s.observations[obs("front")][0] = std::bit_cast<double>(uint64_t{0x7ff8000000000123ULL});
  s.observations[obs("angle_of_repose")][1] = std::bit_cast<double>(uint64_t{0xfff8000000000001ULL});
  s.observations[obs("q")][2] = std::bit_cast<double>(uint64_t{0x7ff4000000000abcULL});  // signalling NaN
  s.velocity[0].x() = -0.0;
  s.omega[1].y() = std::numeric_limits<double>::denorm_min();
  s.rng_state = ~uint64_t{0};

  const fs::path file = dir_ / "c.h5";
  write_checkpoint(file, s);
  const SimulationState r = read_checkpoint(file, params_hash(s.params));
  expect_identical(s, r);
  EXPECT_EQ(std::bit_cast<uint64_t>(r.observations[obs("front")][0]), 0x7ff8000000000123ULL);
  EXPECT_EQ(std::bit_cast<uint64_t>(r.observations[obs("q")][2]), 0x7ff4000000000abcULL);
}

TEST_F(Checkpoint, FreshlyPlacedStateWithNoForcesAndNoSamplesRoundTrips) {
  const SimulationState placed = place_particles(small_drum());
  ASSERT_TRUE(placed.force.empty());
  ASSERT_EQ(placed.observations.samples(), 0u);
  write_checkpoint(dir_ / "c.h5", placed);
  const SimulationState r = read_checkpoint(dir_ / "c.h5");
  expect_identical(placed, r);
  // And it still starts like a fresh state: same bits after a few steps.
  Simulation a(placed), b(with_one_thread(r));
  a.run(50);
  b.run(50);
  expect_identical(a.state(), b.state());
}

TEST_F(Checkpoint, ThreadCountIsNotStoredAndReadsBackAsZero) {
  SimulationState s = small_run_state(40);
  s.params.numerics.threads = 3;
  write_checkpoint(dir_ / "c.h5", s);
  const SimulationState r = read_checkpoint(dir_ / "c.h5");
  EXPECT_EQ(r.params.numerics.threads, 0);
  EXPECT_EQ(canonical_text(r.params), canonical_text(s.params));
  EXPECT_EQ(params_hash(r.params), params_hash(s.params));
}

// The writer's provenance and the run's cost travel with the checkpoint (the database takes them
// from there, not from whichever process ingests), exactly, and are outside the state: the same
// state with another cost is the same run.
TEST_F(Checkpoint, WritersHostThreadsAndWallTimeRoundTripOutsideTheState) {
  const SimulationState s = small_run_state(40);
  RunCost cost;
  cost.host = "node-17.cluster";
  cost.threads = 3;
  cost.wall_seconds = 12.5 + 1e-9;
  cost.settle_wall_seconds = 2.25;
  write_checkpoint(dir_ / "c.h5", s, cost);
  CheckpointInfo info;
  const SimulationState r = read_checkpoint(dir_ / "c.h5", params_hash(s.params), &info);
  expect_identical(s, r);
  EXPECT_EQ(info.cost.host, cost.host);
  EXPECT_EQ(info.cost.threads, 3);
  EXPECT_EQ(info.cost.wall_seconds, cost.wall_seconds);
  EXPECT_EQ(info.cost.settle_wall_seconds, cost.settle_wall_seconds);
  // Without a cost: zeros and an empty host, not garbage.
  write_checkpoint(dir_ / "d.h5", s);
  read_checkpoint(dir_ / "d.h5", std::nullopt, &info);
  EXPECT_EQ(info.cost.host, "");
  EXPECT_EQ(info.cost.threads, 0);
  EXPECT_EQ(info.cost.wall_seconds, 0.0);
}

TEST_F(Checkpoint, ACostThatCannotBeIsACheckpointError) {
  const SimulationState s = small_run_state(40);
  for (const RunCost& bad : {RunCost{"h", -1, 1.0, 0.5}, RunCost{"h", 1, -1.0, 0.0}, RunCost{"h", 1, 1.0, 2.0},
                            RunCost{"h", 1, std::numeric_limits<double>::infinity(), 0.0},
                            RunCost{"h", 1, std::nan(""), 0.0}}) {
    write_checkpoint(dir_ / "c.h5", s, bad);
    try {
      read_checkpoint(dir_ / "c.h5");
      ADD_FAILURE() << "a cost of threads " << bad.threads << ", wall " << bad.wall_seconds << ", settling "
                    << bad.settle_wall_seconds << " was read";
    } catch (const CheckpointError& e) {
      EXPECT_TRUE(message_has(e, "c.h5")) << e.what();
      EXPECT_TRUE(message_has(e, "settle_wall_seconds <= wall_seconds")) << e.what();
    }
  }
}

TEST_F(Checkpoint, WriteLeavesNoTemporaryFileBehind) {
  write_checkpoint(dir_ / "c.h5", small_run_state(40));
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"c.h5"});
}

TEST_F(Checkpoint, OverwritingReplacesTheOldFileWhole) {
  const fs::path file = dir_ / "c.h5";
  write_checkpoint(file, small_run_state(40));
  const SimulationState later = small_run_state(80);
  write_checkpoint(file, later);
  expect_identical(later, read_checkpoint(file));
}

// GROMACS-style exact continuation: a straight run against the same run split at a step,
// written, read back into a new Simulation and continued. Split points on and around a
// neighbour-list rebuild, where a restart is most likely to differ.
TEST_F(Checkpoint, ResumedRunContinuesBitIdenticallyAtRebuildAndOtherSplitPoints) {
  const SimulationParams p = small_drum();
  // Find a rebuild step k: the step during which neighbor_builds changed.
  int64_t rebuild_step = -1;
  {
    Simulation probe(place_particles(p));
    int64_t builds = probe.state().neighbor_builds;
    while (probe.state().step < 4000) {
      probe.step();
      if (probe.state().neighbor_builds != builds && probe.state().step > 100) {
        rebuild_step = probe.state().step;
        break;
      }
      builds = probe.state().neighbor_builds;
    }
  }
  ASSERT_GT(rebuild_step, 0) << "no neighbour-list rebuild after step 100: the scene needs to move more";
  const int64_t total = rebuild_step + 160;

  Simulation straight(place_particles(p));
  advance(straight, total);
  ASSERT_GE(straight.state().observations.samples(), 3u);

  // Split exactly after the rebuild step, one step after, one step before (the next step
  // rebuilds), on a sampling step, and at an arbitrary step.
  for (const int64_t split : {rebuild_step, rebuild_step + 1, rebuild_step - 1, int64_t{80}, int64_t{37}}) {
    SCOPED_TRACE("split at step " + std::to_string(split) + " (rebuild at " + std::to_string(rebuild_step) + ")");
    Simulation first(place_particles(p));
    advance(first, split);
    const int64_t builds_before = first.state().neighbor_builds;
    const fs::path file = dir_ / ("split-" + std::to_string(split) + ".h5");
    write_checkpoint(file, first.state());
    Simulation resumed(with_one_thread(read_checkpoint(file, params_hash(p))));
    EXPECT_EQ(resumed.state().neighbor_builds, builds_before) << "a restored state must not count a rebuild";
    advance(resumed, total);
    expect_identical(straight.state(), resumed.state());
  }
}

TEST_F(Checkpoint, TruncatedFileIsACheckpointError) {
  const fs::path file = dir_ / "c.h5";
  write_checkpoint(file, small_run_state(40));
  const std::vector<char> bytes = read_bytes(file);
  for (const std::size_t keep : {bytes.size() - 1, bytes.size() / 2, std::size_t{100}, std::size_t{0}}) {
    SCOPED_TRACE("truncated to " + std::to_string(keep) + " of " + std::to_string(bytes.size()) + " bytes");
    write_bytes(file, std::vector<char>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(keep)));
    try {
      read_checkpoint(file);
      ADD_FAILURE() << "a truncated file was read";
    } catch (const CheckpointError& e) {
      EXPECT_TRUE(message_has(e, file.string())) << e.what();
    }
  }
}

TEST_F(Checkpoint, FlippedByteInParticleDataIsAChecksumError) {
  const SimulationState s = small_run_state(40);
  const fs::path file = dir_ / "c.h5";
  write_checkpoint(file, s);
  std::vector<char> bytes = read_bytes(file);
  // The raw position data lies in the file as written (contiguous, little-endian).
  const std::size_t at = find_bytes(bytes, s.position.data(), 10 * sizeof(Vec3));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 5 * sizeof(Vec3) + 3] ^= 0x10;
  write_bytes(file, bytes);
  try {
    read_checkpoint(file);
    FAIL() << "a corrupted file was read";
  } catch (const CheckpointError& e) {
    EXPECT_TRUE(message_has(e, "checksum mismatch")) << e.what();
    EXPECT_TRUE(message_has(e, file.string())) << e.what();
  }
}

// Flips one byte at a time across the whole file: every read either fails with a
// CheckpointError or (a byte outside the restart data, e.g. a unit attribute or padding)
// returns exactly the state written. Never a crash, never different data.
TEST_F(Checkpoint, AnyFlippedByteIsDetectedOrHarmless) {
  const SimulationState s = place_particles(small_drum());
  const fs::path file = dir_ / "c.h5";
  write_checkpoint(file, s);
  const std::size_t size = fs::file_size(file);
  const uint64_t expected = state_hash(s);
  int detected = 0, harmless = 0;
  std::fstream f(file, std::ios::binary | std::ios::in | std::ios::out);
  for (std::size_t at = 0; at < size; at += 61) {
    char byte = 0;
    f.seekg(static_cast<std::streamoff>(at));
    f.read(&byte, 1);
    const char flipped = static_cast<char>(byte ^ 0x5a);
    f.seekp(static_cast<std::streamoff>(at));
    f.write(&flipped, 1);
    f.flush();
    try {
      const SimulationState r = read_checkpoint(file);
      EXPECT_EQ(state_hash(r), expected) << "byte " << at << " changed the state silently";
      EXPECT_EQ(canonical_text(r.params), canonical_text(s.params)) << "byte " << at;
      ++harmless;
    } catch (const CheckpointError&) {
      ++detected;
    }
    f.seekp(static_cast<std::streamoff>(at));
    f.write(&byte, 1);
    f.flush();
  }
  EXPECT_GT(detected, 0);
  std::printf("flipped %d bytes: %d detected, %d outside the restart data\n", detected + harmless, detected, harmless);
}

TEST_F(Checkpoint, FileThatIsNotHdf5IsACheckpointError) {
  const fs::path file = dir_ / "c.h5";
  std::ofstream(file) << "step = 100\nthis is not an HDF5 file\n";
  try {
    read_checkpoint(file);
    FAIL();
  } catch (const CheckpointError& e) {
    EXPECT_TRUE(message_has(e, "not an HDF5 file")) << e.what();
    EXPECT_TRUE(message_has(e, file.string())) << e.what();
  }
}

TEST_F(Checkpoint, MissingFileIsACheckpointError) {
  EXPECT_THROW(read_checkpoint(dir_ / "absent.h5"), CheckpointError);
  EXPECT_THROW(read_checkpoint(dir_), CheckpointError);  // a directory
}

TEST_F(Checkpoint, CheckpointOfOtherParametersIsAMismatchNamingBothHashes) {
  const SimulationState s = small_run_state(40);
  write_checkpoint(dir_ / "c.h5", s);
  SimulationParams other = s.params;
  other.drum.omega = 2.0;
  const std::string mine = params_hash(s.params), theirs = params_hash(other);
  try {
    read_checkpoint(dir_ / "c.h5", theirs);
    FAIL();
  } catch (const CheckpointMismatch& e) {
    EXPECT_TRUE(message_has(e, mine)) << e.what();
    EXPECT_TRUE(message_has(e, theirs)) << e.what();
  }
  EXPECT_NO_THROW(read_checkpoint(dir_ / "c.h5", mine));
  EXPECT_NO_THROW(read_checkpoint(dir_ / "c.h5", std::nullopt));
}

TEST_F(Checkpoint, WritingIntoAMissingDirectoryIsACheckpointErrorAndLeavesNothing) {
  EXPECT_THROW(write_checkpoint(dir_ / "no" / "such" / "c.h5", small_run_state(40)), CheckpointError);
  EXPECT_TRUE(fs::is_empty(dir_));
}

TEST_F(Checkpoint, InconsistentStateIsRefusedBeforeWriting) {
  SimulationState s = small_run_state(40);
  s.velocity.pop_back();
  EXPECT_THROW(write_checkpoint(dir_ / "c.h5", s), CheckpointError);
  EXPECT_FALSE(fs::exists(dir_ / "c.h5"));
}
