// The recorded observations, the noise floor's random relabellings above all, have the same bits
// for any thread count and across a checkpoint and resume (docs/observables.md, "Determinism").
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>

#include "checkpoint.h"
#include "observations.h"
#include "scene.h"
#include "small_scene.h"

using namespace segwave;
namespace fs = std::filesystem;

namespace {

// The small drum with a slice straddling the interface (slices of 6 mm over 30 mm: [-3, 3] mm),
// both species in it from the start, so that the floor is measured from the first sample on.
SimulationParams params(int threads) {
  SimulationParams p = test_scenes::small_drum(0.5);
  p.numerics.threads = threads;
  p.observe.segregation.slice_width = 0.006;
  p.observe.segregation.min_species_count = 1;
  p.scene.seed = 3;
  return p;
}

// Rotates to `until` (the freshly placed bed falls and mixes at the interface), recording a
// sample every 200 steps. No settling: it would cost seconds and change nothing here.
void advance(Simulation& sim, int64_t until) {
  while (sim.state().step < until) {
    sim.run(std::min<int64_t>(200, until - sim.state().step));
    if (sim.state().step % 200 == 0) record_sample(sim);
  }
}

SimulationState straight(int threads, int64_t steps) {
  Simulation sim(place_particles(params(threads)));
  record_sample(sim);
  advance(sim, steps);
  return sim.state();
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

void expect_same_log(const ObservationLog& a, const ObservationLog& b, const std::string& what) {
  ASSERT_EQ(a.samples(), b.samples()) << what;
  for (std::size_t i = 0; i < kObservableCount; ++i)
    EXPECT_TRUE(same_bits(a.columns[i], b.columns[i])) << kObservables[i].name << " differs: " << what;
}

constexpr int64_t kSteps = 2000;

}  // namespace

TEST(ObservationDeterminism, FloorBitsAreTheSameForOneTwoAndThreeThreads) {
  const SimulationState one = straight(1, kSteps);
  const ObservationLog& log = one.observations;
  ASSERT_EQ(log.samples(), 11u);
  // The floor is measured (not 0 by rule) in the straddling slice at every sample.
  for (std::size_t m = 0; m < log.samples(); ++m) EXPECT_GT(log[obs("q_floor_sd")][m * log.slices() + 2], 0.0) << m;
  for (const int threads : {2, 3}) expect_same_log(log, straight(threads, kSteps).observations, std::to_string(threads) + " threads");
}

TEST(ObservationDeterminism, FloorBitsAreTheSameAcrossACheckpointAndResume) {
  const SimulationState whole = straight(2, kSteps);
  const fs::path file = fs::temp_directory_path() / ("segwave-observe-resume-" + std::to_string(::getpid()) + ".h5");
  {
    Simulation first(place_particles(params(2)));
    record_sample(first);
    advance(first, kSteps / 2);
    write_checkpoint(file, first.state());
  }
  SimulationState back = read_checkpoint(file);
  fs::remove(file);
  back.params.numerics.threads = 3;  // and on another thread count
  Simulation resumed(std::move(back));
  advance(resumed, kSteps);
  expect_same_log(whole.observations, resumed.state().observations, "resumed");
  EXPECT_EQ(state_hash(whole), state_hash(resumed.state()));
}
