// Helpers of the checkpoint tests: a small drum, a scratch directory, exact comparisons,
// and byte-level file surgery (truncate, flip).
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "observations.h"
#include "params.h"
#include "scene.h"
#include "simulation.h"
#include "state.h"
#include "test_support.h"

namespace segwave::checkpoint_test {

namespace fs = std::filesystem;

// The paper's particles in a 24 mm drum (about 700 particles), counts from the fill fraction.
inline SimulationParams small_drum() {
  SimulationParams p = test_support::small_test_drum(0.012, 0.030);
  p.numerics.threads = 1;  // results do not depend on it; one thread is fastest for 700 particles
  return p;
}

// Steps `sim` to `until` (absolute step), recording an observation sample every
// `sample_every` steps: the same record whether or not the run was split.
inline void advance(Simulation& sim, int64_t until, int64_t sample_every = 40) {
  while (sim.state().step < until) {
    sim.step();
    if (sim.state().step % sample_every == 0) record_sample(sim);
  }
}

// A checkpoint read back has threads = 0 (not stored); the tests run on one thread.
inline SimulationState with_one_thread(SimulationState s) {
  s.params.numerics.threads = 1;
  return s;
}

// A fresh scratch directory per test, removed afterwards.
class ScratchDir : public test_support::ScratchDirTest {
 protected:
  ScratchDir() : ScratchDirTest("segwave-checkpoint-") {}
};

template <typename T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}
template <typename T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// Every field, bit for bit (state_hash as well, which also covers every field).
inline void expect_identical(const SimulationState& a, const SimulationState& b) {
  EXPECT_EQ(canonical_text(a.params), canonical_text(b.params));
  EXPECT_TRUE(same_bits(a.id, b.id)) << "id (particle order) differs";
  EXPECT_TRUE(same_bits(a.species, b.species)) << "species differs";
  EXPECT_TRUE(same_bits(a.radius, b.radius)) << "radius differs";
  EXPECT_TRUE(same_bits(a.position, b.position)) << "position differs";
  EXPECT_TRUE(same_bits(a.velocity, b.velocity)) << "velocity differs";
  EXPECT_TRUE(same_bits(a.omega, b.omega)) << "omega differs";
  EXPECT_TRUE(same_bits(a.force, b.force)) << "force differs";
  EXPECT_TRUE(same_bits(a.torque, b.torque)) << "torque differs";
  for (int w = 0; w < kNumWallSurfaces; ++w)
    EXPECT_TRUE(same_bits(a.wall_spring[w], b.wall_spring[w])) << "wall_spring " << w << " differs";
  EXPECT_TRUE(same_bits(a.reference_position, b.reference_position)) << "reference_position differs";
  EXPECT_EQ(a.neighbor_builds, b.neighbor_builds);
  EXPECT_EQ(a.step, b.step);
  EXPECT_TRUE(same_bits(a.time, b.time)) << "time differs";
  EXPECT_TRUE(same_bits(a.drum_angle, b.drum_angle)) << "drum_angle differs";
  EXPECT_EQ(a.rng_state, b.rng_state);
  const ObservationLog &x = a.observations, &y = b.observations;
  EXPECT_TRUE(same_bits(x.step, y.step)) << "observations.step differs";
  EXPECT_TRUE(same_bits(x.time, y.time)) << "observations.time differs";
  EXPECT_TRUE(same_bits(x.slice_z, y.slice_z)) << "observations.slice_z differs";
  ASSERT_EQ(x.columns.size(), y.columns.size());
  for (std::size_t i = 0; i < x.columns.size(); ++i)
    EXPECT_TRUE(same_bits(x.columns[i], y.columns[i])) << "observations." << kObservables[i].name << " differs";
  EXPECT_EQ(hex64(state_hash(a)), hex64(state_hash(b)));
}

inline std::vector<char> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void write_bytes(const fs::path& path, const std::vector<char>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Offset of the first occurrence of `needle` in the file's bytes, or npos.
inline std::size_t find_bytes(const std::vector<char>& hay, const void* needle, std::size_t n) {
  const char* p = static_cast<const char*>(needle);
  auto it = std::search(hay.begin(), hay.end(), p, p + n);
  return it == hay.end() ? std::string::npos : static_cast<std::size_t>(it - hay.begin());
}

}  // namespace segwave::checkpoint_test
